// Fingertip metrics of hapticd-calib-eval (calib_sim::fingertip_error_mm, OppositionPoser,
// calib::opposition_gap_m) and the opposition method (calib::solve_opposition).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "calib_sim.hpp"
#include "hapticd/calibration/opposition.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/calibration/solver.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/hand_model/constraints.hpp"
#include "hapticd/hand_model/joints.hpp"

namespace {

using namespace hapticd;
using hand::Finger;
using hand::Sensor;
constexpr double kDeg = std::numbers::pi / 180.0;

std::string cfg(const std::string& rel) {
  return std::string(HAPTICD_CONFIG_DIR) + "/" + rel;
}

struct Fixture : ::testing::Test {
  calib::GloveProfile glove = calib::load_glove_profile(cfg("calibration/cyberglove.ini"));
  hand::ConstraintSet set = hand::ConstraintSet::load(cfg("hand/constraints.ini"));
  calib_sim::FeasibleSampler sampler{set, glove};
  calib_sim::OppositionPoser poser{set, glove};
  hand::HandGeometry geometry = hand::HandGeometry::from_hand_size(0.19, 0.085);
};

using Fingertips = Fixture;
using Opposition = Fixture;

TEST_F(Fingertips, SamePoseIsZeroAndOneSensorOffsetGivesTheChordOfItsRotation) {
  std::mt19937_64 rng(3);
  hand::SensorAngles a{};
  for (int k = 0; k < 50; ++k) {
    sampler.sample(rng, a);
    for (double e : calib_sim::fingertip_error_mm(geometry, a, a))
      EXPECT_EQ(e, 0.0);
    // The index MP off by d: the index tip turns about the MP joint, a chord of 2 r sin(d/2);
    // every other fingertip stays put.
    const double d = 4.0 * kDeg;
    hand::SensorAngles b = a;
    b[static_cast<std::size_t>(Sensor::kIndexMp)] += d;
    hand::JointAngles q{};
    hand::joints_from_sensor_angles(a, q);
    hand::HandPose pose;
    hand::forward_kinematics(geometry, q, Eigen::Isometry3d::Identity(), pose);
    const auto ix = static_cast<std::size_t>(Finger::kIndex);
    const double r_m = (pose.fingertips_wrist_m[ix] -
                        pose.phalanges_wrist[hand::phalanx_index(Finger::kIndex, 0)].a_m)
                           .norm();
    const auto e = calib_sim::fingertip_error_mm(geometry, a, b);
    EXPECT_NEAR(e[ix], 1000.0 * 2.0 * r_m * std::sin(d / 2.0), 1e-6) << "pose " << k;
    for (std::size_t f = 0; f < hand::kFingerCount; ++f) {
      if (f != ix) {
        EXPECT_EQ(e[f], 0.0) << f;
      }
    }
  }
}

TEST_F(Fingertips, TheGlovesOwnCalibrationPutsTheTipsWithinQuantisation) {
  // A simulated glove without noise, read with its hidden gain and offset (the identity
  // calibration): the tips land within a count's worth of angle, well under a millimetre; a 10
  // count offset on the thumb IP sensor moves the thumb tip alone by millimetres.
  calib_sim::SimOptions opt;
  opt.noise_counts = 0;
  const calib_sim::PoseTruth truth({});
  calib_sim::SimHand person(11, glove, truth, opt);
  calib::Calibration ident = sim::truth_calibration(person.glove_model());
  calib::Calibration off = ident;
  off.offset_counts[static_cast<std::size_t>(Sensor::kThumbIp)] += 10.0;
  std::mt19937_64 rng(5);
  hand::SensorAngles a{};
  hand::SensorAngles out{};
  hand::RawCounts raw{};
  double worst_ident = 0.0;
  double thumb_off = 0.0;
  for (int k = 0; k < 200; ++k) {
    sampler.sample(rng, a);
    person.raw(a, raw);
    ident.apply(raw, out);
    const auto ei = calib_sim::fingertip_error_mm(geometry, a, out);
    for (double e : ei)
      worst_ident = std::max(worst_ident, e);
    off.apply(raw, out);
    const auto e = calib_sim::fingertip_error_mm(geometry, a, out);
    thumb_off = std::max(thumb_off, e[0] - ei[0]);
    for (std::size_t f = 1; f < hand::kFingerCount; ++f)
      EXPECT_EQ(e[f], ei[f]) << k;  // the other fingers exactly as under the identity
  }
  // Half a count of a sensor whose sweep spans 60 counts is under a degree: a few millimetres
  // at most at the tip.
  EXPECT_LT(worst_ident, 3.0);
  EXPECT_GT(thumb_off, 5.0);
}

TEST_F(Opposition, PoserFindsFeasibleTouchingPosesAndTheGapIsZeroThere) {
  EXPECT_TRUE(std::isnan(calib::opposition_gap_m(geometry, {}, Finger::kThumb)));
  // Flat hand: the thumb alongside the index, its tip far from the little fingertip.
  EXPECT_GT(calib::opposition_gap_m(geometry, {}, Finger::kLittle), 0.03);
  std::mt19937_64 rng(8);
  for (std::size_t f = 1; f <= 3; ++f) {  // index, middle, ring: always within reach
    for (int k = 0; k < 10; ++k) {
      hand::SensorAngles start{};
      hand::SensorAngles a{};
      sampler.sample(rng, start);
      ASSERT_TRUE(poser.find(geometry, static_cast<Finger>(f), rng, start, a)) << f << " " << k;
      EXPECT_LT(std::abs(calib::opposition_gap_m(geometry, a, static_cast<Finger>(f))), 1e-4);
      EXPECT_LE(poser.violation(a), 1e-9);
      for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
        const auto [lo, hi] = set.sensor_bounds_rad(static_cast<Sensor>(i));
        const double l = std::isfinite(lo) ? lo : glove.sensors[i].range_lo_rad;
        const double h = std::isfinite(hi) ? hi : glove.sensors[i].range_hi_rad;
        EXPECT_GE(a[i], l - 1e-9) << i;
        EXPECT_LE(a[i], h + 1e-9) << i;
      }
    }
  }
}

