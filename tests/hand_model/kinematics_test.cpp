#include "hapticd/hand_model/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "alloc_counter.hpp"

namespace hapticd::hand {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kTol = 1e-12;

static_assert(noexcept(forward_kinematics(std::declval<const HandGeometry&>(),
                                          std::declval<const JointAngles&>(),
                                          std::declval<const Eigen::Isometry3d&>(),
                                          std::declval<HandPose&>())));

class Kinematics : public ::testing::Test {
 protected:
  HandGeometry g_ = HandGeometry::from_hand_size(0.19, 0.085);
  HandPose pose_;
  JointAngles q_{};
  void pose() { ASSERT_TRUE(forward_kinematics(g_, q_, Eigen::Isometry3d::Identity(), pose_)); }
  void set(Joint j, double deg) { q_[static_cast<std::size_t>(j)] = deg * kDeg; }
  [[nodiscard]] double finger_length(std::size_t f) const {
    return g_.length_m[f][0] + g_.length_m[f][1] + g_.length_m[f][2];
  }
};

void expect_vec(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = kTol) {
  EXPECT_NEAR((a - b).norm(), 0.0, tol) << "got " << a.transpose() << " want " << b.transpose();
}

TEST_F(Kinematics, GeometryScalesWithHandSize) {
  // Buchholz et al. 1992 coefficients for the middle finger: 0.446, 0.266, 0.170, 0.108.
  EXPECT_NEAR(g_.base_m[2].y(), 0.446 * 0.19, kTol);
  EXPECT_NEAR(g_.length_m[2][0], 0.266 * 0.19, kTol);
  EXPECT_NEAR(g_.length_m[2][1], 0.170 * 0.19, kTol);
  EXPECT_NEAR(g_.length_m[2][2], 0.108 * 0.19, kTol);
  // metacarpal + phalanges of the middle finger ~ the hand length (joint centres, not skin)
  EXPECT_NEAR(g_.base_m[2].y() + finger_length(2), 0.19, 0.02 * 0.19);
  const HandGeometry big = HandGeometry::from_hand_size(0.38 / 2 * 1.5, 0.085 * 1.5);
  for (std::size_t f = 0; f < kFingerCount; ++f)
    for (std::size_t s = 0; s < 3; ++s) {
      EXPECT_NEAR(big.length_m[f][s], 1.5 * g_.length_m[f][s], kTol);
      EXPECT_NEAR(big.radius_m[f][s], 1.5 * g_.radius_m[f][s], kTol);
    }
  EXPECT_THROW((void)HandGeometry::from_hand_size(std::nan(""), 0.08), std::invalid_argument);
  EXPECT_THROW((void)HandGeometry::from_hand_size(0.05, 0.08), std::invalid_argument);
  EXPECT_THROW((void)HandGeometry::from_hand_size(0.19, 0.5), std::invalid_argument);
}

TEST_F(Kinematics, FlatHandPutsEachFingerOnAStraightLine) {
  pose();
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    const Eigen::Vector3d base = g_.base_m[f];
    // all joints of the finger on the line x = base.x, z = 0, at the cumulative lengths
    double y = base.y();
    for (std::size_t s = 0; s < 3; ++s) {
      const Capsule& c = pose_.phalanges_wrist[phalanx_index(static_cast<Finger>(f), s)];
      expect_vec(c.a_m, {base.x(), y, 0.0});
      y += g_.length_m[f][s];
      expect_vec(c.b_m, {base.x(), y, 0.0});
      EXPECT_EQ(c.radius_m, g_.radius_m[f][s]);
    }
    expect_vec(pose_.fingertips_wrist_m[f], {base.x(), base.y() + finger_length(f), 0.0});
  }
  // the middle finger is the longest, the thumb lies alongside the index, radial to it
  EXPECT_GT(pose_.fingertips_wrist_m[2].y(), pose_.fingertips_wrist_m[1].y());
  EXPECT_GT(pose_.fingertips_wrist_m[0].x(), pose_.fingertips_wrist_m[1].x());
}

/// A planar chain in the finger's (y, z) plane: sum of L_k (0, cos c_k, sin c_k), c_k cumulative.
Eigen::Vector3d planar_tip(const Eigen::Vector3d& base, const std::array<double, 3>& len,
                           const std::array<double, 3>& flex_rad) {
  Eigen::Vector3d p = base;
  double c = 0.0;
  for (std::size_t k = 0; k < 3; ++k) {
    c += flex_rad[k];
    p += len[k] * Eigen::Vector3d(0.0, std::cos(c), std::sin(c));
  }
  return p;
}

