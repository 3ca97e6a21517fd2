// The left hand as a model (docs/HAND_MODEL.md, "The left hand"): its geometry is the right's
// reflected across the sagittal plane, so for the same joint angles every capsule, fingertip and
// dorsal normal of a left hand is the mirror image of the right's, with no pose mirrored after
// the kinematics.
#include "hapticd/hand_model/side.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "hapticd/hand_model/constraints.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "test_helpers.hpp"

namespace hapticd::hand {
namespace {

constexpr double kTol = 1e-12;

Eigen::Vector3d mirror(const Eigen::Vector3d& v) {
  return {-v.x(), v.y(), v.z()};
}

void expect_mirror(const Eigen::Vector3d& left, const Eigen::Vector3d& right, const char* what,
                   std::size_t i) {
  EXPECT_LE((left - mirror(right)).norm(), kTol)
      << what << " " << i << ": left " << left.transpose() << ", right " << right.transpose();
}

/// Every point and direction of `l` is the mirror image of `r`'s (in the wrist frame, and in the
/// world when the left wrist pose is the right's mirrored).
void expect_mirror_pose(const HandPose& l, const HandPose& r) {
  for (std::size_t i = 0; i < kPhalanxCount; ++i) {
    expect_mirror(l.phalanges_wrist[i].a_m, r.phalanges_wrist[i].a_m, "capsule a (wrist)", i);
    expect_mirror(l.phalanges_wrist[i].b_m, r.phalanges_wrist[i].b_m, "capsule b (wrist)", i);
    expect_mirror(l.phalanges_world[i].a_m, r.phalanges_world[i].a_m, "capsule a (world)", i);
    expect_mirror(l.phalanges_world[i].b_m, r.phalanges_world[i].b_m, "capsule b (world)", i);
    EXPECT_EQ(l.phalanges_wrist[i].radius_m, r.phalanges_wrist[i].radius_m) << i;
    EXPECT_EQ(l.phalanges_world[i].radius_m, r.phalanges_world[i].radius_m) << i;
  }
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    expect_mirror(l.fingertips_wrist_m[f], r.fingertips_wrist_m[f], "fingertip (wrist)", f);
    expect_mirror(l.fingertips_world_m[f], r.fingertips_world_m[f], "fingertip (world)", f);
    expect_mirror(l.fingertip_dorsal_wrist[f], r.fingertip_dorsal_wrist[f], "dorsal (wrist)", f);
    expect_mirror(l.fingertip_dorsal_world[f], r.fingertip_dorsal_world[f], "dorsal (world)", f);
  }
}

/// The wrist pose of the mirror-image scene: M T M with M the reflection x -> -x of the world.
Eigen::Isometry3d mirrored_pose(const Eigen::Isometry3d& t) {
  const Eigen::Matrix3d m = Eigen::Vector3d(-1.0, 1.0, 1.0).asDiagonal();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = m * t.linear() * m;
  out.translation() = m * t.translation();
  return out;
}

/// Joint-angle vectors: all zero, each joint alone at the ends of its range under the shipped
/// constraints (and at +-180 deg for the unbounded ones), every joint at its lower or upper end
/// together, and random vectors inside and far outside the ranges.
std::vector<JointAngles> joint_vectors() {
  const ConstraintSet set = ConstraintSet::load(test::shipped_constraints_path());
  std::vector<JointAngles> out;
  out.push_back(JointAngles{});
  JointAngles lo{};
  JointAngles hi{};
  for (std::size_t j = 0; j < kJointCount; ++j) {
    auto [a, b] = set.joint_range_rad(static_cast<Joint>(j));
    if (!std::isfinite(a)) a = -180.0 * test::kDeg;
    if (!std::isfinite(b)) b = 180.0 * test::kDeg;
    lo[j] = a;
    hi[j] = b;
    for (const double v : {a, b}) {
      JointAngles q{};
      q[j] = v;
      out.push_back(q);
    }
  }
  out.push_back(lo);
  out.push_back(hi);
  std::mt19937_64 rng(17);
  for (int trial = 0; trial < 200; ++trial) {
    JointAngles q{};
    for (std::size_t j = 0; j < kJointCount; ++j) {
      const double t = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
      q[j] = trial % 2 == 0 ? lo[j] + t * (hi[j] - lo[j]) : (t - 0.5) * 8.0;  // +-4 rad
    }
    out.push_back(q);
  }
  return out;
}

TEST(Side, NamesReadBothWays) {
  EXPECT_EQ(side_name(Side::kRight), "right");
  EXPECT_EQ(side_name(Side::kLeft), "left");
  EXPECT_EQ(side_name(static_cast<Side>(7)), "unknown");
  EXPECT_EQ(side_from_name("right"), Side::kRight);
  EXPECT_EQ(side_from_name("left"), Side::kLeft);
  for (const char* bad : {"", "Left", "RIGHT", "l", "r", "both", "left "})
    EXPECT_FALSE(side_from_name(bad).has_value()) << bad;
  EXPECT_EQ(other_side(Side::kRight), Side::kLeft);
  EXPECT_EQ(other_side(Side::kLeft), Side::kRight);
}

TEST(LeftHand, GeometryIsTheRightOneReflected) {
  const HandGeometry r = HandGeometry::from_hand_size(0.19, 0.085, Side::kRight);
  const HandGeometry l = HandGeometry::from_hand_size(0.19, 0.085, Side::kLeft);
  EXPECT_EQ(r.side, Side::kRight);
  EXPECT_EQ(l.side, Side::kLeft);
  EXPECT_EQ(l.length_m, r.length_m);
  EXPECT_EQ(l.radius_m, r.radius_m);
  EXPECT_EQ(l.palm_arch_share, r.palm_arch_share);
  EXPECT_EQ(l.thumb_pronation_rad, r.thumb_pronation_rad);
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    EXPECT_EQ(l.base_m[f], mirror(r.base_m[f])) << f;
    // Axes are pseudovectors: reflected they are -M a (x kept, y and z reversed).
    const Eigen::Vector3d a = r.axes.finger_abduction[f];
    EXPECT_EQ(l.axes.finger_abduction[f], Eigen::Vector3d(a.x(), -a.y(), -a.z())) << f;
  }
  EXPECT_LT(l.base_m[0].x(), 0.0);  // the left thumb is on the -x side
  EXPECT_GT(r.base_m[0].x(), 0.0);
  EXPECT_EQ(l.axes.flexion, r.axes.flexion);  // flexion is about x: its own reflection
  EXPECT_EQ(l.axes.thumb_abduction, -r.axes.thumb_abduction);
  EXPECT_EQ(l.axes.thumb_roll, -r.axes.thumb_roll);
  EXPECT_EQ(l.axes.palm_arch, -r.axes.palm_arch);
  EXPECT_EQ(l.palm_arch_pivot_m, mirror(r.palm_arch_pivot_m));
  EXPECT_EQ(l.segment_direction, r.segment_direction);  // +y lies in the plane of reflection
  EXPECT_EQ(l.dorsal_direction, r.dorsal_direction);
  // Mirroring twice is the identity, exactly; the left geometry is the right's mirrored().
  const HandGeometry rr = l.mirrored();
  EXPECT_EQ(rr.side, Side::kRight);
  EXPECT_EQ(rr.base_m, r.base_m);
  EXPECT_EQ(rr.axes.finger_abduction, r.axes.finger_abduction);
  EXPECT_EQ(rr.axes.thumb_roll, r.axes.thumb_roll);
  EXPECT_EQ(r.mirrored().base_m, l.base_m);
}

