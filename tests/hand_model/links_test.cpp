#include "hapticd/hand_model/links.hpp"

#include <gtest/gtest.h>

#include <array>
#include <limits>
#include <numbers>
#include <random>
#include <set>

#include "alloc_counter.hpp"

namespace hapticd::hand {
namespace {

constexpr double kTol = 1e-12;

JointAngles random_joints(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> d(-1.2, 1.6);
  JointAngles q{};
  for (double& v : q)
    v = d(rng);
  return q;
}

void expect_vec(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const std::string& what) {
  EXPECT_NEAR((a - b).norm(), 0.0, kTol)
      << what << ": got " << a.transpose() << " want " << b.transpose();
}

// The links posed from the joint angles put every joint centre and fingertip where
// forward_kinematics() does: the viewer draws the hand the daemon touches with.
void check_against_fk(Side side, std::uint64_t seed) {
  const HandGeometry g = HandGeometry::from_hand_size(0.2, 0.09, side);
  const HandLinks links = hand_links(g);
  std::vector<Eigen::Isometry3d> poses(links.links.size());
  std::mt19937_64 rng(seed);
  for (int n = 0; n < 300; ++n) {
    const JointAngles q = random_joints(rng);
    HandPose pose;
    ASSERT_TRUE(forward_kinematics(g, q, Eigen::Isometry3d::Identity(), pose));
    ASSERT_TRUE(link_poses(links, q, poses));
    for (std::size_t p = 0; p < kPhalanxCount; ++p) {
      const std::size_t a = links.phalanx_link[p];
      const std::size_t b = p % kSegmentsPerFinger == 2 ? links.tip_link[p / kSegmentsPerFinger]
                                                        : links.phalanx_link[p + 1];
      expect_vec(poses[a].translation(), pose.phalanges_wrist[p].a_m,
                 links.links[a].name + " (proximal end of phalanx " + std::to_string(p) + ")");
      expect_vec(poses[b].translation(), pose.phalanges_wrist[p].b_m,
                 links.links[b].name + " (distal end of phalanx " + std::to_string(p) + ")");
      // Each segment runs along its link's +y.
      const Eigen::Vector3d along = poses[a].linear() * Eigen::Vector3d::UnitY();
      const Eigen::Vector3d seg = pose.phalanges_wrist[p].b_m - pose.phalanges_wrist[p].a_m;
      expect_vec(along * seg.norm(), seg, links.links[a].name + " axis");
    }
    for (std::size_t f = 0; f < kFingerCount; ++f) {
      expect_vec(poses[links.tip_link[f]].translation(), pose.fingertips_wrist_m[f],
                 links.links[links.tip_link[f]].name);
      // The distal link's -z is the back of the finger (the nail side), as in the FK.
      const std::size_t distal = links.phalanx_link[f * kSegmentsPerFinger + 2];
      expect_vec(poses[distal].linear() * -Eigen::Vector3d::UnitZ(), pose.fingertip_dorsal_wrist[f],
                 links.links[distal].name + " dorsal");
    }
    if (::testing::Test::HasFailure()) return;
  }
}

TEST(HandLinks, PosedLinksAreTheForwardKinematicsRightHand) {
  check_against_fk(Side::kRight, 1);
}

TEST(HandLinks, PosedLinksAreTheForwardKinematicsLeftHand) {
  check_against_fk(Side::kLeft, 2);
}

TEST(HandLinks, EveryModelJointDrivesExactlyOneNamedJoint) {
  const HandLinks links = hand_links(HandGeometry::from_hand_size(0.19, 0.085));
  std::set<std::string> names;
  std::set<std::string> joint_names;
  std::multiset<int> driven;
  ASSERT_FALSE(links.links.empty());
  EXPECT_EQ(links.links[0].parent, -1);
  EXPECT_EQ(links.links[0].name, "wrist");
  for (std::size_t i = 0; i < links.links.size(); ++i) {
    const HandLink& l = links.links[i];
    EXPECT_TRUE(names.insert(l.name).second) << "duplicate link " << l.name;
    if (i == 0) continue;
    EXPECT_GE(l.parent, 0) << l.name;
    EXPECT_LT(l.parent, static_cast<int>(i)) << l.name << ": parent after child";
    EXPECT_TRUE(joint_names.insert(l.joint_name).second) << "duplicate joint " << l.joint_name;
    EXPECT_NEAR(l.axis.norm(), 1.0, kTol) << l.joint_name;
    if (l.type == LinkJointType::kRevolute) driven.insert(l.joint);
    if (l.type == LinkJointType::kFixed) {
      EXPECT_EQ(l.joint, -1) << l.joint_name;
    }
  }
  for (std::size_t j = 0; j < kJointCount; ++j) {
    const auto joint = static_cast<Joint>(j);
    EXPECT_EQ(driven.count(static_cast<int>(j)), 1U) << joint_name(joint);
    const HandLink& l = links.links[links.joint_link[j]];
    EXPECT_EQ(l.joint_name, ros_name(joint_name(joint), Side::kRight));
    EXPECT_EQ(l.type, LinkJointType::kRevolute) << l.joint_name;
  }
}

// One hand of two: its names carry its side's prefix (a two-hand daemon's joint_states); one hand
// alone keeps the model's names.
TEST(HandLinks, TwoHandNamesArePrefixedBySide) {
  EXPECT_EQ(ros_name_of_side("index_mp_flexion", Side::kRight), "rh_index_mp_flexion");
  EXPECT_EQ(ros_name_of_side("index_mp_flexion", Side::kLeft), "lh_index_mp_flexion");
  EXPECT_EQ(ros_name("index_mp_flexion", Side::kLeft), "index_mp_flexion");
  for (std::size_t j = 0; j < kJointCount; ++j) {
    const std::string name(joint_name(static_cast<Joint>(j)));
    EXPECT_LE(ros_name_of_side(name, Side::kLeft).size(), 31U) << name;  // string<31> on the wire
  }
}

TEST(HandLinks, LinkPosesAllocateNothingAndRejectAWrongSpan) {
  const HandLinks links = hand_links(HandGeometry::from_hand_size(0.19, 0.085));
  std::vector<Eigen::Isometry3d> poses(links.links.size());
  JointAngles q{};
  q[5] = std::numeric_limits<double>::quiet_NaN();  // taken as 0, like the FK
  test::ThreadAllocationScope scope;
  EXPECT_TRUE(link_poses(links, q, poses));
  EXPECT_EQ(scope.count(), 0U);
  EXPECT_TRUE(poses[links.joint_link[5]].matrix().allFinite());
  EXPECT_FALSE(link_poses(links, q, std::span(poses).first(poses.size() - 1)));
}

TEST(HandLinks, UrdfNamesEveryLinkAndJointAndRefusesBadLimits) {
  const HandGeometry g = HandGeometry::from_hand_size(0.19, 0.085);
  const HandLinks links = hand_links(g);
  JointLimits limits{};
  for (auto& l : limits)
    l = {-0.5, 1.5};
  limits[static_cast<std::size_t>(Joint::kWristYaw)] = {-std::numeric_limits<double>::infinity(),
                                                        std::numeric_limits<double>::infinity()};
  const std::string x = urdf(links, g, limits, "test_hand");
  EXPECT_NE(x.find("<robot name=\"test_hand\">"), std::string::npos);
  for (const HandLink& l : links.links) {
    EXPECT_NE(x.find("<link name=\"" + l.name + "\">"), std::string::npos) << l.name;
    if (l.parent >= 0) {
      EXPECT_NE(x.find("<joint name=\"" + l.joint_name + "\""), std::string::npos) << l.joint_name;
    }
  }
  EXPECT_NE(x.find("<joint name=\"wrist_yaw\" type=\"continuous\">"), std::string::npos);
  EXPECT_NE(x.find("<mimic joint=\"palm_arch\" multiplier=\"0.5\""), std::string::npos);
  limits[static_cast<std::size_t>(Joint::kIndexPipFlexion)] = {1.0, 0.0};
  try {
    (void)urdf(links, g, limits);
    FAIL() << "reversed limits accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("index_pip_flexion"), std::string::npos) << e.what();
  }
}

// Two hands in one URDF: a root link both wrists hang from by floating joints, every other name
// prefixed by its hand's side, the same links as each hand's own tree (the left one mirrored);
// two trees with one wrist name are refused.
TEST(HandLinks, TwoHandUrdfIsOneTreeOfBothPrefixedHands) {
  const HandGeometry gr = HandGeometry::from_hand_size(0.19, 0.085, Side::kRight);
  const HandGeometry gl = HandGeometry::from_hand_size(0.18, 0.08, Side::kLeft);
  const HandLinks right = side_prefixed(hand_links(gr));
  const HandLinks left = side_prefixed(hand_links(gl));
  const HandLinks plain = hand_links(gl);
  ASSERT_EQ(left.links.size(), plain.links.size());
  for (std::size_t i = 0; i < left.links.size(); ++i) {
    EXPECT_EQ(left.links[i].name, "lh_" + plain.links[i].name);
    EXPECT_EQ(left.links[i].joint_name,
              plain.links[i].joint_name.empty() ? "" : "lh_" + plain.links[i].joint_name);
    EXPECT_TRUE(left.links[i].origin.isApprox(plain.links[i].origin)) << left.links[i].name;
  }
  EXPECT_EQ(right.links[0].name, "rh_wrist");
  JointLimits limits{};
  for (auto& l : limits)
    l = {-0.5, 1.5};
  const std::array<UrdfHand, 2> hands{UrdfHand{&right, &gr, &limits},
                                      UrdfHand{&left, &gl, &limits}};
  const std::string x = urdf_two_hands(hands, "world");
  EXPECT_NE(x.find("<robot name=\"hapticd_hands\">"), std::string::npos);
  EXPECT_NE(x.find("<link name=\"world\"/>"), std::string::npos);
  for (const HandLinks* h : {&right, &left}) {
    for (const HandLink& l : h->links) {
      EXPECT_NE(x.find("<link name=\"" + l.name + "\">"), std::string::npos) << l.name;
      if (l.parent >= 0) {
        EXPECT_NE(x.find("<joint name=\"" + l.joint_name + "\""), std::string::npos)
            << l.joint_name;
      }
    }
  }
  EXPECT_NE(x.find("<joint name=\"rh_wrist_floating\" type=\"floating\"><parent "
                   "link=\"world\"/><child link=\"rh_wrist\"/>"),
            std::string::npos);
  EXPECT_NE(x.find("<joint name=\"lh_wrist_floating\" type=\"floating\"><parent "
                   "link=\"world\"/><child link=\"lh_wrist\"/>"),
            std::string::npos);
  EXPECT_NE(x.find("<mimic joint=\"lh_palm_arch\""), std::string::npos);
  EXPECT_EQ(x.find("<material name=\"skin\"><color"), x.rfind("<material name=\"skin\"><color"))
      << "the material defined twice";
  const std::array<UrdfHand, 2> same{UrdfHand{&right, &gr, &limits},
                                     UrdfHand{&right, &gr, &limits}};
  try {
    (void)urdf_two_hands(same, "world");
    FAIL() << "two hands of one name accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rh_wrist"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hapticd::hand
