// `hapticd-calibrate import FILE --out USER.ini` and `export FILE --format shadow-yaml`: the
// calibration files of other CyberGlove software to and from hapticd's (docs/CALIBRATION.md,
// "Imports and exports").
#pragma once

namespace hapticd::calibrate {

/// argv[1] is "import" or "export". Returns the process exit status.
int run_import_export(int argc, char** argv);

}  // namespace hapticd::calibrate