TEST(LeftHand, EveryCapsuleAndFingertipIsTheRightsMirrorImage) {
  const HandGeometry r = HandGeometry::from_hand_size(0.19, 0.085, Side::kRight);
  const HandGeometry l = HandGeometry::from_hand_size(0.19, 0.085, Side::kLeft);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto vectors = joint_vectors();
  ASSERT_GT(vectors.size(), 2 * kJointCount + 200);
  for (std::size_t n = 0; n < vectors.size(); ++n) {
    SCOPED_TRACE("joint vector " + std::to_string(n));
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.rotate(Eigen::AngleAxisd(3 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()));
    t.pretranslate(Eigen::Vector3d(u(rng), u(rng), u(rng)));
    HandPose rp;
    HandPose lp;
    ASSERT_TRUE(forward_kinematics(r, vectors[n], t, rp));
    ASSERT_TRUE(forward_kinematics(l, vectors[n], mirrored_pose(t), lp));
    expect_mirror_pose(lp, rp);
    if (::testing::Test::HasFailure()) break;
  }
}

// The side is what the geometry holds, not a flag the kinematics reads: a geometry labelled left
// that carries the right hand's data poses a right hand (nothing is mirrored afterwards), and
// the left hand's data labelled right poses a left one.
TEST(LeftHand, TheModelDataDecidesNotTheLabel) {
  const HandGeometry r = HandGeometry::from_hand_size(0.2, 0.09, Side::kRight);
  HandGeometry r_labelled_left = r;
  r_labelled_left.side = Side::kLeft;
  HandGeometry l_labelled_right = HandGeometry::from_hand_size(0.2, 0.09, Side::kLeft);
  l_labelled_right.side = Side::kRight;
  const auto vectors = joint_vectors();
  for (std::size_t n = 0; n < vectors.size(); n += 7) {
    HandPose a;
    HandPose b;
    HandPose c;
    ASSERT_TRUE(forward_kinematics(r, vectors[n], Eigen::Isometry3d::Identity(), a));
    ASSERT_TRUE(forward_kinematics(r_labelled_left, vectors[n], Eigen::Isometry3d::Identity(), b));
    ASSERT_TRUE(forward_kinematics(l_labelled_right, vectors[n], Eigen::Isometry3d::Identity(), c));
    for (std::size_t f = 0; f < kFingerCount; ++f) {
      EXPECT_EQ(a.fingertips_wrist_m[f], b.fingertips_wrist_m[f]) << n << " " << f;
      expect_mirror(c.fingertips_wrist_m[f], a.fingertips_wrist_m[f], "fingertip", f);
    }
  }
}

