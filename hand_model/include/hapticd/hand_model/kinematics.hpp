// Forward kinematics of the hand: segment lengths scaled from hand length and breadth, phalanges
// as capsules, fingertips, in the wrist frame and in the world frame. See docs/HAND_MODEL.md.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>

#include "hapticd/hand_model/joints.hpp"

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

enum class Handedness : std::uint8_t { kRight, kLeft };

/// A segment as a capsule: the segment between the joint centres a_m (proximal) and b_m (distal),
/// swept by a sphere of radius_m. Metres.
struct Capsule {
  Eigen::Vector3d a_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_m = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};

/// Segment lengths, radii and joint positions of one hand. The wrist frame: origin at the wrist
/// (distal wrist crease, on the axis of the third metacarpal), +y distal along the third
/// metacarpal, +z palmar, +x radial (toward the thumb) on a right hand; a left hand is the
/// mirror image (x toward the thumb is -x).
struct HandGeometry {
  double hand_length_m = 0.0;   ///< distal wrist crease to the tip of the middle finger
  double hand_breadth_m = 0.0;  ///< across the metacarpal heads
  Handedness handedness = Handedness::kRight;
  /// Per finger (thumb, index, middle, ring, little), per segment (see phalanx_index).
  std::array<std::array<double, kSegmentsPerFinger>, kFingerCount> length_m{};
  std::array<std::array<double, kSegmentsPerFinger>, kFingerCount> radius_m{};
  /// Base joint centre per finger in the right-hand wrist frame: MP joint of the fingers, TM
  /// (carpometacarpal) joint of the thumb.
  std::array<Eigen::Vector3d, kFingerCount> base_m{};
  double palm_arch_pivot_x_m = 0.0;  ///< the palm folds about the line x = this, along y
  double thumb_pronation_rad = 0.0;  ///< fixed roll of the thumb column about its long axis

  /// Scales the default hand (docs/HAND_MODEL.md: Buchholz, Armstrong & Goldstein 1992 for the
  /// segment lengths) to a hand length and breadth. Throws std::invalid_argument naming the bad
  /// value outside 0.10..0.30 m (length) or 0.05..0.15 m (breadth), or non-finite.
  static HandGeometry from_hand_size(double hand_length_m, double hand_breadth_m,
                                     Handedness handedness = Handedness::kRight);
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
