// The one child-process spawner of the tools and tests: posix_spawn with the output to a file and
// extra environment variables, a bounded wait for the exit, kill and reap. A child that must not
// outlive its parent (a daemon under a soak, everything a test starts) gets PR_SET_PDEATHSIG,
// which posix_spawn cannot set: that one is started with fork, and the child runs only
// async-signal-safe calls before execve.
//
// What still outlives a parent killed with SIGKILL (no destructor runs): PR_SET_PDEATHSIG covers
// the child only, not what the child starts. A child in its own process group
// (`own_process_group`) and `die_with_parent` is also registered, before its execve, with this
// process's group guard: a process forked once (on the first such child) that holds one end of a
// socket pair, sees end-of-file when this process ends however it ends (exit, abort, SIGKILL),
// and then SIGKILLs every process group still registered. Not covered: a grandchild that leaves
// the group (setsid, setpgid, a shell with job control) and was not given PR_SET_PDEATHSIG itself.
// The guard stays a child of this process (waitpid(-1) or a count of children sees it); it holds
// none of this process's descriptors but its socket.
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
  /// The child gets SIGKILL when the thread that started it exits (PR_SET_PDEATHSIG: the thread,
  /// not the process, so start such a child from a thread that outlives it).
  bool die_with_parent = false;
  /// The child leads a process group of its own (its pid is the group's id), and what it starts
  /// stays in it unless it leaves: the destructor and kill_and_reap SIGKILL the whole group, and
  /// so does poll_exit once the child has ended by itself (no grandchild outlives its parent).
  /// With `die_with_parent`, the group guard SIGKILLs the group when this process ends.
  bool own_process_group = false;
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
  /// Non-blocking: the exit status (or 128 + the signal that ended it) once it has exited (and,
  /// with `own_process_group`, what was left of its group killed).
  std::optional<int> poll_exit() noexcept;
  /// The exit status if the child ends within `timeout`, polling every millisecond.
  std::optional<int> wait_exit(std::chrono::nanoseconds timeout) noexcept;
  /// SIGKILL (its group too, with `own_process_group`) and reap (nothing when it has exited
  /// already); returns the exit status.
  int kill_and_reap() noexcept;

 private:
  /// Reaps the exited child: its group killed first (while its zombie still holds the group's
  /// id, so the id cannot name another group yet), then unregistered from the group guard.
  void reap() noexcept;

  pid_t pid_ = -1;
  bool own_group_ = false;
  bool guarded_ = false;
  bool exited_ = false;
  int status_ = -1;
};

}  // namespace hapticd::tools