// The constraints are anatomical (flexion toward the palm, abduction away from the middle
// finger): the same file, in the same angle terms, holds for either hand. Measured angles
// projected onto them pose mirror-image hands, and each joint's range is the same.
TEST(LeftHand, ConstraintsAreTheSameInAngleTermsAndPoseMirrorImages) {
  const ConstraintSet set = ConstraintSet::load(test::shipped_constraints_path());
  const Projector proj(set);
  const HandGeometry r = HandGeometry::from_hand_size(0.18, 0.08, Side::kRight);
  const HandGeometry l = HandGeometry::from_hand_size(0.18, 0.08, Side::kLeft);
  std::mt19937_64 rng(29);
  for (int trial = 0; trial < 300; ++trial) {
    const auto [in, s, rep] = test::project_random(proj, rng);
    ASSERT_EQ(rep.status, ProjectionStatus::kOk);
    ASSERT_LE(proj.max_violation_rad(s), 1e-9);
    JointAngles q;
    joints_from_sensor_angles(s, q);
    HandPose rp;
    HandPose lp;
    ASSERT_TRUE(forward_kinematics(r, q, Eigen::Isometry3d::Identity(), rp));
    ASSERT_TRUE(forward_kinematics(l, q, Eigen::Isometry3d::Identity(), lp));
    expect_mirror_pose(lp, rp);
    if (::testing::Test::HasFailure()) break;
  }
  // A left little finger spread to its limit lies as far ulnar (+x on a left hand) as a right
  // one does toward -x: the range is one number for both.
  const auto [lo, hi] = set.joint_range_rad(Joint::kLittleMpAbduction);
  ASSERT_TRUE(std::isfinite(hi));
  JointAngles q{};
  q[static_cast<std::size_t>(Joint::kLittleMpAbduction)] = hi;
  HandPose rp;
  HandPose lp;
  ASSERT_TRUE(forward_kinematics(r, q, Eigen::Isometry3d::Identity(), rp));
  ASSERT_TRUE(forward_kinematics(l, q, Eigen::Isometry3d::Identity(), lp));
  const auto little = static_cast<std::size_t>(Finger::kLittle);
  EXPECT_LT(rp.fingertips_wrist_m[little].x(), r.base_m[little].x());
  EXPECT_GT(lp.fingertips_wrist_m[little].x(), l.base_m[little].x());
  (void)lo;
}

}  // namespace
}  // namespace hapticd::hand
