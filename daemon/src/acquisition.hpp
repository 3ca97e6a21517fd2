// An acquisition thread per input device: reads the glove (blocking with a timeout, never on the
// servo thread) and hands each record to the servo thread through a triple buffer.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "hapticd/calibration/calibration.hpp"
#include "stages.hpp"
#include "triple_buffer.hpp"

namespace hapticd::daemon {

enum class ReadStatus : std::uint8_t {
  kRecord,   ///< `out` holds a new record
  kTimeout,  ///< nothing within the timeout (the source may be reconnecting: see health())
  kError,    ///< the device failed (the source reconnects by itself on the next reads)
  kClosed,   ///< stop() was called
};

/// The glove seam: implemented on drivers::GloveSession (adapters), or by test fakes.
/// Who the glove says it is (its replies to ?R, ?i and ?V at the last connect); empty when it has
/// not connected yet or gave none.
struct GloveIdentity {
  std::string hand;  ///< "right", "left" or "" (unknown)
  std::string info;
  std::string version;
  friend bool operator==(const GloveIdentity&, const GloveIdentity&) = default;
};

class GloveSource {
 public:
  virtual ~GloveSource() = default;
  /// From any thread but the servo's (it may take a lock the reading thread takes at connect).
  [[nodiscard]] virtual GloveIdentity identity() const { return {}; }
  /// Why the glove last failed (connect refused, lost link...), "" if it never did. Same threads
  /// as identity().
  [[nodiscard]] virtual std::string last_error() const { return {}; }
  /// Waits up to timeout_ns for the next record; fills raw, seq, time, sensor count and counters.
  virtual ReadStatus read(GloveInput& out, std::int64_t timeout_ns) noexcept = 0;
  [[nodiscard]] virtual DeviceHealth health() const noexcept = 0;
  /// Unblocks read() and closes the device (any thread).
  virtual void stop() noexcept = 0;
};

/// Where raw records go besides the servo thread (the DDS glove_raw topic). Never blocks.
class RawSink {
 public:
  virtual ~RawSink() = default;
  virtual void push(const GloveInput& in) noexcept = 0;
};

/// Runs one GloveSource on its own thread.
class Acquisition {
 public:
  Acquisition(std::unique_ptr<GloveSource> source, TripleBuffer<GloveInput>& out,
              std::int64_t read_timeout_ns, RawSink* raw = nullptr);
  ~Acquisition();  ///< stop()s
  Acquisition(const Acquisition&) = delete;
  Acquisition& operator=(const Acquisition&) = delete;

  /// Starts the thread; `priority` > 0 asks for SCHED_FIFO (the result is returned: "" when
  /// granted or not asked, otherwise why it was refused).
  std::string start(int priority);
  void stop() noexcept;
  [[nodiscard]] std::uint64_t records() const noexcept { return records_.load(); }
  [[nodiscard]] GloveIdentity identity() const { return source_->identity(); }
  [[nodiscard]] std::string glove_error() const { return source_->last_error(); }

 private:
  void run() noexcept;

  std::unique_ptr<GloveSource> source_;
  TripleBuffer<GloveInput>& out_;
  std::int64_t timeout_ns_;
  RawSink* raw_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> records_{0};
  calib::Deadband deadband_{1};  // the acquisition thread's: every record, in arrival order
  std::uint8_t deadband_bits_ = 8;
  std::thread thread_;
};

}  // namespace hapticd::daemon
