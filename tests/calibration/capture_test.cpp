#include "hapticd/calibration/capture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

namespace {

using hapticd::calib::CaptureSettings;
using hapticd::calib::CaptureStatus;
using hapticd::calib::PoseCapture;
using hapticd::hand::RawCounts;
using hapticd::hand::Sensor;

constexpr std::uint64_t kPeriodNs = 10'000'000;  // 100 Hz

CaptureSettings settings() {
  CaptureSettings s;
  s.window_s = 0.5;
  s.still_spread_counts = 6;
  s.moved_spread_counts = 10;
  s.capture_s = 1.0;
  s.timeout_s = 5.0;
  s.trim_fraction = 0.25;
  return s;
}

// Feeds samples produced by f(t_s) (+/-2 noise) until the capture ends or max_s passes.
template <typename F>
CaptureStatus run(PoseCapture& c, F f, double max_s, std::uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> noise(-2, 2);
  c.start(0);
  for (std::uint64_t t = kPeriodNs; t <= static_cast<std::uint64_t>(max_s * 1e9); t += kPeriodNs) {
    RawCounts raw{};
    for (std::size_t i = 0; i < 22; ++i) {
      raw[i] =
          static_cast<std::uint16_t>(std::lround(f(static_cast<double>(t) / 1e9, i)) + noise(rng));
    }
    const auto st = c.feed(t, raw);
    if (st != CaptureStatus::kSettling && st != CaptureStatus::kCapturing) return st;
  }
  return c.status();
}

TEST(PoseCapture, EveryStatusHasItsName) {
  const std::string names[] = {"settling", "capturing", "done", "moved", "not settled", "unknown"};
  for (std::uint8_t i = 0; i < std::size(names); ++i)
    EXPECT_EQ(hapticd::calib::capture_status_name(static_cast<CaptureStatus>(i)), names[i]);
}

TEST(PoseCapture, StillHandIsCapturedWithRobustEstimate) {
  PoseCapture c(settings(), 22);
  const auto st = run(
      c, [](double, std::size_t i) { return 100.0 + static_cast<double>(i); }, 10.0);
  ASSERT_EQ(st, CaptureStatus::kDone);
  EXPECT_NEAR(c.elapsed_s(), 1.5, 0.05);  // one window to judge stillness, then the stretch
  EXPECT_DOUBLE_EQ(c.progress(), 1.0);
  for (std::size_t i = 0; i < 22; ++i) {
    EXPECT_NEAR(c.estimate()[i], 100.0 + static_cast<double>(i), 0.6) << i;
  }
}

TEST(PoseCapture, WaitsForStillnessAndIgnoresTheMovement) {
  // Sensor 5 sweeps 60 -> 160 over 2 s, then holds: the estimate is the held value.
  PoseCapture c(settings(), 22);
  const auto st = run(
      c, [](double t, std::size_t i) { return i == 5 ? 60.0 + 50.0 * std::min(t, 2.0) : 120.0; },
      10.0);
  ASSERT_EQ(st, CaptureStatus::kDone);
  EXPECT_GT(c.elapsed_s(), 2.5);
  EXPECT_NEAR(c.estimate()[5], 160.0, 0.6);
}

TEST(PoseCapture, NeverStillIsReportedNotAveraged) {
  PoseCapture c(settings(), 22);
  const auto st = run(
      c, [](double t, std::size_t i) { return i == 12 ? 120.0 + 20.0 * std::sin(3.0 * t) : 90.0; },
      20.0);
  EXPECT_EQ(st, CaptureStatus::kNotSettled);
  EXPECT_NEAR(c.elapsed_s(), 5.0, 0.02);
  EXPECT_EQ(c.worst_sensor(), Sensor::kRingPip);
  EXPECT_EQ(c.estimate()[12], 0.0);
}

TEST(PoseCapture, MovingDuringTheStretchIsReported) {
  // Still for 1 s (stretch starts at 0.5 s), then sensor 8 jumps by 15 counts.
  PoseCapture c(settings(), 22);
  const auto st = run(
      c, [](double t, std::size_t i) { return i == 8 && t > 1.0 ? 115.0 : 100.0; }, 10.0);
  EXPECT_EQ(st, CaptureStatus::kMoved);
  EXPECT_EQ(c.worst_sensor(), Sensor::kMiddlePip);
}

TEST(PoseCapture, WristMovementDoesNotCount) {
  PoseCapture c(settings(), 22);
  const auto st = run(
      c, [](double t, std::size_t i) { return i >= 20 ? 120.0 + 30.0 * std::sin(5.0 * t) : 100.0; },
      10.0);
  EXPECT_EQ(st, CaptureStatus::kDone);
}

TEST(PoseCapture, EighteenSensorGloveMapsRecordToSensor) {
  PoseCapture c(settings(), 18);
  const auto st = run(
      c, [](double, std::size_t i) { return 50.0 + 5.0 * static_cast<double>(i); }, 10.0);
  ASSERT_EQ(st, CaptureStatus::kDone);
  // Record index 6 of an 18-sensor glove is the middle MP.
  EXPECT_NEAR(c.estimate()[static_cast<std::size_t>(Sensor::kMiddleMp)], 80.0, 0.6);
  EXPECT_EQ(c.estimate()[static_cast<std::size_t>(Sensor::kIndexDip)], 0.0);
}

TEST(PoseCapture, OutOfOrderSamplesAreIgnored) {
  PoseCapture c(settings(), 22);
  c.start(0);
  RawCounts a{};
  a.fill(100);
  RawCounts b{};
  b.fill(200);
  c.feed(100 * kPeriodNs, a);
  c.feed(50 * kPeriodNs, b);   // earlier: ignored
  c.feed(100 * kPeriodNs, b);  // same time: ignored
  EXPECT_NEAR(c.elapsed_s(), 1.0, 1e-9);
  for (int k = 101; k < 400 && c.status() != CaptureStatus::kDone; ++k) {
    c.feed(static_cast<std::uint64_t>(k) * kPeriodNs, a);
  }
  ASSERT_EQ(c.status(), CaptureStatus::kDone);
  EXPECT_DOUBLE_EQ(c.estimate()[0], 100.0);
}

TEST(PoseCapture, StretchWaitsForTheEarliestStart) {
  // A count-in of 2 s: the stillness window fills during it, the stretch starts at its end.
  PoseCapture c(settings(), 22);
  c.start(0, 2'000'000'000);
  RawCounts a{};
  a.fill(100);
  std::uint64_t t = 0;
  while (c.status() != CaptureStatus::kDone && t < 10'000'000'000) {
    t += kPeriodNs;
    c.feed(t, a);
    if (t < 2'000'000'000) {
      EXPECT_EQ(c.status(), CaptureStatus::kSettling) << t;
    }
  }
  ASSERT_EQ(c.status(), CaptureStatus::kDone);
  EXPECT_NEAR(c.elapsed_s(), 3.0, 0.02);
}

TEST(TrimmedMean, MedianAndTrim) {
  std::vector<double> v{5, 1, 100, 2, 3};
  EXPECT_DOUBLE_EQ(hapticd::calib::trimmed_mean(v, 0.5), 3.0);
  std::vector<double> w{5, 1, 100, 2, 3};
  EXPECT_DOUBLE_EQ(hapticd::calib::trimmed_mean(w, 0.2), (2.0 + 3.0 + 5.0) / 3.0);
  std::vector<double> e;
  EXPECT_DOUBLE_EQ(hapticd::calib::trimmed_mean(e, 0.2), 0.0);
}

}  // namespace
