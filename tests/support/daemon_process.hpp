// Runs the hapticd executable as a child process for tests: bounded waits everywhere, stderr
// captured to a file, the child and what it starts killed (SIGKILL) if a test leaves them running
// or the test process ends by any means.
#pragma once

#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/tools/process.hpp"
#include "test_files.hpp"
#include "time_scale.hpp"

namespace hapticd::test {

/// A fresh temporary folder, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "hapticd-test-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  std::string write(const std::string& name, const std::string& text) const {
    const auto p = path_ / name;
    std::ofstream(p) << text;
    return p.string();
  }

 private:
  std::filesystem::path path_;
};

/// A child process running an executable with arguments and extra environment variables
/// ("NAME=value"), its stdout and stderr to `output_path`: tools/common's spawner, with the waits
/// scaled under a sanitizer. It never outlives the test, even one that aborts (a fatal signal, a
/// sanitizer's abort, ctest's SIGKILL at a timeout, where no destructor runs): it gets
/// PR_SET_PDEATHSIG (SIGKILL) and a process group of its own, which the group guard
/// (hapticd/tools/process.hpp) kills when the test process ends, so what it starts goes too
/// unless it leaves the group (a grandchild that calls setsid, say; none of the project's do).
/// Start it from a thread that outlives it (the death signal follows the starting thread).
/// Killed (SIGKILL, its group with it) and reaped if a test leaves it running.
class ChildProcess {
 public:
  ChildProcess(const std::string& exe, const std::vector<std::string>& args,
               const std::vector<std::string>& env, const std::string& output_path)
      : process_(exe, args,
                 tools::SpawnOptions{.env = env,
                                     .output_path = output_path,
                                     .die_with_parent = true,
                                     .own_process_group = true}) {}

  [[nodiscard]] pid_t pid() const { return process_.pid(); }
  void signal(int sig) const { process_.signal(sig); }

  /// Exit status (or 128 + signal) if the child ended within `timeout` (scaled under a
  /// sanitizer, time_scale.hpp: a bound the product promises is checked by the caller).
  std::optional<int> wait_exit(std::chrono::milliseconds timeout) {
    return process_.wait_exit(scaled(timeout));
  }

 private:
  tools::ChildProcess process_;
};

/// A unix datagram socket standing in for systemd's NOTIFY_SOCKET.
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    path.copy(addr.sun_path, sizeof addr.sun_path - 1);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    timeval tv{0, 20'000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~NotifySocket() {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
  /// Collects messages until one contains `needle` or `timeout` (scaled under a sanitizer)
  /// passes; true when found.
  bool wait_for(const std::string& needle, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + scaled(timeout);
    for (const auto& m : messages_) {
      if (m.find(needle) != std::string::npos) return true;
    }
    while (std::chrono::steady_clock::now() < end) {
      char buf[4096];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) continue;
      messages_.emplace_back(buf, static_cast<std::size_t>(n));
      if (messages_.back().find(needle) != std::string::npos) return true;
    }
    return false;
  }
  [[nodiscard]] const std::vector<std::string>& messages() const { return messages_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<std::string> messages_;
};

/// Waits until `pred()` holds or `timeout` (scaled under a sanitizer) passes.
template <typename Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + scaled(timeout);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return pred();
}

}  // namespace hapticd::test
