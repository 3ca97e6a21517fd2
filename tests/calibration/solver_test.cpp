#include "hapticd/calibration/solver.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace {

using namespace hapticd::calib;
using hapticd::hand::Sensor;
using hapticd::hand::SensorAngles;

constexpr double kDeg = std::numbers::pi / 180.0;
const std::string kConfig = HAPTICD_CONFIG_DIR;

struct Fixture {
  GloveProfile glove = load_glove_profile(kConfig + "/calibration/cyberglove.ini");
  PoseProfile paper = load_pose_profile(kConfig + "/poses/paper-strict.ini");
  PoseProfile dflt = load_pose_profile(kConfig + "/poses/default-seven.ini");
  PoseProfile vendor = load_pose_profile(kConfig + "/poses/vendor-two-pose.ini");
  SensorAngles true_gain{};
  SensorAngles true_offset{};

  Fixture() {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> ratio(0.6, 1.8);
    std::uniform_real_distribution<double> off(40.0, 70.0);
    for (std::size_t i = 0; i < 22; ++i) {
      true_gain[i] = glove.sensors[i].gain_rad_per_count * ratio(rng);
      true_offset[i] = off(rng);
    }
  }
  // Noise-free raw values of a hand exactly at every target of the profile.
  std::vector<PoseRaw> exact(const PoseProfile& p) const {
    std::vector<PoseRaw> out;
    for (const auto& pose : p.poses) {
      PoseRaw r;
      r.pose = pose.id;
      for (std::size_t i = 0; i < 22; ++i)
        r.raw[i] = true_offset[i] + 3.0;
      for (const auto& t : pose.targets) {
        const auto i = static_cast<std::size_t>(t.sensor);
        r.raw[i] = t.angle_rad / true_gain[i] + true_offset[i];
      }
      out.push_back(r);
    }
    return out;
  }
};

TEST(Solver, TwoPointRecoversAnExactHand) {
  Fixture f;
  const auto res = solve(f.paper, f.glove, f.exact(f.paper), Method::kTwoPoint, 22, 8);
  ASSERT_TRUE(res.ok()) << res.issues.front().message;
  for (std::size_t i = 0; i < 20; ++i) {
    EXPECT_NEAR(res.calibration.gain_rad_per_count[i], f.true_gain[i], 1e-12) << i;
    EXPECT_NEAR(res.calibration.offset_counts[i], f.true_offset[i], 1e-9) << i;
    EXPECT_EQ(res.calibration.source[i], SensorSource::kFitted);
    EXPECT_NEAR(res.calibration.residual_rad[i], 0.0, 1e-12);
  }
  // The wrist is not calibrated by the poses: factory defaults.
  const auto w = static_cast<std::size_t>(Sensor::kWristPitch);
  EXPECT_EQ(res.calibration.source[w], SensorSource::kDefault);
  EXPECT_EQ(res.calibration.gain_rad_per_count[w], f.glove.sensors[w].gain_rad_per_count);
  EXPECT_EQ(res.calibration.meta.method, "two-point");
  EXPECT_EQ(res.calibration.meta.profile, "paper-strict");
}

TEST(Solver, TwoPointIsTheSpecFormula) {
  Fixture f;
  auto caps = f.exact(f.paper);
  // Thumb IP: d1 (0 deg) and c1 (90 deg).
  const auto ip = static_cast<std::size_t>(Sensor::kThumbIp);
  caps[2].raw[ip] = 171.0;  // c1
  caps[3].raw[ip] = 64.0;   // d1
  const auto res = solve(f.paper, f.glove, caps, Method::kTwoPoint, 22, 8);
  ASSERT_TRUE(res.ok());
  const double gain = (90.0 * kDeg - 0.0) / (171.0 - 64.0);
  const double offset = 171.0 - 90.0 * kDeg / gain;
  EXPECT_NEAR(res.calibration.gain_rad_per_count[ip], gain, 1e-15);
  EXPECT_NEAR(res.calibration.offset_counts[ip], offset, 1e-9);
  EXPECT_NEAR(res.calibration.offset_counts[ip], 64.0, 1e-9);
}

