// The palm arch's share per finger, shared by forward_kinematics() and the link tree (one value,
// so the two cannot drift apart): the ring metacarpal rolls half as far as the little one.
#pragma once

#include <array>

#include "hapticd/hand_model/kinematics.hpp"

namespace hapticd::hand::detail {
inline constexpr std::array<double, kFingerCount> kArchShare = {0.0, 0.0, 0.0, 0.5, 1.0};
}  // namespace hapticd::hand::detail
