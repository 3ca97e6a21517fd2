// hapticd-calibrate's exit statuses, the same for the calibration and its subcommands (adjust,
// import, export; docs/CALIBRATION.md).
#pragma once

namespace hapticd::calibrate {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;  ///< the calibration could not be completed; nothing saved
inline constexpr int kExitUsage = 2;
inline constexpr int kExitSource = 3;   ///< the glove (or the daemon) stopped sending, or not found
inline constexpr int kExitHandOff = 4;  ///< saved, but the daemon did not switch to it

}  // namespace hapticd::calibrate
