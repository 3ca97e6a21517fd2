// Simulated users wearing simulated gloves, for hapticd-calib-eval and hapticd-calibrate's
// simulated source: hidden per-sensor gain/offset (sim::GloveSensorModel), +/-2 counts of noise,
// 8-bit quantisation, optional abduction/flexion cross-coupling, and pose-execution error (people
// do not reach the targets exactly: a per-pose, per-joint error, default 5 degrees).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "hapticd/calibration/capture.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/hand_model/constraints.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "hapticd/hand_model/sensors.hpp"

namespace hapticd::calib_sim {

/// What a pose asks of a hand: the target angle (rad) of the sensors the profiles name for it.
/// Built from profiles, first profile naming a pose wins (so list the most complete first).
class PoseTruth {
 public:
  explicit PoseTruth(const std::vector<const calib::PoseProfile*>& profiles);
  /// Nominal angle of a sensor in a pose; nullopt when the pose leaves it free.
  [[nodiscard]] std::optional<double> nominal(const std::string& pose, hand::Sensor s) const;
  [[nodiscard]] bool knows(const std::string& pose) const { return poses_.count(pose) != 0; }

 private:
  std::map<std::string, std::array<std::optional<double>, hand::kMaxSensors>> poses_;
};

// ---- feasibility (spec calibration.md section 3) -------------------------------------------

/// Random feasible hand poses of the hand model's constraint set (config/hand/constraints.ini):
/// every sensor uniform within its single-sensor bounds (the glove profile's range where the set
/// has none, e.g. the wrist), DIP = dip_per_pip x PIP + N(0, 10 deg) within range (constraint 9
/// is a ratio, not a row), then
///  - kUniform: drawn again until every row of the set holds (rejection: uniform over the
///    polytope; about one draw in 25 is kept), projected after 10000 misses (never seen);
///  - kProjected: the draw projected onto the polytope (hand::Projector). Every infeasible draw
///    lands on a face, so limit poses (spreads at 15 K, MPs at the 11-14 bounds) are
///    over-represented.
class FeasibleSampler {
 public:
  enum class Mode : std::uint8_t { kUniform, kProjected };
  /// Throws std::runtime_error when the set cannot be projected onto (see hand::Projector).
  FeasibleSampler(const hand::ConstraintSet& set, const calib::GloveProfile& glove,
                  Mode mode = Mode::kUniform);
  void sample(std::mt19937_64& rng, hand::SensorAngles& out);
  /// Largest row violation of a pose (rad, <= 0 when feasible).
  [[nodiscard]] double violation(const hand::SensorAngles& a) const noexcept {
    return projector_.max_violation_rad(a);
  }
  [[nodiscard]] std::uint64_t samples() const noexcept { return samples_; }
  [[nodiscard]] std::uint64_t draws() const noexcept { return draws_; }
  [[nodiscard]] std::uint64_t fallbacks() const noexcept { return fallbacks_; }

 private:
  hand::Projector projector_;
  Mode mode_;
  double dip_per_pip_;
  hand::SensorAngles lo_{}, hi_{};
  std::uint64_t samples_ = 0, draws_ = 0, fallbacks_ = 0;
};

// ---- fingertips (the hand model's forward kinematics) ---------------------------------------

/// Per finger (thumb, index, middle, ring, little), the distance (mm) between the fingertips of
/// two poses given as sensor angles (DIPs filled in), through joints_from_sensor_angles and
/// forward_kinematics in the wrist frame.
std::array<double, hand::kFingerCount> fingertip_error_mm(const hand::HandGeometry& geometry,
                                                          const hand::SensorAngles& truth,
                                                          const hand::SensorAngles& estimate);

/// Feasible opposition poses: the thumb tip touching one fingertip (calib::opposition_gap_m = 0),
/// inside the constraint set. From a start pose (the other fingers, spreads, palm arch) and a
/// random seed for the thumb's four sensors and the finger's MP, PIP, DIP (thumb: rotation 10-30,
/// MP 5-40, IP 0-50, abduction 20-80 degrees; finger MP 15-70, PIP 15-80, DIP 2/3 PIP +/- 10), a
/// minimum-norm Gauss-Newton walk on the gap over those seven sensors and the palm arch (seeded
/// 0-25), clamped into their ranges (the set's bounds, the glove profile's where the set has
/// none, e.g. the palm arch) and projected onto the set after every step, until the gap is under
/// tol_m. So each pose is a nearby feasible solution of
/// a random reach, not one canonical pinch.
class OppositionPoser {
 public:
  /// Throws std::runtime_error when the set cannot be projected onto (see hand::Projector).
  OppositionPoser(const hand::ConstraintSet& set, const calib::GloveProfile& glove);
  /// Fills out (start's other sensors kept, then projected) and returns true when a touching
  /// feasible pose was found within `tries` seeds; false otherwise (out is the last attempt).
  bool find(const hand::HandGeometry& geometry, hand::Finger finger, std::mt19937_64& rng,
            const hand::SensorAngles& start, hand::SensorAngles& out, double tol_m = 1e-4,
            int tries = 20);
  [[nodiscard]] double violation(const hand::SensorAngles& a) const noexcept {
    return projector_.max_violation_rad(a);
  }
  [[nodiscard]] std::uint64_t found() const noexcept { return found_; }
  [[nodiscard]] std::uint64_t seeds() const noexcept { return seeds_; }

