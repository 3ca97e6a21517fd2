// The hand as a tree of links and joints (what a URDF and TF describe): the same chain as
// forward_kinematics(), written as fixed joint origins and rotation axes, so a ROS viewer that
// poses these links from the joint angles draws the hand hapticd touches with. See
// docs/HAND_MODEL.md, "Links".
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hapticd/hand_model/joints.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "hapticd/hand_model/side.hpp"

namespace hapticd::hand {

/// The one place that turns a model name (a joint_name(), a link such as "index_distal") into
/// the name on the wire (URDF, TF, joint_states). Every published joint and frame name of the
/// hand goes through here, so a per-hand prefix ("rh_"/"lh_") is one edit.
std::string ros_name(std::string_view model_name, Side side);

/// The name on the wire of one hand of two (a two-hand daemon's joint_states): ros_name with the
/// side's prefix, "rh_" or "lh_", as bimanual ROS stacks name them. A one-hand daemon keeps
/// ros_name's unprefixed names.
std::string ros_name_of_side(std::string_view model_name, Side side);

enum class LinkJointType : std::uint8_t {
  kFixed,     ///< a frame rigidly attached to its parent (fingertips)
  kRevolute,  ///< driven by one model joint
  kMimic,     ///< driven by a model joint times a multiplier (the ring's share of the palm arch)
};

/// One link and the joint from its parent. The link's frame in its parent's frame is
/// origin * AngleAxis(multiplier * angle, axis) (the URDF convention: origin first, then the
/// joint's motion about its axis in the rotated frame).
struct HandLink {
  std::string name;        ///< ros_name() of the link
  int parent = -1;         ///< index of the parent link; -1 for the root (the wrist)
  std::string joint_name;  ///< ros_name() of the joint from the parent ("" for the root)
  LinkJointType type = LinkJointType::kFixed;
  int joint = -1;           ///< model joint (Joint as int) driving it; -1 if fixed/root
  double multiplier = 1.0;  ///< kMimic: the share of the model joint's angle
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< unit, in the link's own frame
};

/// Every link, parents before children; links[0] is the root, the wrist frame (the frame the
/// CyberForce poses: world = wrist_in_world * wrist-frame point). For each finger f the links
/// ros_name(<finger>_<proximal|middle|distal|tip>) (thumb: metacarpal, proximal, distal, tip) have
/// their origins at the joint centres forward_kinematics() uses, and each phalanx capsule runs
/// from its link's origin to the next one's.
struct HandLinks {
  Side side = Side::kRight;
  std::vector<HandLink> links;
  /// Index into links of each phalanx's proximal link (phalanx_index order) and each fingertip.
  std::array<std::size_t, kPhalanxCount> phalanx_link{};
  std::array<std::size_t, kFingerCount> tip_link{};
  /// The link a model joint drives (for a joint driving two links, the kRevolute one).
  std::array<std::size_t, kJointCount> joint_link{};
};

/// Builds the tree for one hand's geometry (its side from the geometry).
HandLinks hand_links(const HandGeometry& geometry);

/// The local transform of link i (in its parent's frame) for the joint angles; non-finite angles
/// are taken as 0 (as forward_kinematics does). noexcept, no allocation.
Eigen::Isometry3d link_local(const HandLink& link, const JointAngles& joints) noexcept;

/// Each link's frame in the wrist frame (`out` must have links.size() entries). Returns false
/// (and fills nothing) when it has not. noexcept, no allocation.
bool link_poses(const HandLinks& links, const JointAngles& joints,
                std::span<Eigen::Isometry3d> out) noexcept;

/// Joint limits per model joint (radians), e.g. ConstraintSet::joint_range_rad(); an infinite
/// bound makes the URDF joint continuous.
using JointLimits = std::array<std::pair<double, double>, kJointCount>;

/// The URDF (robot name `robot_name`) of the links: one <link> each (the phalanges with a capsule
/// as a cylinder plus two spheres, from the geometry), one <joint> per non-root link: revolute
/// with the limits, mimic joints with <mimic>, fixed ones fixed. Throws std::invalid_argument
/// naming the joint whose limits are NaN or reversed.
std::string urdf(const HandLinks& links, const HandGeometry& geometry, const JointLimits& limits,
                 std::string_view robot_name = "hapticd_hand");

/// The same tree with every link and joint named for one hand of two: ros_name_of_side of its
/// side ("rh_wrist", "lh_index_mp_flexion"), the names a two-hand daemon's TF, URDF and
/// joint_states carry.
HandLinks side_prefixed(HandLinks links);

/// One hand of urdf_two_hands (pointers: none may be null; the objects outlive the call).
struct UrdfHand {
  const HandLinks* links = nullptr;  ///< side_prefixed, so the two hands' names differ
  const HandGeometry* geometry = nullptr;
  const JointLimits* limits = nullptr;
};

/// One URDF of both hands (a URDF is one tree): a root link `root_link` (the TF frame the wrists
/// are posed in, e.g. "world"), each hand's links and joints as urdf() writes them, and a
/// floating joint "<wrist>_floating" from the root to each hand's wrist (its pose comes from TF).
/// Throws std::invalid_argument as urdf() does, or when a hand has no links or both wrists have
/// one name.
std::string urdf_two_hands(std::span<const UrdfHand, 2> hands, std::string_view root_link,
                           std::string_view robot_name = "hapticd_hands");

}  // namespace hapticd::hand