TEST_F(Kinematics, FistCurlsTheFingersIntoThePalm) {
  // pose b1: MP 90, PIP 110, DIP 2/3 * 110
  const Joint mp[] = {Joint::kIndexMpFlexion, Joint::kMiddleMpFlexion, Joint::kRingMpFlexion,
                      Joint::kLittleMpFlexion};
  for (Joint j : mp) {
    set(j, 90);
    set(static_cast<Joint>(static_cast<int>(j) + 1), 110);
    set(static_cast<Joint>(static_cast<int>(j) + 2), 110.0 * 2 / 3);
  }
  pose();
  for (std::size_t f = 1; f < kFingerCount; ++f) {
    const Eigen::Vector3d tip = pose_.fingertips_wrist_m[f];
    expect_vec(tip,
               planar_tip(g_.base_m[f], g_.length_m[f], {90 * kDeg, 110 * kDeg, 220.0 / 3 * kDeg}));
    EXPECT_GT(tip.z(), 0.0);               // palmar side
    EXPECT_LT(tip.y(), g_.base_m[f].y());  // curled back past the knuckles
    EXPECT_NEAR(tip.x(), g_.base_m[f].x(), kTol);
  }
}

TEST_F(Kinematics, SingleJointsMoveAsTheFramesSay) {
  set(Joint::kIndexDipFlexion, 90);
  pose();
  const Capsule& d = pose_.phalanges_wrist[phalanx_index(Finger::kIndex, 2)];
  expect_vec(d.b_m - d.a_m, {0.0, 0.0, g_.length_m[1][2]});  // distal phalanx points palmar

  q_ = {};
  set(Joint::kIndexMpAbduction, 15);  // outward = radial = +x
  set(Joint::kRingMpAbduction, 10);   // outward = ulnar = -x
  set(Joint::kLittleMpAbduction, 20);
  pose();
  const double s15 = std::sin(15 * kDeg);
  expect_vec(pose_.fingertips_wrist_m[1] - g_.base_m[1],
             finger_length(1) * Eigen::Vector3d(s15, std::cos(15 * kDeg), 0.0));
  EXPECT_LT(pose_.fingertips_wrist_m[3].x(), g_.base_m[3].x());
  EXPECT_NEAR(g_.base_m[4].x() - pose_.fingertips_wrist_m[4].x(),
              finger_length(4) * std::sin(20 * kDeg), kTol);

  q_ = {};
  set(Joint::kPalmArch, 25);
  pose();
  EXPECT_GT(pose_.phalanges_wrist[phalanx_index(Finger::kLittle, 0)].a_m.z(), 0.0);
  EXPECT_GT(pose_.phalanges_wrist[phalanx_index(Finger::kLittle, 0)].a_m.z(),
            pose_.phalanges_wrist[phalanx_index(Finger::kRing, 0)].a_m.z());
  expect_vec(pose_.fingertips_wrist_m[1], g_.base_m[1] + Eigen::Vector3d(0, finger_length(1), 0));

  q_ = {};
  set(Joint::kWristPitch, 40);  // published only: does not pose the hand
  set(Joint::kWristYaw, -20);
  pose();
  expect_vec(pose_.fingertips_wrist_m[2], g_.base_m[2] + Eigen::Vector3d(0, finger_length(2), 0));
}

TEST_F(Kinematics, ThumbOpposesAcrossAndUnderThePalm) {
  const Eigen::Vector3d tm = g_.base_m[0];
  const double lmc = g_.length_m[0][0];
  const double lp = g_.length_m[0][1];
  const double ld = g_.length_m[0][2];
  // pose c1: thumb bent (MP 45, IP 90) with no rotation: flexion stays in the palm plane and
  // carries the tip ulnarward (toward the little finger): a planar chain in (x, y), x negated.
  set(Joint::kThumbMpFlexion, 45);
  set(Joint::kThumbIpFlexion, 90);
  pose();
  const Eigen::Vector3d mp = tm + Eigen::Vector3d(0, lmc, 0);
  const Eigen::Vector3d ip =
      mp + lp * Eigen::Vector3d(-std::sin(45 * kDeg), std::cos(45 * kDeg), 0);
  const Eigen::Vector3d tip =
      ip + ld * Eigen::Vector3d(-std::sin(135 * kDeg), std::cos(135 * kDeg), 0);
  expect_vec(pose_.fingertips_wrist_m[0], tip);
  // pose f1: abduction 90 puts the thumb at a right angle to the index ("L")
  q_ = {};
  set(Joint::kThumbIndexAbduction, 90);
  pose();
  expect_vec(pose_.fingertips_wrist_m[0], tm + Eigen::Vector3d(lmc + lp + ld, 0, 0));
  // opposition: rotated 30 (e1) and bent, the tip goes under the palm (z > 0) toward the fingers
  q_ = {};
  set(Joint::kThumbIndexAbduction, 45);
  set(Joint::kThumbTmRotation, 30);
  set(Joint::kThumbMpFlexion, 45);
  set(Joint::kThumbIpFlexion, 60);
  pose();
  const Eigen::Vector3d t = pose_.fingertips_wrist_m[0];
  EXPECT_GT(t.z(), 0.01);
  EXPECT_LT(t.x(), tm.x() + lmc);
  // rotation does not change the segment lengths
  for (std::size_t s = 0; s < 3; ++s) {
    const Capsule& c = pose_.phalanges_wrist[phalanx_index(Finger::kThumb, s)];
    EXPECT_NEAR((c.b_m - c.a_m).norm(), g_.length_m[0][s], kTol);
  }
}

