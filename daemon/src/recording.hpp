// The daemon records itself ([record], docs/RECORDING.md "The daemon records itself"): readers on
// the daemon's own participant (hapticd::daemon_bag's TopicTap), drained by a thread of their own
// at normal priority into rosbag2 bags in record.folder, a new bag each record.bag_size_mib, and
// recording stopped (the daemon goes on) once the folder holds record.total_size_mib. Nothing of
// it runs on the servo thread: the samples are the ones the publisher thread writes to DDS.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/daemon/bag/topics.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/daemon/dds/entity.hpp"

namespace hapticd::daemon::detail {

class SelfRecorder {
 public:
  /// Checks the folder (created if missing; it must be a writable folder: else throws
  /// std::runtime_error naming it and why), creates the readers on `participant` (which must
  /// outlive this) and opens the first bag. Does not start the thread yet.
  SelfRecorder(const RecordConfig& config, const dds::Participant& participant);
  SelfRecorder(const SelfRecorder&) = delete;
  SelfRecorder& operator=(const SelfRecorder&) = delete;
  /// stop().
  ~SelfRecorder();

  void start();
  /// Drains what is waiting, closes the bag (metadata written) and joins the thread.
  void stop() noexcept;

  /// "recording", "stopped: ..." (the total limit reached, a storage error), for the status reply.
  [[nodiscard]] std::string state() const;
  [[nodiscard]] std::string current_bag() const;
  [[nodiscard]] std::uint64_t messages() const noexcept {
    return messages_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] unsigned bags() const noexcept { return bags_.load(std::memory_order_relaxed); }

 private:
  struct Impl;
  void run() noexcept;
  /// Closes the open bag (metadata written) and takes the folder's size again.
  void close_bag();
  /// close_bag(), then the session's next bag.
  void rotate();
  void set_state(std::string s);

  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> messages_{0};
  std::atomic<unsigned> bags_{0};
  mutable std::mutex state_mutex_;  // the state strings: recorder thread and control thread only
  std::string state_ = "recording";
  std::string current_bag_;
};

}  // namespace hapticd::daemon::detail
