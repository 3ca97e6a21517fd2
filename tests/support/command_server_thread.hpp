// A CommandServer polled on a thread of its own, for the tests that call the command service
// from clients or tool processes (tests/daemon/dds: command_test, tools_test).
#pragma once

#include <atomic>
#include <chrono>
#include <thread>

#include "hapticd/daemon/dds/command.hpp"

namespace hapticd::daemon::dds::test {

/// Polls `server` every 20 ms from start() until the object is destroyed (declare it after the
/// server, so that it stops first). Not started, the server is the test's to poll.
class CommandServerThread {
 public:
  explicit CommandServerThread(CommandServer& server) : server_(server) {}
  CommandServerThread(const CommandServerThread&) = delete;
  CommandServerThread& operator=(const CommandServerThread&) = delete;
  ~CommandServerThread() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

  void start() {
    thread_ = std::thread([this] {
      while (!stop_)
        server_.poll(std::chrono::milliseconds(20));
    });
  }

 private:
  CommandServer& server_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace hapticd::daemon::dds::test
