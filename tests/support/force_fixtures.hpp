// Shared fixtures for the force_control tests, benchmark and fuzz target: a plausible CyberForce +
// CyberGrasp profile.
#pragma once

#include <array>

#include "hapticd/force_control/ideal.hpp"
#include "hapticd/force_control/limits.hpp"

namespace hapticd::force::testing {

inline Limits test_limits() {
  Limits l;
  l.loop_rate_hz = 1000.0;
  l.wrist_max_force_n = 8.8;
  l.wrist_continuous_force_n = 3.5;
  l.wrist_thermal_time_constant_s = 2.0;
  l.wrist_max_force_rate_n_per_s = 4000.0;
  l.finger_max_tension_n = 12.0;
  l.finger_continuous_tension_n = 4.0;
  l.finger_thermal_time_constant_s = 2.0;
  l.finger_max_tension_rate_n_per_s = 5000.0;
  l.max_stiffness_n_per_m = 2000.0;
  l.max_damping_n_s_per_m = 5.0;
  return l;
}

/// A fingertip pressed `depth_m` into a z = 0 surface (force along +z), tendon along `tendon`.
inline FingertipInput pressed_tip(double depth_m, double k, const Eigen::Vector3d& tendon) {
  FingertipInput in;
  in.proxy_m = Eigen::Vector3d(0.0, 0.0, 0.0);
  in.tracked_m = Eigen::Vector3d(0.0, 0.0, -depth_m);
  in.stiffness_n_per_m = k;
  in.damping_n_s_per_m = 0.0;
  in.in_contact = depth_m > 0.0;
  in.tendon_direction = tendon;
  return in;
}

inline std::array<Eigen::Vector3d, kFingerCount> tendons_of(
    const std::array<FingertipInput, kFingerCount>& tips) {
  std::array<Eigen::Vector3d, kFingerCount> d;
  for (std::size_t i = 0; i < kFingerCount; ++i)
    d[i] = tips[i].tendon_direction;
  return d;
}

}  // namespace hapticd::force::testing
