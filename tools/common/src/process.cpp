#include "hapticd/tools/process.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace hapticd::tools {
namespace {

/// The inherited environment with `extra` added, an entry of the same name replaced.
std::vector<std::string> child_environment(const std::vector<std::string>& extra) {
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e)
    env.emplace_back(*e);
  for (const auto& x : extra) {
    const std::string name = x.substr(0, x.find('=') + 1);
    std::erase_if(env, [&](const std::string& e) { return e.compare(0, name.size(), name) == 0; });
    env.push_back(x);
  }
  return env;
}

std::vector<char*> pointers(std::vector<std::string>& strings) {
  std::vector<char*> p;
  p.reserve(strings.size() + 1);
  for (auto& s : strings)
    p.push_back(s.data());
  p.push_back(nullptr);
  return p;
}

int decode(int wait_status) {
  return WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 128 + WTERMSIG(wait_status);
}

/// Every signal to its default action and none blocked (a forked child: async-signal-safe).
void default_signals() noexcept {
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  for (int s = 1; s < NSIG; ++s)
    ::sigaction(s, &dfl, nullptr);
  sigset_t none;
  sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
}

// The group guard (process.hpp). One message per registration: the group's id as an int32,
// negative to unregister it. SOCK_SEQPACKET keeps messages whole with many senders.
constexpr int kGuardFd = 3;
constexpr int kGuardMaxGroups = 1024;  ///< groups registered at once; more go unguarded
std::mutex g_guard_mutex;
int g_guard_fd = -1;  ///< this process's end (close-on-exec); -1 until the guard is started

/// The guard's whole life, in a forked copy of a possibly multi-threaded process: only
/// async-signal-safe calls. It keeps no descriptor of its parent's but its socket (a pty or a
/// socket of the test's held open here would hide a hang-up), ignores the signals a terminal or a
/// group kill sends, and leaves the parent's session, so that only the end-of-file ends it.
[[noreturn]] void run_group_guard(int socket_fd) noexcept {
  if (socket_fd != kGuardFd) ::dup2(socket_fd, kGuardFd);
  const int null = ::open("/dev/null", O_RDWR);
  for (int fd = 0; fd < 3; ++fd) {
    if (null >= 0 && null != fd) ::dup2(null, fd);
  }
  if (::close_range(kGuardFd + 1, ~0U, 0) != 0) {
    for (int fd = kGuardFd + 1; fd < 65536; ++fd)
      ::close(fd);
  }
  default_signals();
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  for (int s : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE, SIGTSTP, SIGTTIN, SIGTTOU})
    ::sigaction(s, &ign, nullptr);
  ::setsid();
  const sched_param normal{};  // a real-time parent's priority is not the guard's
  ::sched_setscheduler(0, SCHED_OTHER, &normal);
  pid_t groups[kGuardMaxGroups];
  int count = 0;
  for (;;) {
    std::int32_t v = 0;
    const ssize_t n = ::recv(kGuardFd, &v, sizeof v, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the parent has ended: every descriptor of its end is closed
    if (n != sizeof v) continue;
    if (v > 0 && count < kGuardMaxGroups) {
      groups[count++] = v;
    } else if (v < 0) {
      for (int i = 0; i < count; ++i) {
        if (groups[i] == -v) {
          groups[i] = groups[--count];
          break;
        }
      }
    }
  }
  for (int i = 0; i < count; ++i)
    ::kill(-groups[i], SIGKILL);
  ::_exit(0);
}

/// This process's end of the socket to its group guard, the guard forked on the first call.
int group_guard_fd() {
  const std::lock_guard lock(g_guard_mutex);
  if (g_guard_fd >= 0) return g_guard_fd;
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0)
    throw std::runtime_error(std::string("process group guard: socketpair: ") +
                             std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    ::close(sv[0]);
    ::close(sv[1]);
    throw std::runtime_error(std::string("process group guard: fork: ") + std::strerror(e));
  }
  if (pid == 0) {
    ::close(sv[0]);
    run_group_guard(sv[1]);
  }
  ::close(sv[1]);
  g_guard_fd = sv[0];
  return g_guard_fd;
}

