// The one child-process spawner of the tools and tests: posix_spawn with the output to a file and
// extra environment variables, a bounded wait for the exit, kill and reap. A child that must not
// outlive its parent (a daemon under a soak) gets PR_SET_PDEATHSIG, which posix_spawn cannot set:
// that one is started with fork, and the child runs only async-signal-safe calls before execve.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace hapticd::tools {

struct SpawnOptions {
  /// "NAME=value" entries added to the inherited environment (replacing one of the same name).
  std::vector<std::string> env;
  /// stdout and stderr go to this file (created or truncated, mode 0644); empty: inherited.
  std::string output_path;
  /// The child gets SIGKILL when the thread that started it exits (PR_SET_PDEATHSIG).
  bool die_with_parent = false;
};

/// A running executable. The child starts with no blocked signals and default dispositions. The
/// destructor kills (SIGKILL) and reaps a child still running.
class ChildProcess {
 public:
  /// Throws std::runtime_error naming `exe` when it cannot be started.
  ChildProcess(const std::string& exe, const std::vector<std::string>& args,
               const SpawnOptions& options = {});
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  [[nodiscard]] pid_t pid() const noexcept { return pid_; }
  /// Sends `sig` unless the child has been reaped already.
  void signal(int sig) const noexcept;
  /// Non-blocking: the exit status (or 128 + the signal that ended it) once it has exited.
  std::optional<int> poll_exit() noexcept;
  /// The exit status if the child ends within `timeout`, polling every millisecond.
  std::optional<int> wait_exit(std::chrono::nanoseconds timeout) noexcept;
  /// SIGKILL and reap (nothing when it has exited already); returns the exit status.
  int kill_and_reap() noexcept;

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = -1;
};

}  // namespace hapticd::tools
