#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>

#include "sources.hpp"

namespace hapticd::calibrate {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::optional<hand::Finger> opposition_finger(const std::string& pose) {
  if (pose == "thumb-index") return hand::Finger::kIndex;
  if (pose == "thumb-middle") return hand::Finger::kMiddle;
  if (pose == "thumb-ring") return hand::Finger::kRing;
  return std::nullopt;
}

class SimSource final : public SampleSource {
 public:
  SimSource(const SimSourceOptions& o, const calib::GloveProfile& glove,
            const calib_sim::PoseTruth& truth)
      : o_(o), hand_(o.seed, glove, truth, o.sim) {
    period_ns_ = static_cast<std::uint64_t>(1e9 / o.rate_hz);
    // The person starts with a relaxed, roughly flat hand.
    from_ = hand_.executed("a1");
    to_ = from_;
  }
  [[nodiscard]] int sensor_count() const override { return o_.sim.sensor_count; }
  [[nodiscard]] int bits() const override { return o_.sim.bits; }
  [[nodiscard]] std::string glove_id() const override { return "sim-" + std::to_string(o_.seed); }

  bool next(RawSample& out, std::string& /*error*/) override {
    t_ns_ += period_ns_;
    const double t = static_cast<double>(t_ns_) / 1e9;
    const double f = std::clamp((t - move_start_s_) / o_.move_s, 0.0, 1.0);
    hand::SensorAngles now{};
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
      now[i] = from_[i] + f * (to_[i] - from_[i]);
    if (t >= jerk_start_s_ && std::fmod(t - jerk_start_s_, 0.9) < 0.4) {
      // The mover flexes the index finger by 25 degrees and back, every 0.9 s.
      const double phase = std::fmod(t - jerk_start_s_, 0.9) / 0.4;
      now[static_cast<std::size_t>(hand::Sensor::kIndexMp)] +=
          25.0 * kDeg * std::sin(std::numbers::pi * phase);
    }
    out.t_ns = t_ns_;
    hand_.raw(now, out.raw);
    return true;
  }

  void cue(std::string_view pose_view, Cue cue) override {
    const std::string pose(pose_view);
    const double t = static_cast<double>(t_ns_) / 1e9;
    if (cue != Cue::kHold) jerk_start_s_ = 1e30;  // the fidgeting ends with the try
    if (cue == Cue::kInstruction) {
      const int n = ++prompts_[pose];
      const bool scripted = pose == o_.script_pose && n == 1;
      if (o_.script == Script::kSkipper && scripted) return;  // stays as it is
      // Where the hand is now becomes the start of the move.
      const double f = std::clamp((t - move_start_s_) / o_.move_s, 0.0, 1.0);
      for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
        from_[i] += f * (to_[i] - from_[i]);
      if (const auto finger = opposition_finger(pose); finger && o_.poser) {
        // Thumb tip on a fingertip: a touching pose of this hand from where it is now (each try
        // a fresh one); should the poser find none, the hand stays as it is.
        hand::SensorAngles touch{};
        to_ = o_.poser->find(o_.geometry, *finger, hand_.rng(), from_, touch) ? touch : from_;
      } else {
        to_ = n == 1 ? hand_.executed(pose) : hand_.redo(pose);
      }
      move_start_s_ = t + o_.reaction_s;
    } else if (cue == Cue::kHold) {
      if (o_.script == Script::kMover && pose == o_.script_pose && prompts_[pose] == 1) {
        jerk_start_s_ = t + 0.3;
      }
    }
  }

 private:
  SimSourceOptions o_;
  calib_sim::SimHand hand_;
  std::uint64_t period_ns_ = 10'000'000;
  std::uint64_t t_ns_ = 1'000'000'000;
  hand::SensorAngles from_{};
  hand::SensorAngles to_{};
  double move_start_s_ = -10.0;
  double jerk_start_s_ = 1e30;
  std::map<std::string, int> prompts_;
};

}  // namespace

std::unique_ptr<SampleSource> make_sim_source(const SimSourceOptions& options,
                                              const calib::GloveProfile& glove,
                                              const calib_sim::PoseTruth& truth) {
  return std::make_unique<SimSource>(options, glove, truth);
}

}  // namespace hapticd::calibrate
