#include "hapticd/drivers/sim/glove_sensor_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sensor_ranges.hpp"

namespace hapticd::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

}  // namespace

GloveSensorModel GloveSensorModel::random_glove(std::uint64_t seed, int sensor_count, int bits) {
  GloveSensorModel m;
  m.sensor_count = sensor_count;
  m.bits = bits;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> span_counts(60.0, 230.0);
  const double scale = bits == 12 ? 16.0 : 1.0;
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    const double range_rad = detail::sensor_range_deg(static_cast<hand::Sensor>(i)).sweep * kDeg;
    const double span = span_counts(rng) * scale;
    m.gain_rad[i] = range_rad / span;
    // Angle 0 sits low enough that the whole span stays inside 40..220 (x16 for 12-bit).
    const double lo = 40.0 * scale;
    const double hi = 220.0 * scale - span;
    std::uniform_real_distribution<double> off(lo, std::max(lo, hi));
    m.offset[i] = off(rng);
  }
  return m;
}

void GloveSensorModel::sample(const hand::SensorAngles& true_angles_rad, std::mt19937_64& rng,
                              hand::RawCounts& raw_out) const noexcept {
  const hand::SensorLayout* layout = hand::layout_for(sensor_count);
  if (layout == nullptr) return;
  std::uniform_int_distribution<int> noise(-noise_counts, noise_counts);
  for (int i = 0; i < layout->count; ++i) {
    const auto s = static_cast<std::size_t>(layout->order[static_cast<std::size_t>(i)]);
    const double ideal = true_angles_rad[s] / gain_rad[s] + offset[s];
    const double noisy = std::round(ideal) + (noise_counts > 0 ? noise(rng) : 0);
    const double clamped = std::clamp(noisy, 1.0, static_cast<double>(max_raw()));
    raw_out[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(clamped);
  }
}

calib::Calibration truth_calibration(const GloveSensorModel& model, double gain_scale,
                                     bool right_hand) {
  calib::Calibration c;
  c.sensor_count = model.sensor_count;
  c.bits = model.bits;
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    c.gain_rad_per_count[i] = model.gain_rad[i] * gain_scale;
    c.offset_counts[i] = model.offset[i];
    c.source[i] = calib::SensorSource::kFitted;
  }
  c.meta = {"sim",   right_hand ? "right" : "left", "hapticd-sim", "sim-truth",
            "truth", "1970-01-01T00:00:00Z"};
  return c;
}

}  // namespace hapticd::sim
