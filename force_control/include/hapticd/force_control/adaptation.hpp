// Adaptation of the ideal fingertip forces to what the devices can do:
//   CyberForce: one 3-DOF force at the wrist, the sum of the hand's contact forces;
//   CyberGrasp: five pull-only tensions, each fingertip force projected on its tendon direction
//   with the pushing part dropped.
// Then: peak clamp, thermal fold-back (continuous rating), enable-ramp scaling, rate limit.
// Every per-tick member is noexcept and allocation-free.
#pragma once

#include <Eigen/Core>
#include <array>

#include "hapticd/force_control/command.hpp"
#include "hapticd/force_control/ideal.hpp"
#include "hapticd/force_control/limits.hpp"

namespace hapticd::force {

/// The force stage's own adaptation parameters (config/force_control.ini, section [adaptation]).
struct AdaptationSettings {
  /// Rendering rate limits; the device's rate limit applies too, the smaller one wins. The
  /// defaults add no limit of their own (config/force_control.ini sets 2000 N/s).
  double wrist_rate_limit_n_per_s{1.0e9};
  double finger_rate_limit_n_per_s{1.0e9};
  /// Fraction of the thermal budget (heat / continuous^2) at which the allowed force starts folding
  /// back from the peak toward the continuous rating, in [0, 1).
  double thermal_foldback_start{0.8};
};

/// Force an actuator may produce given its heat state (leaky mean of F^2 over the thermal time
/// constant): the peak while heat <= start * continuous^2, then linearly down to the continuous
/// rating at heat = continuous^2, and below it (to zero at twice the budget) if the heat
/// overshoots.
[[nodiscard]] double thermal_allowance(double heat_n2, double continuous_n, double peak_n,
                                       double foldback_start) noexcept;

class Adapter {
 public:
  /// Throws std::invalid_argument when limits, rate or settings are invalid.
  Adapter(const Limits& limits, double loop_rate_hz, const AdaptationSettings& settings);

  /// Ideal force per fingertip with the object's stiffness and damping limited to the device's
  /// (flags kSatStiffness / kSatDamping set in `flags`, which is overwritten).
  void fingertip_forces(const std::array<FingertipInput, kFingerCount>& tips,
                        std::array<Eigen::Vector3d, kFingerCount>& forces_n,
                        std::array<std::uint16_t, kFingerCount>& flags) const noexcept;

  /// Device commands from fingertip forces: the wrist gets the sum, each finger the pulling part of
  /// its force along its tendon direction; clamped to the peak and the thermal allowance, scaled by
  /// `scale` (enable ramp, in [0, 1]), then rate-limited against the last committed command.
  /// `tendon_directions` need not be unit length; a zero or non-finite one gives zero tension.
  /// `tip_flags` (from fingertip_forces) are merged into the command's flags. `wrist_extra_n`
  /// (the guidance fixture's force) is added to the wrist's sum before its limits; a non-finite
  /// one is ignored.
  void command(const std::array<Eigen::Vector3d, kFingerCount>& forces_n,
               const std::array<Eigen::Vector3d, kFingerCount>& tendon_directions, double scale,
               const std::array<std::uint16_t, kFingerCount>& tip_flags, ForceCommand& out,
               const Eigen::Vector3d& wrist_extra_n = Eigen::Vector3d::Zero()) const noexcept;

  /// Records what was actually sent: the rate limit and the heat model continue from it.
  void commit(const ForceCommand& sent) noexcept;

  /// Back to a cold device and a zero last command.
  void reset() noexcept;

  [[nodiscard]] double period_s() const noexcept { return period_s_; }
  [[nodiscard]] double max_stiffness_n_per_m() const noexcept { return max_stiffness_; }
  [[nodiscard]] double wrist_rate_n_per_s() const noexcept { return wrist_rate_; }
  [[nodiscard]] double finger_rate_n_per_s() const noexcept { return finger_rate_; }
  /// Heat as a fraction of the continuous budget (1 = at the continuous rating).
  [[nodiscard]] double wrist_heat_fraction() const noexcept;
  [[nodiscard]] double finger_heat_fraction(std::size_t finger) const noexcept;
  [[nodiscard]] const ForceCommand& last() const noexcept { return last_; }
  [[nodiscard]] const Limits& limits() const noexcept { return limits_; }

 private:
  Limits limits_;
  AdaptationSettings settings_;
  double period_s_;
  double max_stiffness_;
  double wrist_rate_;   // effective, N/s
  double finger_rate_;  // effective, N/s
  double wrist_heat_n2_{0.0};
  std::array<double, kFingerCount> finger_heat_n2_{};
  ForceCommand last_{};
};

}  // namespace hapticd::force
