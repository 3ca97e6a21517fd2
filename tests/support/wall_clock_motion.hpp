// The simulated person of the calibration tests: moves (raised cosine, move_s) to whatever pose the
// test sets, from a given moment on the wall clock (steady_clock), and holds it. A motion source
// for sim::SimGloveServer, read from its streaming thread.
#pragma once

#include <chrono>
#include <cmath>
#include <mutex>
#include <numbers>

#include "hapticd/drivers/sim/motion.hpp"

namespace hapticd::test {

class WallClockMotion final : public sim::MotionSource {
 public:
  using Clock = std::chrono::steady_clock;

  explicit WallClockMotion(double move_s) : move_s_(move_s) {}
  void angles_at(double, hand::SensorAngles& out) const noexcept override {
    const std::lock_guard<std::mutex> lock(mu_);
    out = at(Clock::now());
  }
  /// From where the hand is at `start` (now, or a moment before or after) to `target`.
  void go_to(const hand::SensorAngles& target, Clock::time_point start = Clock::now()) {
    const std::lock_guard<std::mutex> lock(mu_);
    from_ = at(start);
    to_ = target;
    start_ = start;
  }

 private:
  hand::SensorAngles at(Clock::time_point now) const noexcept {
    const double t = std::chrono::duration<double>(now - start_).count();
    const double f = t <= 0.0       ? 0.0
                     : t >= move_s_ ? 1.0
                                    : 0.5 - 0.5 * std::cos(std::numbers::pi * t / move_s_);
    hand::SensorAngles a{};
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
      a[i] = from_[i] + f * (to_[i] - from_[i]);
    return a;
  }
  mutable std::mutex mu_;
  double move_s_;
  hand::SensorAngles from_{}, to_{};
  Clock::time_point start_{};
};

}  // namespace hapticd::test
