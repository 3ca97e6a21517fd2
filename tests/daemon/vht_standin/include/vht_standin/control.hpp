// The test side of the VHT stand-in (vht.hpp): the record of every call the plug-in made, and the
// faults the stand-in plays. Thread-safe: the plug-in calls the SDK from its own I/O thread.
#pragma once

#include <string>
#include <vector>

namespace vht_standin {

/// How the stand-in misbehaves from now on, until set_fault(kNone): each fault lasts, so a
/// reconnection fails (or the mode stays foreign) while it does.
enum class Fault {
  kNone,
  kConnectFails,    ///< connect() returns -1
  kModeChanged,     ///< another client put the unit in IDLE (getMode says so)
  kConnectionLost,  ///< update() still returns 0, but the unit's update time stops advancing
  kErrorCode,       ///< setForce() returns -1
  kThrows,          ///< update() throws std::runtime_error
  kUnitReset        ///< the unit drops to GR_CONTROL_RESET by itself (its e-stop, say)
};

/// Forgets the record and the fault; the registry holds "RightGrasp" and "RightGlove".
void reset();
void set_fault(Fault f);
/// Every call so far, in order: "getDefault RightGrasp", "vhtCyberGrasp(RightGrasp, RightGlove,
/// doConnect=0)", "connect", "setMode 3", "update", "getLastUpdateTime", "getMode",
/// "setForce 0.000 0.500 1.000 0.000 0.000", "disconnect", "~vhtCyberGrasp".
std::vector<std::string> calls();
/// The number of grasp objects alive (constructed and not destroyed).
int live_grasps();
/// The unit's mode now.
int mode();

}  // namespace vht_standin
