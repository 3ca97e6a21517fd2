// Shared fixtures for the force_control tests, benchmark and fuzz target: a plausible CyberForce +
// CyberGrasp profile.
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "hapticd/force_control/guidance.hpp"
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

/// A helix of `n` points 0.2 rad apart on a 5 cm radius (1 cm between points), `rise_m` per point,
/// centred on (0.3, 0, 0.9), corridor 2 cm: with 1 mm of rise 1000 points make a 1 m helix; with
/// 0.1 mm, a coil 10 cm tall whose 32 turns are all about as near to a point inside it.
inline GuidePath helix_path(std::size_t n, double rise_m, const std::string& name) {
  std::vector<Eigen::Vector3d> pts;
  for (std::size_t k = 0; k < n; ++k) {
    const double a = 0.2 * static_cast<double>(k);
    pts.emplace_back(0.3 + 0.05 * std::cos(a), 0.05 * std::sin(a),
                     0.9 + rise_m * (static_cast<double>(k) - 0.5 * static_cast<double>(n)));
  }
  return GuidePath(std::move(pts), 0.02, name);
}

}  // namespace hapticd::force::testing
