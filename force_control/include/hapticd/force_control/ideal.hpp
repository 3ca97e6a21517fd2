// Ideal contact forces: the spring from a god-object proxy to the tracked point, plus damping.
// A small pure function the touch tools and the force controller share.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>

#include "hapticd/hand_model/kinematics.hpp"

namespace hapticd::force {

/// The five fingers in thumb-to-little order (the CyberGrasp's actuator order).
enum class Finger : std::uint8_t { kThumb = 0, kIndex, kMiddle, kRing, kLittle };
inline constexpr std::size_t kFingerCount = hand::kFingerCount;  ///< hand_model's count

/// One fingertip's contact state as the force stage needs it (all in the world frame).
/// The daemon fills it from the collision stage's proxy and the hand pose; force_control does not
/// depend on collision's headers.
struct FingertipInput {
  Eigen::Vector3d proxy_m{Eigen::Vector3d::Zero()};               ///< god-object proxy position
  Eigen::Vector3d tracked_m{Eigen::Vector3d::Zero()};             ///< tracked fingertip position
  Eigen::Vector3d tracked_velocity_m_s{Eigen::Vector3d::Zero()};  ///< tracked fingertip velocity
  double stiffness_n_per_m{0.0};  ///< touched object's stiffness (>= 0)
  double damping_n_s_per_m{0.0};  ///< touched object's damping (>= 0)
  bool in_contact{false};         ///< the proxy is held back by a surface
  /// Direction in which the CyberGrasp tendon pulls this fingertip (toward extension, over the back
  /// of the finger); unit length, from the hand pose. Only the finger device uses it.
  Eigen::Vector3d tendon_direction{Eigen::Vector3d::Zero()};
};

/// Separations below this are treated as no contact (no defined normal), metres.
inline constexpr double kMinSpringLength_m = 1e-9;

/// Force on the user's fingertip (N, world frame) from its proxy:
///   F = k (proxy - tracked) - b (v . n) n,   n = (proxy - tracked) / |proxy - tracked|,
/// with the damping along the contact normal only (the proxy surface is frictionless), and the
/// result made unilateral: a surface only pushes, so a normal component below zero (damping while
/// the finger leaves faster than the spring relaxes) is cut to zero.
/// Zero when not in contact, when the spring length is below kMinSpringLength_m, and when any input
/// is non-finite or a stiffness/damping is negative (the controller reports those as faults; this
/// function only promises never to return a non-finite or pulling force). The result can be
/// arbitrarily large for huge inputs: limiting it is the controller's job.
[[nodiscard]] Eigen::Vector3d ideal_force(const FingertipInput& in) noexcept;

}  // namespace hapticd::force
