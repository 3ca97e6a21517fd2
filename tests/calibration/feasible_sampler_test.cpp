// calib_sim::FeasibleSampler: held-out poses of hapticd-calib-eval drawn from the hand model's
// constraint set.
#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>
#include <random>
#include <string>

#include "calib_sim.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/hand_model/constraints.hpp"

namespace {

using namespace hapticd;
using hand::Sensor;
constexpr double kDeg = std::numbers::pi / 180.0;
using Mode = calib_sim::FeasibleSampler::Mode;

calib_sim::FeasibleSampler make(Mode mode) {
  return calib_sim::FeasibleSampler(
      hand::ConstraintSet::load(std::string(HAPTICD_CONFIG_DIR) + "/hand/constraints.ini"),
      calib::load_glove_profile(std::string(HAPTICD_CONFIG_DIR) + "/calibration/cyberglove.ini"),
      mode);
}

double at(const hand::SensorAngles& a, Sensor s) {
  return a[static_cast<std::size_t>(s)];
}

// Share of poses whose index-middle spread sits on constraint 10's bound 15 (1 - MP/90).
double share_on_spread_bound(calib_sim::FeasibleSampler& s, int n) {
  std::mt19937_64 rng(4);
  hand::SensorAngles a{};
  int on = 0;
  for (int k = 0; k < n; ++k) {
    s.sample(rng, a);
    const double bound = 15.0 * kDeg * (1.0 - at(a, Sensor::kIndexMp) / (90.0 * kDeg));
    if (std::abs(at(a, Sensor::kMiddleIndexAbduction) - bound) < 1e-9) ++on;
  }
  return static_cast<double>(on) / n;
}

TEST(FeasibleSampler, UniformPosesAreFeasibleAndCoverTheRanges) {
  auto s = make(Mode::kUniform);
  std::mt19937_64 rng(1);
  hand::SensorAngles a{};
  double mp_lo = 1e9, mp_hi = -1e9, spread_hi = 0.0;
  for (int k = 0; k < 2000; ++k) {
    s.sample(rng, a);
    ASSERT_LE(s.violation(a), 1e-12) << "pose " << k;
    mp_lo = std::min(mp_lo, at(a, Sensor::kIndexMp));
    mp_hi = std::max(mp_hi, at(a, Sensor::kIndexMp));
    spread_hi = std::max(spread_hi, at(a, Sensor::kMiddleIndexAbduction));
    // Constraint 9 as the sampler models it: DIP near 2/3 of the PIP.
    EXPECT_LE(std::abs(at(a, Sensor::kRingDip) - 2.0 / 3.0 * at(a, Sensor::kRingPip)), 60.0 * kDeg);
  }
  EXPECT_EQ(s.samples(), 2000u);
  EXPECT_EQ(s.fallbacks(), 0u);
  // Rejection: more draws than poses, but not hopelessly many.
  EXPECT_GT(s.draws(), 2u * s.samples());
  EXPECT_LT(s.draws(), 200u * s.samples());
  EXPECT_LT(mp_lo, 5.0 * kDeg);
  EXPECT_GT(mp_hi, 80.0 * kDeg);
  EXPECT_GT(spread_hi, 12.0 * kDeg);
}

TEST(FeasibleSampler, ProjectedPosesPileUpOnTheFacesUniformOnesDoNot) {
  auto uniform = make(Mode::kUniform);
  auto projected = make(Mode::kProjected);
  EXPECT_LT(share_on_spread_bound(uniform, 500), 0.01);
  EXPECT_GT(share_on_spread_bound(projected, 500), 0.2);
  EXPECT_EQ(projected.draws(), projected.samples());
}

}  // namespace