 private:
  hand::Projector projector_;
  double dip_per_pip_;
  hand::SensorAngles lo_{}, hi_{};  // as FeasibleSampler's: the set's bounds, else the glove's
  std::uint64_t found_ = 0, seeds_ = 0;
};

/// Moves a pose into the feasible set by clamping (static ranges, then 10, then 11-14 by
/// repeated clamping). Not a projection: good enough to make executed poses anatomical.
void clamp_feasible(const calib::GloveProfile& glove, hand::SensorAngles& a);

struct SimOptions {
  int sensor_count = 22;
  int bits = 8;
  int noise_counts = 2;
  double execution_error_deg = 5.0;  ///< sd of the per-pose, per-joint execution error
  double coupling = 0.0;  ///< spread sensor reads + coupling * (MP flexion of the outer finger)
};

/// One simulated person wearing one simulated glove.
class SimHand {
 public:
  SimHand(std::uint64_t seed, const calib::GloveProfile& glove, const PoseTruth& truth,
          const SimOptions& options);

  /// The angles this person actually holds in a pose (drawn once per pose, then fixed):
  /// nominal + execution error, free sensors uniform in range, made feasible.
  const hand::SensorAngles& executed(const std::string& pose);
  /// The person does the pose again: a fresh execution error.
  const hand::SensorAngles& redo(const std::string& pose);

  /// Raw counts (record order) for true angles: cross-coupling, hidden gain/offset, noise,
  /// quantisation, saturation.
  void raw(const hand::SensorAngles& true_angles, hand::RawCounts& out);
  /// The same with the noise drawn from `noise_rng` (a stream of its own, so that adding
  /// captures of a new kind leaves the person's other draws as they were).
  void raw(const hand::SensorAngles& true_angles, hand::RawCounts& out, std::mt19937_64& noise_rng);

  [[nodiscard]] const sim::GloveSensorModel& glove_model() const noexcept { return model_; }
  [[nodiscard]] const SimOptions& options() const noexcept { return options_; }
  std::mt19937_64& rng() noexcept { return rng_; }

 private:
  const calib::GloveProfile& glove_;
  const PoseTruth& truth_;
  SimOptions options_;
  sim::GloveSensorModel model_;
  std::mt19937_64 rng_;
  std::map<std::string, hand::SensorAngles> executed_;
};

/// Streams a simulated capture into calib::PoseCapture: the hand moves from `from` to `to` over
/// move_s, then holds still; samples every period_ns from t_ns (advanced). Returns the estimate
/// (raw, Sensor order) or nullopt when the capture failed. noise_rng: see SimHand::raw.
std::optional<hand::SensorAngles> simulate_capture(SimHand& hand, const hand::SensorAngles& from,
                                                   const hand::SensorAngles& to,
                                                   const calib::CaptureSettings& settings,
                                                   std::uint64_t& t_ns, double move_s = 0.6,
                                                   std::uint64_t period_ns = 10'000'000,
                                                   std::mt19937_64* noise_rng = nullptr);

}  // namespace hapticd::calib_sim