/// Tells the guard about group `v` (negative: forget it); async-signal-safe, never SIGPIPE.
void guard_send(int fd, std::int32_t v) noexcept {
  while (::send(fd, &v, sizeof v, MSG_NOSIGNAL) < 0 && errno == EINTR) {
  }
}

}  // namespace

ChildProcess::ChildProcess(const std::string& exe, const std::vector<std::string>& args,
                           const SpawnOptions& options) {
  std::vector<std::string> argv_s{exe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<std::string> env_s = child_environment(options.env);
  std::vector<char*> argv = pointers(argv_s);
  std::vector<char*> envp = pointers(env_s);
  sigset_t none;
  sigemptyset(&none);
  own_group_ = options.own_process_group;

  if (options.die_with_parent) {
    // Everything the child needs is built above: between fork and execve it calls only
    // async-signal-safe functions.
    const int guard = own_group_ ? group_guard_fd() : -1;
    const pid_t parent = ::getpid();
    const char* out = options.output_path.empty() ? nullptr : options.output_path.c_str();
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error(exe + ": fork: " + std::strerror(errno));
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);  // the parent died before prctl took effect
      if (own_group_) ::setpgid(0, 0);
      // Registered before execve, so before anything it starts: the guard cannot see the
      // parent's end-of-file first, as this child holds a copy of the descriptor until execve.
      if (guard >= 0) guard_send(guard, static_cast<std::int32_t>(::getpid()));
      if (out != nullptr) {
        const int fd = ::open(out, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (fd >= 0) {
          ::dup2(fd, STDOUT_FILENO);
          ::dup2(fd, STDERR_FILENO);
        }
      }
      default_signals();
      ::execve(exe.c_str(), argv.data(), envp.data());
      ::_exit(127);
    }
    // The child makes its group too; this call makes it exist before a kill of the group here
    // (EACCES once the child has run execve, by which time it has).
    if (own_group_) (void)::setpgid(pid_, pid_);
    guarded_ = guard >= 0;
    return;
  }

  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attr;
  posix_spawn_file_actions_init(&actions);
  posix_spawnattr_init(&attr);
  if (!options.output_path.empty()) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, options.output_path.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  }
  sigset_t all;
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  short flags = POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF;
  if (own_group_) {
    posix_spawnattr_setpgroup(&attr, 0);
    flags |= POSIX_SPAWN_SETPGROUP;
  }
  posix_spawnattr_setflags(&attr, flags);
  const int rc = ::posix_spawn(&pid_, exe.c_str(), &actions, &attr, argv.data(), envp.data());
  posix_spawnattr_destroy(&attr);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    pid_ = -1;
    throw std::runtime_error(exe + ": cannot start: " + std::strerror(rc));
  }
}

ChildProcess::~ChildProcess() {
  (void)kill_and_reap();
}

void ChildProcess::signal(int sig) const noexcept {
  if (pid_ > 0 && !exited_) ::kill(pid_, sig);
}

std::optional<int> ChildProcess::poll_exit() noexcept {
  if (exited_) return status_;
  if (pid_ <= 0) return std::nullopt;
  if (own_group_) {  // seen without reaping, so that reap() can kill the rest of the group
    siginfo_t info{};
    if (::waitid(P_PID, static_cast<id_t>(pid_), &info, WEXITED | WNOHANG | WNOWAIT) != 0 ||
        info.si_pid != pid_)
      return std::nullopt;
    reap();
    return status_;
  }
  int st = 0;
  if (::waitpid(pid_, &st, WNOHANG) == pid_) {
    exited_ = true;
    status_ = decode(st);
    return status_;
  }
  return std::nullopt;
}

std::optional<int> ChildProcess::wait_exit(std::chrono::nanoseconds timeout) noexcept {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (auto s = poll_exit()) return s;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return poll_exit();
}

int ChildProcess::kill_and_reap() noexcept {
  if (exited_ || pid_ <= 0) return status_;
  ::kill(pid_, SIGKILL);
  reap();
  return status_;
}

void ChildProcess::reap() noexcept {
  if (own_group_) ::kill(-pid_, SIGKILL);
  int st = 0;
  while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
  }
  exited_ = true;
  status_ = decode(st);
  if (guarded_) {
    const std::lock_guard lock(g_guard_mutex);
    guard_send(g_guard_fd, -static_cast<std::int32_t>(pid_));
  }
}

}  // namespace hapticd::tools
