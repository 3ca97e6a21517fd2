// A stand-in for the acquisition thread, for tests of the servo's own loop (daemon/src: include it
// with daemon/src on the include path): live glove records into the servo's input buffer.
#pragma once

#include <chrono>
#include <cstdint>
#include <thread>

#include "log.hpp"  // monotonic_ns
#include "loop_thread.hpp"
#include "stages.hpp"
#include "triple_buffer.hpp"

namespace hapticd::test {

/// Writes a record into `glove` every `period` from a thread of its own, until stop() or
/// destruction: 22 sensors, health ok, seq 1, 2, 3, ..., host time the monotonic clock's now, and
/// raw counts all seq % 250 where `ramp` (else all zero).
class GloveFeeder {
 public:
  GloveFeeder(daemon::TripleBuffer<daemon::GloveInput>& glove, std::chrono::milliseconds period,
              bool ramp)
      : glove_(glove), period_(period), ramp_(ramp) {}

  /// Ends the feed after the record under way (again, it does nothing).
  void stop() { thread_.stop(); }

 private:
  void feed() {
    daemon::GloveInput in;
    in.host_time_ns = daemon::monotonic_ns();
    in.seq = ++seq_;
    in.sensor_count = 22;
    if (ramp_) in.raw.fill(static_cast<std::uint16_t>(seq_ % 250));
    in.health = daemon::DeviceHealth::kOk;
    glove_.write(in);
    std::this_thread::sleep_for(period_);
  }

  daemon::TripleBuffer<daemon::GloveInput>& glove_;
  std::chrono::milliseconds period_;
  bool ramp_;
  std::uint64_t seq_ = 0;
  LoopThread thread_{[this] { feed(); }};
};

}  // namespace hapticd::test
