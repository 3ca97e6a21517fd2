// The simulated glove's sensor model: the inverse of the calibration model, with noise and limits.
#include <gtest/gtest.h>

#include <cmath>

#include "hapticd/drivers/sim/glove_sensor_model.hpp"

using hapticd::sim::GloveSensorModel;
namespace hand = hapticd::hand;

TEST(GloveSensorModel, DeterministicPerSeedAndDifferentAcrossSeeds) {
  const auto a = GloveSensorModel::random_glove(42);
  const auto b = GloveSensorModel::random_glove(42);
  const auto c = GloveSensorModel::random_glove(43);
  EXPECT_EQ(a.gain_rad, b.gain_rad);
  EXPECT_EQ(a.offset, b.offset);
  EXPECT_NE(a.gain_rad, c.gain_rad);
}

TEST(GloveSensorModel, InverseOfCalibrationWithinNoise) {
  auto m = GloveSensorModel::random_glove(1);
  std::mt19937_64 rng(5);
  hand::SensorAngles angles{};
  for (std::size_t i = 0; i < angles.size(); ++i)
    angles[i] = 0.2 + 0.01 * static_cast<double>(i);
  hand::RawCounts raw{};
  const auto* layout = hand::layout_for(22);
  for (int trial = 0; trial < 200; ++trial) {
    m.sample(angles, rng, raw);
    for (int i = 0; i < 22; ++i) {
      const auto s = static_cast<std::size_t>(layout->order[static_cast<std::size_t>(i)]);
      const double ideal = angles[s] / m.gain_rad[s] + m.offset[s];
      const double got = raw[static_cast<std::size_t>(i)];
      ASSERT_LE(std::abs(got - std::round(ideal)), 2.0) << "sensor " << i;
      // angle = gain * (raw - offset), within the noise (plus half a count of quantisation).
      ASSERT_NEAR(m.gain_rad[s] * (got - m.offset[s]), angles[s], m.gain_rad[s] * 2.5);
    }
  }
}

TEST(GloveSensorModel, TruthCalibrationRecoversTheAnglesToQuantisation) {
  auto m = GloveSensorModel::random_glove(3);
  m.noise_counts = 0;
  std::mt19937_64 rng(1);
  hand::SensorAngles angles{};
  for (std::size_t i = 0; i < angles.size(); ++i)
    angles[i] = 0.1 + 0.002 * static_cast<double>(i);  // inside every sensor's range
  hand::RawCounts raw{};
  m.sample(angles, rng, raw);
  const auto cal = truth_calibration(m);
  EXPECT_EQ(cal.sensor_count, m.sensor_count);
  EXPECT_EQ(cal.bits, m.bits);
  EXPECT_EQ(cal.meta.method, "truth");
  hand::SensorAngles got{};
  cal.apply(raw, got);
  for (std::size_t i = 0; i < 22; ++i)  // half a count of rounding
    EXPECT_NEAR(got[i], angles[i], 0.5 * m.gain_rad[i] + 1e-12) << "sensor " << i;
  // Another gain scale is another calibration; the left hand says so in its metadata.
  const auto scaled = truth_calibration(m, 2.0, false);
  EXPECT_DOUBLE_EQ(scaled.gain_rad_per_count[5], 2.0 * m.gain_rad[5]);
  EXPECT_EQ(scaled.meta.hand, "left");
}

TEST(GloveSensorModel, NoiseSpansPlusMinusTwoAndZeroNoiseIsExact) {
  auto m = GloveSensorModel::random_glove(2);
  std::mt19937_64 rng(9);
  hand::SensorAngles angles{};
  angles.fill(0.3);
  hand::RawCounts raw{};
  int lo = 100, hi = -100;
  const double ideal = std::round(angles[0] / m.gain_rad[0] + m.offset[0]);
  for (int t = 0; t < 500; ++t) {
    m.sample(angles, rng, raw);
    lo = std::min(lo, static_cast<int>(raw[0] - ideal));
    hi = std::max(hi, static_cast<int>(raw[0] - ideal));
  }
  EXPECT_EQ(lo, -2);
  EXPECT_EQ(hi, 2);
  m.noise_counts = 0;
  m.sample(angles, rng, raw);
  EXPECT_EQ(raw[0], ideal);
}

TEST(GloveSensorModel, SaturatesToTheAdcRangeAndSkipsMissingSensors) {
  auto m = GloveSensorModel::random_glove(3, 18);
  std::mt19937_64 rng(1);
  hand::SensorAngles angles{};
  angles.fill(100.0);  // far past any sensor's range
  hand::RawCounts raw{};
  raw.fill(7777);
  m.sample(angles, rng, raw);
  for (int i = 0; i < 18; ++i)
    EXPECT_EQ(raw[static_cast<std::size_t>(i)], 255);
  for (int i = 18; i < 22; ++i)
    EXPECT_EQ(raw[static_cast<std::size_t>(i)], 7777);  // untouched
  angles.fill(-100.0);
  m.sample(angles, rng, raw);
  for (int i = 0; i < 18; ++i)
    EXPECT_EQ(raw[static_cast<std::size_t>(i)], 1);
  auto m12 = GloveSensorModel::random_glove(3, 22, 12);
  EXPECT_EQ(m12.max_raw(), 4094);
  angles.fill(100.0);
  m12.sample(angles, rng, raw);
  EXPECT_EQ(raw[0], 4094);
}

TEST(GloveSensorModel, SpansAndOffsetsInTheDocumentedRange) {
  const auto m = GloveSensorModel::random_glove(11);
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    EXPECT_GT(m.gain_rad[i], 0.0);
    EXPECT_GE(m.offset[i], 40.0);
    EXPECT_LE(m.offset[i], 220.0);
  }
}
