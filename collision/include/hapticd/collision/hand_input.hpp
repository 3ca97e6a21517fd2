// The touch stage's input from the hand model's pose (hand_model/kinematics.hpp).
#pragma once

#include "hapticd/collision/touch_world.hpp"
#include "hapticd/hand_model/kinematics.hpp"

namespace hapticd::collision {

static_assert(hand::kPhalanxCount == kPhalanges && hand::kFingerCount == kFingers,
              "hand_model and collision agree on 15 phalanges of 5 fingers");

/// Fills `out` from a posed hand (world frame): the 15 phalanx capsules as they are, and per
/// finger a fingertip proxy sphere that is the distal capsule's end cap (centre = the distal end
/// of its axis, radius = its radius). noexcept, no allocation: call it each tick.
inline void hand_input_from_pose(const hand::HandPose& pose, HandInput& out) noexcept {
  for (std::size_t k = 0; k < kPhalanges; ++k) {
    const hand::Capsule& c = pose.phalanges_world[k];
    out.phalanges[k] = SegmentCapsule{c.a_m, c.b_m, c.radius_m};
  }
  for (std::size_t f = 0; f < kFingers; ++f) {
    out.fingertips_m[f] = pose.fingertips_world_m[f];
    out.fingertip_radius_m[f] = pose.phalanges_world[f * 3 + 2].radius_m;
  }
}

}  // namespace hapticd::collision