TEST_F(Kinematics, DorsalNormalIsTheBackOfTheDistalPhalanx) {
  pose();  // flat hand: the backs of the four fingers face -z (z is palmar)
  for (std::size_t f = 1; f < kFingerCount; ++f)
    expect_vec(pose_.fingertip_dorsal_wrist[f], {0.0, 0.0, -1.0});
  // Only the distal segment's total flexion counts: MP + PIP + DIP = 270 deg turns the back of
  // the fingertip to face the wrist (-y).
  set(Joint::kIndexMpFlexion, 90);
  set(Joint::kIndexPipFlexion, 110);
  set(Joint::kIndexDipFlexion, 70);
  pose();
  expect_vec(pose_.fingertip_dorsal_wrist[1], {0.0, -1.0, 0.0});
  // Any pose, either hand: unit length, perpendicular to the distal segment, the mirror image.
  const HandGeometry left = HandGeometry::from_hand_size(0.19, 0.085, Side::kLeft);
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.5);
  for (int trial = 0; trial < 50; ++trial) {
    for (double& v : q_)
      v = u(rng);
    pose();
    HandPose lp;
    ASSERT_TRUE(forward_kinematics(left, q_, Eigen::Isometry3d::Identity(), lp));
    for (std::size_t f = 0; f < kFingerCount; ++f) {
      const Eigen::Vector3d d = pose_.fingertip_dorsal_wrist[f];
      const Capsule& distal = pose_.phalanges_wrist[f * 3 + 2];
      EXPECT_NEAR(d.norm(), 1.0, kTol);
      EXPECT_NEAR(d.dot((distal.b_m - distal.a_m).normalized()), 0.0, kTol);
      expect_vec(lp.fingertip_dorsal_wrist[f], {-d.x(), d.y(), d.z()});
    }
  }
}

TEST_F(Kinematics, WorldIsTheWristTransformApplied) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    for (double& v : q_)
      v = u(rng);
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.rotate(Eigen::AngleAxisd(3 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()));
    t.pretranslate(Eigen::Vector3d(u(rng), u(rng), u(rng)));
    ASSERT_TRUE(forward_kinematics(g_, q_, t, pose_));
    for (std::size_t i = 0; i < kPhalanxCount; ++i) {
      const Capsule& w = pose_.phalanges_wrist[i];
      const Capsule& o = pose_.phalanges_world[i];
      expect_vec(o.a_m, t * w.a_m);
      expect_vec(o.b_m, t * w.b_m);
      EXPECT_EQ(o.radius_m, w.radius_m);
      // rigid segments, connected chains
      EXPECT_NEAR((w.b_m - w.a_m).norm(), g_.length_m[i / 3][i % 3], kTol);
      if (i % 3 != 0) expect_vec(w.a_m, pose_.phalanges_wrist[i - 1].b_m);
    }
    for (std::size_t f = 0; f < kFingerCount; ++f) {
      expect_vec(pose_.fingertips_world_m[f], t * pose_.fingertips_wrist_m[f]);
      expect_vec(pose_.fingertip_dorsal_world[f], t.linear() * pose_.fingertip_dorsal_wrist[f]);
    }
  }
}

TEST_F(Kinematics, LeftHandIsTheMirrorImage) {
  const HandGeometry left = HandGeometry::from_hand_size(0.19, 0.085, Side::kLeft);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (double& v : q_)
    v = u(rng);
  HandPose lp;
  pose();
  ASSERT_TRUE(forward_kinematics(left, q_, Eigen::Isometry3d::Identity(), lp));
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    const Eigen::Vector3d r = pose_.fingertips_wrist_m[f];
    expect_vec(lp.fingertips_wrist_m[f], {-r.x(), r.y(), r.z()});
  }
}

TEST_F(Kinematics, NonFiniteJointsAreZeroAndReported) {
  q_[static_cast<std::size_t>(Joint::kIndexPipFlexion)] = std::nan("");
  EXPECT_FALSE(forward_kinematics(g_, q_, Eigen::Isometry3d::Identity(), pose_));
  for (const auto& tip : pose_.fingertips_wrist_m)
    EXPECT_TRUE(tip.allFinite());
  expect_vec(pose_.fingertips_wrist_m[1], g_.base_m[1] + Eigen::Vector3d(0, finger_length(1), 0));
}

TEST_F(Kinematics, AllocatesNothing) {
  const Eigen::Isometry3d t(Eigen::Translation3d(0.1, 0.2, 0.3));
  const hapticd::test::ThreadAllocationScope scope;
  for (int i = 0; i < 1000; ++i) {
    q_[static_cast<std::size_t>(i % kJointCount)] = 0.001 * i;
    (void)forward_kinematics(g_, q_, t, pose_);
  }
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace hapticd::hand