TEST(Solver, LeastSquaresOverMoreThanTwoPoses) {
  Fixture f;
  // Default profile: index MP has targets in a1 (0), b1 (90) and, implied, c1..f1 (0): y, at the
  // raw counts x in a1..f1.
  const std::vector<double> x{60, 180, 62, 58, 64, 61};
  const std::vector<double> y{0, 90 * kDeg, 0, 0, 0, 0};
  auto caps = f.exact(f.dflt);
  const auto mp = static_cast<std::size_t>(Sensor::kIndexMp);
  for (std::size_t k = 0; k < x.size(); ++k)
    caps[k].raw[mp] = x[k];
  const auto res = solve(f.dflt, f.glove, caps, Method::kLeastSquares, 22, 8);
  ASSERT_TRUE(res.ok());
  // Closed form of the line through (60,0) (62,0) (58,0) (64,0) (61,0) (180,90deg).
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    mx += x[i] / 6.0, my += y[i] / 6.0;
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  const double g = sxy / sxx;
  const double c = my - g * mx;
  EXPECT_NEAR(res.calibration.gain_rad_per_count[mp], g, 1e-12);
  EXPECT_NEAR(res.calibration.offset_counts[mp], -c / g, 1e-9);
  EXPECT_GT(res.calibration.residual_rad[mp], 0.0);
  // Two-point on the same data uses only a1 and b1.
  const auto tp = solve(f.dflt, f.glove, caps, Method::kTwoPoint, 22, 8);
  EXPECT_NEAR(tp.calibration.offset_counts[mp], 60.0, 1e-9);
}

TEST(Solver, WeightedIsExactWhenTheGainIsTheFactoryGain) {
  Fixture f;
  for (std::size_t i = 0; i < 22; ++i)
    f.true_gain[i] = f.glove.sensors[i].gain_rad_per_count;
  const auto res = solve(f.dflt, f.glove, f.exact(f.dflt), Method::kWeighted, 22, 8);
  ASSERT_TRUE(res.ok());
  for (std::size_t i = 0; i < 20; ++i) {
    EXPECT_NEAR(res.calibration.gain_rad_per_count[i], f.true_gain[i], 1e-12) << i;
    EXPECT_NEAR(res.calibration.offset_counts[i], f.true_offset[i], 1e-8) << i;
  }
  EXPECT_EQ(res.calibration.meta.method, "weighted");
}

TEST(Solver, WeightedGainLiesBetweenDataAndPrior) {
  // On an exact hand whose gains differ from the factory ones, the MAP gain is pulled towards
  // the factory gain, never past it and never away from the data.
  Fixture f;
  const auto res = solve(f.dflt, f.glove, f.exact(f.dflt), Method::kWeighted, 22, 8);
  ASSERT_TRUE(res.ok());
  for (std::size_t i = 0; i < 20; ++i) {
    const double g0 = f.glove.sensors[i].gain_rad_per_count;
    const double g = res.calibration.gain_rad_per_count[i];
    EXPECT_GE(g, std::min(g0, f.true_gain[i]) - 1e-12) << i;
    EXPECT_LE(g, std::max(g0, f.true_gain[i]) + 1e-12) << i;
    // The wide flexion sweeps are determined by the data far more than by the prior.
    if (f.glove.sensors[i].range_hi_rad >= 89.0 * kDeg) {
      EXPECT_NEAR(g / f.true_gain[i], 1.0, 0.05) << i;
    }
  }
}

TEST(Solver, DidNotMoveNamesSensorAndPoses) {
  Fixture f;
  auto caps = f.exact(f.paper);
  const auto ip = static_cast<std::size_t>(Sensor::kThumbIp);
  caps[2].raw[ip] = caps[3].raw[ip] + 3.0;  // c1 barely differs from d1
  const auto res = solve(f.paper, f.glove, caps, Method::kTwoPoint, 22, 8);
  ASSERT_EQ(res.issues.size(), 1u);
  EXPECT_EQ(res.issues[0].kind, SolveIssue::Kind::kDidNotMove);
  EXPECT_EQ(res.issues[0].sensor, Sensor::kThumbIp);
  EXPECT_EQ(res.issues[0].message,
            "the thumb's tip joint did not move between c1 and d1: repeat c1");
  EXPECT_EQ(res.issues[0].repeat_pose, "c1");
  // Never a huge gain: the sensor stays at its factory default.
  EXPECT_EQ(res.calibration.source[ip], SensorSource::kDefault);
}

TEST(Solver, DidNotMoveAppliesToTwelveBitScaledSpan) {
  Fixture f;
  auto caps = f.exact(f.paper);
  for (auto& c : caps)
    for (auto& r : c.raw)
      r *= 16.0;
  const auto ok = solve(f.paper, f.glove, caps, Method::kTwoPoint, 22, 12);
  EXPECT_TRUE(ok.ok());
  const auto ip = static_cast<std::size_t>(Sensor::kThumbIp);
  caps[2].raw[ip] = caps[3].raw[ip] + 100.0;  // < 8 * 16
  const auto res = solve(f.paper, f.glove, caps, Method::kTwoPoint, 22, 12);
  ASSERT_EQ(res.issues.size(), 1u);
  EXPECT_EQ(res.issues[0].repeat_pose, "c1");
}

