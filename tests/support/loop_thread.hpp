// A stand-in's own thread (a fake bridge, a relay, a glove feeder): one step called again and
// again until the object goes, then joined.
#pragma once

#include <atomic>
#include <functional>
#include <thread>
#include <utility>

namespace hapticd::test {

/// Calls `step` on a thread of its own until stop() or destruction, which join it (a step under
/// way finishes first). Declare it as its owner's last member: it then starts after, and stops
/// before, everything its step uses.
class LoopThread {
 public:
  explicit LoopThread(std::function<void()> step)
      : thread_([this, step = std::move(step)] {
          while (!stop_.load())
            step();
        }) {}
  ~LoopThread() { stop(); }
  LoopThread(const LoopThread&) = delete;
  LoopThread& operator=(const LoopThread&) = delete;

  /// Ends the loop after the step under way and joins the thread; again, it does nothing.
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace hapticd::test
