// The simulated glove's sensors: true joint angles in, raw counts out, like a real CyberGlove.
#pragma once

#include <cstdint>
#include <random>

#include "hapticd/calibration/calibration.hpp"
#include "hapticd/hand_model/sensors.hpp"

namespace hapticd::sim {

/// Hidden per-sensor response of one simulated glove on one hand:
/// raw = round(angle / gain + offset + noise), saturated to the ADC range.
/// This is the inverse of the calibration model angle = gain * (raw - offset).
struct GloveSensorModel {
  int sensor_count = 22;          ///< 18 or 22
  int bits = 8;                   ///< 8 (1..255) or 12 (1..4094)
  hand::SensorAngles gain_rad{};  ///< true gain per sensor (rad per count), sensor order
  hand::SensorAngles offset{};    ///< true offset per sensor (counts), sensor order
  int noise_counts = 2;           ///< uniform integer noise in [-noise, +noise]

  /// Largest raw value of the ADC (255 or 4094); the smallest is 1 (0 is never data).
  [[nodiscard]] int max_raw() const noexcept { return bits == 12 ? 4094 : 255; }

  /// Typical glove: spans of roughly 60..230 counts over each sensor's anatomical range, drawn
  /// with the given seed; flexion sensors rise with flexion, offsets keep raw inside 40..220.
  static GloveSensorModel random_glove(std::uint64_t seed, int sensor_count = 22, int bits = 8);

  /// Raw counts in the glove's record order for true angles given in sensor order.
  /// Deterministic for a given rng state; no allocation.
  void sample(const hand::SensorAngles& true_angles_rad, std::mt19937_64& rng,
              hand::RawCounts& raw_out) const noexcept;
};

/// The calibration that inverts `model` exactly, each gain times `gain_scale`: what a perfect
/// calibration session of the simulated glove would give (another scale gives a different, still
/// valid one). Metadata: user "sim", glove "hapticd-sim", profile "sim-truth", method "truth",
/// created at the Unix epoch; callers that care set their own.
calib::Calibration truth_calibration(const GloveSensorModel& model, double gain_scale = 1.0,
                                     bool right_hand = true);

}  // namespace hapticd::sim
