#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "hapticd/calibration/calibration.hpp"

namespace {

using hapticd::calib::Deadband;
using hapticd::hand::RawCounts;

RawCounts all(std::uint16_t v) {
  RawCounts r{};
  r.fill(v);
  return r;
}

std::uint16_t step(Deadband& d, std::uint16_t v, int count = 22) {
  RawCounts in = all(v);
  RawCounts out{};
  d.filter(in, count, out);
  return out[0];
}

TEST(Deadband, FirstSampleIsTakenAsIs) {
  Deadband d(1);
  EXPECT_EQ(step(d, 137), 137);
  Deadband d2(1);
  EXPECT_EQ(step(d2, 1), 1);
}

// Feeds each input of `steps` to `d` in turn and checks the value it holds after it.
void expect_holds(Deadband& d,
                  std::initializer_list<std::pair<std::uint16_t, std::uint16_t>> steps) {
  int i = 0;
  for (const auto& [in, held] : steps) {
    EXPECT_EQ(step(d, in), held) << "step " << i << ": input " << in;
    ++i;
  }
}

TEST(Deadband, PlusMinusOneIgnored) {
  Deadband d(1);
  expect_holds(d, {{100, 100}, {101, 100}, {99, 100}, {101, 100}, {100, 100}});
}

TEST(Deadband, PlusMinusTwoAccepted) {
  Deadband d(1);
  expect_holds(d, {{100, 100}, {102, 102}, {100, 100}, {98, 98}});
}

TEST(Deadband, SlowRampFollowsInStepsOfTwo) {
  // A ramp of +1 per sample: the held value lags and moves in steps of 2.
  Deadband d(1);
  expect_holds(d, {{50, 50}, {51, 50}, {52, 52}, {53, 52}, {54, 54}});
  // and it never lags by more than the half-width.
  for (std::uint16_t v = 55; v < 120; ++v) {
    const int h = step(d, v);
    EXPECT_LE(v - h, 1) << v;
  }
}

TEST(Deadband, SensorsAreIndependent) {
  Deadband d(1);
  RawCounts in = all(100);
  RawCounts out{};
  d.filter(in, 22, out);
  in[3] = 101;
  in[7] = 103;
  d.filter(in, 22, out);
  EXPECT_EQ(out[3], 100);
  EXPECT_EQ(out[7], 103);
  EXPECT_EQ(out[0], 100);
}

TEST(Deadband, ResetTakesNextSample) {
  Deadband d(1);
  step(d, 100);
  d.reset();
  EXPECT_EQ(step(d, 101), 101);
}

TEST(Deadband, HalfWidthScalesBy16For12Bit) {
  EXPECT_EQ(Deadband::half_width_for_bits(1, 8), 1);
  EXPECT_EQ(Deadband::half_width_for_bits(1, 12), 16);
  Deadband d(Deadband::half_width_for_bits(1, 12));
  expect_holds(d, {{2000, 2000}, {2016, 2000}, {1984, 2000}, {2017, 2017}});
}

TEST(Deadband, ZeroHalfWidthPassesThrough) {
  Deadband d(0);
  step(d, 100);
  EXPECT_EQ(step(d, 101), 101);
}

TEST(Deadband, InPlaceAndNoAllocation) {
  Deadband d(1);
  RawCounts buf = all(80);
  d.filter(buf, 18, buf);
  hapticd::test::ThreadAllocationScope scope;
  for (int i = 0; i < 1000; ++i) {
    buf.fill(static_cast<std::uint16_t>(80 + (i % 3)));
    d.filter(buf, 18, buf);
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(buf[0], 80);
}

}  // namespace
