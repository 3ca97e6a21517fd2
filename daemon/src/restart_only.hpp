// The settings a SIGHUP reload does not apply (they take effect on a restart): reload.cpp's one
// table of them drives both the reload's warnings and what it keeps of the running configuration.
#pragma once

#include <string>
#include <vector>

#include "hapticd/daemon/config.hpp"

namespace hapticd::daemon::detail {

/// The restart-only settings that differ between the configuration in force and `next`, by the
/// names a reload's warning gives them ("loop.rate_hz", "[realtime]", "glove connection", ...), in
/// the table's order.
std::vector<std::string> restart_only_changes(const DaemonConfig& running,
                                              const DaemonConfig& next);

/// Sets the restart-only settings of `next` to their values in `running`. A group's warning may
/// name fewer settings than it keeps (touch.scene keeps the whole [touch], [realtime] its
/// stack_prefault_kib, [fingers] its sim_motion).
void keep_restart_only(DaemonConfig& next, const DaemonConfig& running);

}  // namespace hapticd::daemon::detail
