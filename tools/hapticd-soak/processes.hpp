// The daemon as the soak's child process (tools/common's spawner; it never outlives the soak) and
// the figures the soak reads of it from /proc.
#pragma once

#include <sys/types.h>

#include <memory>
#include <string>

#include "hapticd/tools/process.hpp"
#include "soak.hpp"

namespace hapticd::soak::detail {

/// Starts `exe` with `args`, its output to `log_path`, CYCLONEDDS_URI set to `cyclone_uri`, and
/// SIGKILL for it when the soak dies.
std::unique_ptr<tools::ChildProcess> start_daemon(const std::string& exe,
                                                  const std::vector<std::string>& args,
                                                  const std::string& log_path,
                                                  const std::string& cyclone_uri);

/// Resident memory, threads and open file descriptors of process `pid` (valid: all were read).
ProcessSnapshot snapshot(pid_t pid);

/// settled() over 5 snapshots of `pid` 300 ms apart (1.2 s: longer than the daemon's 1 s
/// diagnostics period, whose status-file write holds two descriptors open for a moment).
ProcessSnapshot settled_snapshot(pid_t pid);

}  // namespace hapticd::soak::detail