TEST(Solver, ImplausibleGainIsAnError) {
  Fixture f;
  auto caps = f.exact(f.paper);
  const auto mp = static_cast<std::size_t>(Sensor::kRingMp);
  caps[1].raw[mp] = caps[0].raw[mp] - 60.0;  // fist reads lower than flat: wrong direction
  const auto tiny = static_cast<std::size_t>(Sensor::kThumbRotation);
  caps[4].raw[tiny] = caps[3].raw[tiny] + 9.0;  // 30 degrees over 9 counts: far too large
  const auto res = solve(f.paper, f.glove, caps, Method::kTwoPoint, 22, 8);
  ASSERT_EQ(res.issues.size(), 2u);
  EXPECT_EQ(res.issues[0].sensor, Sensor::kThumbRotation);
  EXPECT_EQ(res.issues[1].sensor, Sensor::kRingMp);
  for (const auto& is : res.issues)
    EXPECT_EQ(is.kind, SolveIssue::Kind::kImplausibleGain);
  EXPECT_NE(res.issues[1].message.find("wrong direction"), std::string::npos)
      << res.issues[1].message;
  EXPECT_NE(res.issues[1].message.find("the ring finger's knuckle"), std::string::npos);
}

TEST(Solver, VendorTwoPoseKeepsFactoryGainsWhereItHasOneTarget) {
  Fixture f;
  const auto res = solve(f.vendor, f.glove, f.exact(f.vendor), Method::kTwoPoint, 22, 8);
  ASSERT_TRUE(res.ok());
  const auto& c = res.calibration;
  const auto mmp = static_cast<std::size_t>(Sensor::kMiddleMp);
  EXPECT_EQ(c.gain_rad_per_count[mmp], f.glove.sensors[mmp].gain_rad_per_count);
  EXPECT_NEAR(c.offset_counts[mmp], f.true_offset[mmp], 1e-9);
  const auto imp = static_cast<std::size_t>(Sensor::kIndexPip);
  EXPECT_NEAR(c.gain_rad_per_count[imp], f.true_gain[imp], 1e-12);
  for (Sensor s : {Sensor::kThumbIp, Sensor::kThumbIndexAbduction, Sensor::kRingMiddleAbduction,
                   Sensor::kWristYaw}) {
    EXPECT_EQ(c.source[static_cast<std::size_t>(s)], SensorSource::kDefault);
  }
}

TEST(Solver, AnOutlierPoseIsNamed) {
  // Pose c1 done as a fist (a skipped pose): its implied flexion targets (0) are 100 degrees off.
  Fixture f;
  auto caps = f.exact(f.dflt);
  caps[2].raw = caps[1].raw;  // c1 reads like b1
  for (Method m : {Method::kLeastSquares, Method::kWeighted}) {
    const auto res = solve(f.dflt, f.glove, caps, m, 22, 8);
    ASSERT_FALSE(res.ok());
    bool named = false;
    for (const auto& is : res.issues) {
      if (is.kind == SolveIssue::Kind::kOutlier && is.sensor == Sensor::kIndexPip) {
        named = true;
        EXPECT_EQ(is.repeat_pose, "c1");
        EXPECT_NE(is.message.find("from where pose c1 puts it: repeat c1"), std::string::npos)
            << is.message;
      }
    }
    EXPECT_TRUE(named) << method_name(m);
  }
  // The two-point method does not look at c1's implied targets.
  EXPECT_TRUE(solve(f.dflt, f.glove, caps, Method::kTwoPoint, 22, 8).ok() ||
              solve(f.dflt, f.glove, caps, Method::kTwoPoint, 22, 8).issues.front().kind !=
                  SolveIssue::Kind::kOutlier);
}

TEST(Solver, MissingPoseAndEighteenSensors) {
  Fixture f;
  auto caps = f.exact(f.paper);
  caps.erase(caps.begin() + 4);  // e1
  const auto res = solve(f.paper, f.glove, caps, Method::kTwoPoint, 18, 8);
  ASSERT_EQ(res.issues.size(), 1u);
  EXPECT_EQ(res.issues[0].kind, SolveIssue::Kind::kMissingPose);
  EXPECT_EQ(res.issues[0].repeat_pose, "e1");
  // An 18-sensor glove has no DIP sensors: they are not fitted.
  EXPECT_EQ(res.calibration.source[static_cast<std::size_t>(Sensor::kIndexDip)],
            SensorSource::kDefault);
  EXPECT_EQ(res.calibration.source[static_cast<std::size_t>(Sensor::kIndexPip)],
            SensorSource::kFitted);
  EXPECT_EQ(method_from_name("weighted"), Method::kWeighted);
  EXPECT_FALSE(method_from_name("magic").has_value());
}

}  // namespace