TEST_F(Opposition, ContactsTheWeightedFitMissesAreMetAndNoContactsIsTheWeightedFit) {
  // Noise-free glove; the seven poses done exactly except the thumb's IP, held 12 degrees short
  // in both poses that fix it (c1, d1): the weighted fit then carries a 12 degree thumb IP
  // offset. Exact contacts on index, middle and ring must pull the thumb IP back.
  const calib::PoseProfile prof = calib::load_pose_profile(cfg("poses/default-seven.ini"));
  calib_sim::SimOptions opt;
  opt.noise_counts = 0;
  opt.execution_error_deg = 0.0;
  const calib_sim::PoseTruth truth({&prof});
  calib_sim::SimHand person(21, glove, truth, opt);
  const calib::CaptureSettings capture = glove.capture.scaled(8);
  std::vector<calib::PoseRaw> caps;
  std::uint64_t t_ns = 0;
  hand::SensorAngles from = person.executed("a1");
  for (const auto& pose : prof.poses) {
    hand::SensorAngles to = person.executed(pose.id);
    if (pose.target(Sensor::kThumbIp) != nullptr) {
      to[static_cast<std::size_t>(Sensor::kThumbIp)] -= 12.0 * kDeg;
    }
    const auto est = calib_sim::simulate_capture(person, from, to, capture, t_ns);
    ASSERT_TRUE(est) << pose.id;
    caps.push_back({pose.id, *est});
    from = to;
  }
  std::vector<calib::OppositionRaw> contacts;
  std::mt19937_64 rng(2);
  for (std::size_t f = 1; f <= 3; ++f) {
    hand::SensorAngles start{};
    hand::SensorAngles to{};
    sampler.sample(rng, start);
    ASSERT_TRUE(poser.find(geometry, static_cast<Finger>(f), rng, start, to));
    const auto est = calib_sim::simulate_capture(person, from, to, capture, t_ns);
    ASSERT_TRUE(est);
    contacts.push_back({static_cast<Finger>(f), *est});
    from = to;
  }
  const auto w = calib::solve(prof, glove, caps, calib::Method::kWeighted, 22, 8);
  const auto o0 = calib::solve_opposition(prof, glove, caps, {}, geometry, 22, 8);
  const auto o = calib::solve_opposition(prof, glove, caps, contacts, geometry, 22, 8);
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o.calibration.meta.method, "opposition");
  EXPECT_EQ(o0.calibration.gain_rad_per_count, w.calibration.gain_rad_per_count);
  EXPECT_EQ(o0.calibration.offset_counts, w.calibration.offset_counts);
  // The weighted fit misses the contacts by millimetres (the thumb IP 12 degrees off); the
  // opposition fit meets them (a scalar constraint each: it spreads the correction over the
  // thumb's and the finger's sensors as the prior allows, so the IP alone is not restored).
  auto gap_mm = [&](const calib::Calibration& cal, const calib::OppositionRaw& c) {
    hand::SensorAngles a{};
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
      a[i] = cal.angle(static_cast<Sensor>(i), c.raw[i]);
    return 1000.0 * std::abs(calib::opposition_gap_m(geometry, a, c.finger));
  };
  double w_sum = 0.0;
  double o_sum = 0.0;
  for (const auto& c : contacts) {
    w_sum += gap_mm(w.calibration, c);
    o_sum += gap_mm(o.calibration, c);
  }
  EXPECT_GT(w_sum, 4.0);
  EXPECT_LT(o_sum, 0.3 * w_sum) << "weighted " << w_sum << " mm, opposition " << o_sum;
  EXPECT_THROW(calib::solve_opposition(prof, glove, caps, {{Finger::kThumb, {}}}, geometry, 22, 8),
               std::invalid_argument);
}

}  // namespace
