// The whole-daemon tests' checks on hapticd/force_command samples (daemon_forces_test,
// two_hands_test): the wrist force's size, the largest tension, some force, exactly none.
#pragma once

#include <algorithm>
#include <cmath>

#include "hapticd/daemon/dds/topics.hpp"

namespace hapticd::test {

inline double norm3(const daemon::dds::ForceCommandMsg& f) {
  return std::sqrt(f.wrist_force_n.x * f.wrist_force_n.x + f.wrist_force_n.y * f.wrist_force_n.y +
                   f.wrist_force_n.z * f.wrist_force_n.z);
}

inline double max_tension(const daemon::dds::ForceCommandMsg& f) {
  double m = 0.0;
  for (double t : f.finger_tension_n)
    m = std::max(m, t);
  return m;
}

/// More than 0.05 N at the wrist or on a finger.
inline bool any_force(const daemon::dds::ForceCommandMsg& f) {
  return norm3(f) > 0.05 || max_tension(f) > 0.05;
}

/// Every component exactly zero (what the servo's hard stop sends).
inline bool all_zero(const daemon::dds::ForceCommandMsg& f) {
  if (f.wrist_force_n.x != 0.0 || f.wrist_force_n.y != 0.0 || f.wrist_force_n.z != 0.0) {
    return false;
  }
  for (double t : f.finger_tension_n) {
    if (t != 0.0) return false;
  }
  return true;
}

}  // namespace hapticd::test
