// `hapticd-calibrate adjust`: fine tuning one sensor's gain and offset by ear, after a
// calibration (the paper's manual adjustment; docs/CALIBRATION.md, "Adjusting one sensor by ear").
#pragma once

namespace hapticd::calibrate {

/// argv[1] is "adjust". Returns the process exit status.
int run_adjust(int argc, char** argv);

}  // namespace hapticd::calibrate
