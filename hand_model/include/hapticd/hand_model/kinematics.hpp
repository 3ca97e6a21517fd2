// Forward kinematics of the hand: segment lengths scaled from hand length and breadth, phalanges
// as capsules, fingertips, in the wrist frame and in the world frame. See docs/HAND_MODEL.md.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>

#include "hapticd/hand_model/joints.hpp"
#include "hapticd/hand_model/side.hpp"

namespace hapticd::hand {

enum class Finger : std::uint8_t { kThumb = 0, kIndex, kMiddle, kRing, kLittle };
inline constexpr std::size_t kFingerCount = 5;
inline constexpr std::size_t kSegmentsPerFinger = 3;
inline constexpr std::size_t kPhalanxCount = kFingerCount * kSegmentsPerFinger;  // 15

/// Index of a phalanx in HandPose: finger * 3 + segment, segment 0 = proximal (thumb:
/// metacarpal), 1 = middle (thumb: proximal), 2 = distal.
constexpr std::size_t phalanx_index(Finger f, std::size_t segment) noexcept {
  return static_cast<std::size_t>(f) * kSegmentsPerFinger + segment;
}

/// A segment as a capsule: the segment between the joint centres a_m (proximal) and b_m (distal),
/// swept by a sphere of radius_m. Metres.
struct Capsule {
  Eigen::Vector3d a_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_m = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

/// The joint axes of one hand: unit vectors, each in the frame its rotation acts in (a rotation
/// by the joint's angle, right-handed about the axis). Reflected across the sagittal plane an
/// axis is a pseudovector: it becomes -M a with M = diag(-1, 1, 1) (docs/HAND_MODEL.md, "The left
/// hand"), so the left hand's flexion axes equal the right's and its abduction, roll and arch
/// axes are the right's reversed, with the same joint angles.
struct JointAxes {
  Eigen::Vector3d flexion = Eigen::Vector3d::UnitX();  ///< every flexion, in the segment's frame
  Eigen::Vector3d thumb_abduction = -Eigen::Vector3d::UnitZ();  ///< thumb-index, at the TM joint
  /// The thumb column's long axis: the fixed pronation plus the TM rotation roll about it.
  Eigen::Vector3d thumb_roll = Eigen::Vector3d::UnitY();
  /// MP abduction per finger, outward from the middle finger (thumb: unused).
  std::array<Eigen::Vector3d, kFingerCount> finger_abduction{
      Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(),
      Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ()};
  /// The line the ring and little metacarpals roll palmar about (through palm_arch_pivot_m).
  Eigen::Vector3d palm_arch = Eigen::Vector3d::UnitY();
};

/// Segment lengths, radii, joint positions and axes of one hand. The wrist frame: origin at the
/// wrist (distal wrist crease, on the axis of the third metacarpal), +y distal along the third
/// metacarpal, +z palmar, +x radial (toward the thumb) on a right hand. A left hand is a model of
/// its own, the right one reflected across the plane x = 0 (mirrored()): its thumb is toward -x,
/// every position and link offset has x negated and its axes are mirrored as pseudovectors, so
/// that for the same joint angles every point of a left hand is the mirror image of the right's.
struct HandGeometry {
  double hand_length_m = 0.0;   ///< distal wrist crease to the tip of the middle finger
  double hand_breadth_m = 0.0;  ///< across the metacarpal heads
  Side side = Side::kRight;
  /// Per finger (thumb, index, middle, ring, little), per segment (see phalanx_index).
  std::array<std::array<double, kSegmentsPerFinger>, kFingerCount> length_m{};
  std::array<std::array<double, kSegmentsPerFinger>, kFingerCount> radius_m{};
  /// Base joint centre per finger in this hand's wrist frame: MP joint of the fingers, TM
  /// (carpometacarpal) joint of the thumb.
  std::array<Eigen::Vector3d, kFingerCount> base_m{};
  /// A segment's link offset in its own frame, per unit of its length: the next joint centre is
  /// at base + R * (length * segment_direction). +y on either hand (x = 0 mirrors onto itself).
  Eigen::Vector3d segment_direction = Eigen::Vector3d::UnitY();
  /// The back of a distal segment (the nail side) in its own frame: -z on either hand.
  Eigen::Vector3d dorsal_direction = -Eigen::Vector3d::UnitZ();
  /// A point of the palm arch's fold line (right hand: midway between the middle and ring MP
  /// joints, on y = 0).
  Eigen::Vector3d palm_arch_pivot_m = Eigen::Vector3d::Zero();
  /// Palm arch share per finger: the ring metacarpal rolls half as far as the little one.
  std::array<double, kFingerCount> palm_arch_share{0.0, 0.0, 0.0, 0.5, 1.0};
  double thumb_pronation_rad = 0.0;  ///< fixed roll of the thumb column about axes.thumb_roll
  JointAxes axes;

  /// Scales the default hand (docs/HAND_MODEL.md: Buchholz, Armstrong & Goldstein 1992 for the
  /// segment lengths) to a hand length and breadth: the right hand, or for Side::kLeft its
  /// mirrored(). Throws std::invalid_argument naming the bad value outside 0.10..0.30 m (length)
  /// or 0.05..0.15 m (breadth), or non-finite.
  static HandGeometry from_hand_size(double hand_length_m, double hand_breadth_m,
                                     Side side = Side::kRight);

  /// The other hand: this one reflected across the sagittal plane x = 0 of the wrist frame.
  /// Positions and directions (base joints, link offsets, the arch pivot) become M v, joint axes
  /// -M a (M = diag(-1, 1, 1)); lengths, radii, angles and shares stay; side flips.
  /// mirrored().mirrored() is this geometry exactly.
  [[nodiscard]] HandGeometry mirrored() const;
};

/// Every phalanx and fingertip, in the wrist frame and in the world frame (metres).
struct HandPose {
  std::array<Capsule, kPhalanxCount> phalanges_wrist{};
  std::array<Capsule, kPhalanxCount> phalanges_world{};
  std::array<Eigen::Vector3d, kFingerCount> fingertips_wrist_m{};  ///< distal end of the distal
  std::array<Eigen::Vector3d, kFingerCount> fingertips_world_m{};
  /// Unit normal of each distal phalanx on the back of the finger (the nail side), perpendicular
  /// to the segment: the direction a CyberGrasp tendon pulls the fingertip.
  std::array<Eigen::Vector3d, kFingerCount> fingertip_dorsal_wrist{};
  std::array<Eigen::Vector3d, kFingerCount> fingertip_dorsal_world{};
};

/// Poses the hand: joints (radians, model order) in the wrist frame, then wrist_in_world (from the
/// CyberForce) maps it into the world. The glove's wrist pitch/yaw joints are not used. Non-finite
/// joint angles are treated as 0; returns false when any was. No allocation.
bool forward_kinematics(const HandGeometry& geometry, const JointAngles& joints,
                        const Eigen::Isometry3d& wrist_in_world, HandPose& pose) noexcept;

}  // namespace hapticd::hand
