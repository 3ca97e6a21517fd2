// What the force stage sends to the devices (and to DDS): plain fixed-size data.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "hapticd/force_control/ideal.hpp"

namespace hapticd::force {

/// Why an actuator's command differs from the ideal one (bits of ForceCommand's *_flags).
enum SaturationBit : std::uint16_t {
  kSatPeak = 1U << 0,         ///< clamped to the peak force / tension
  kSatContinuous = 1U << 1,   ///< folded back by the thermal (continuous-force) model
  kSatRate = 1U << 2,         ///< held back by the rate-of-change limit
  kSatPassivity = 1U << 3,    ///< reduced by the passivity controller
  kSatStiffness = 1U << 4,    ///< an object's stiffness was above the device's limit
  kSatDamping = 1U << 5,      ///< an object's damping was above the device's limit
  kSatPushDropped = 1U << 6,  ///< finger only: the pushing part of the fingertip force was dropped
  kSatRamp = 1U << 7,         ///< scaled by the enable ramp or the stop/fault ramp
};

/// The flags of an actuator's own limits (what the daemon publishes as saturation).
inline constexpr std::uint16_t kSatActuator = kSatPeak | kSatContinuous | kSatRate | kSatPassivity;
/// Every flag of a limit (ramps and dropped pushes are not limits).
inline constexpr std::uint16_t kSatLimiting = kSatActuator | kSatStiffness | kSatDamping;

struct ForceCommand {
  Eigen::Vector3d wrist_force_n{
      Eigen::Vector3d::Zero()};                         ///< CyberForce, on the wrist, world frame
  std::array<double, kFingerCount> finger_tension_n{};  ///< CyberGrasp, thumb..little, >= 0
  std::uint16_t wrist_flags{0};                         ///< SaturationBit mask
  std::array<std::uint16_t, kFingerCount> finger_flags{};  ///< SaturationBit mask per finger
  std::uint64_t tick{0};                                   ///< controller tick that produced it

  /// True when any actuator was limited (ramps and dropped pushes excluded).
  [[nodiscard]] bool saturated() const noexcept {
    std::uint16_t all = wrist_flags;
    for (std::uint16_t f : finger_flags)
      all |= f;
    return (all & kSatLimiting) != 0;
  }
};

}  // namespace hapticd::force
