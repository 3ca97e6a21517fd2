// The wrist poses of a bag: each /hapticd/hand_state message's `wrist_pose` (where the CyberForce
// had the wrist at that servo tick) with the tick's time, decoded from the stored CDR
// (hapticd/msg/HandState, daemon/dds/idl/hapticd_msgs.idl). The `sim` force plug-in serves them
// again (plugin_config motion=bag:DIR), as hapticd-glove-sim serves the glove records.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

namespace hapticd::daemon::bag {

struct WristPoseRecord {
  std::uint64_t seq = 0;           ///< servo tick number
  std::uint64_t tick_time_ns = 0;  ///< the servo tick that read the pose (CLOCK_MONOTONIC)
  std::array<double, 3> position_m{};
  std::array<double, 4> orientation_wxyz{1.0, 0.0, 0.0, 0.0};  ///< unit quaternion
};

/// One HandState message's CDR (XCDR1 or XCDR2, little-endian, with its encapsulation header):
/// its seq, tick time and wrist pose. Throws std::runtime_error saying what is wrong (short, an
/// unknown encapsulation, a joint name longer than the type allows, bytes after the message).
WristPoseRecord decode_hand_state_wrist(std::span<const std::uint8_t> cdr);

/// Every /hapticd/hand_state message's wrist pose of the bag in DIR, ordered by tick time (then
/// seq). Throws std::runtime_error naming the file (and the message's row id) for a bag without
/// that topic, of another type, or a message that does not decode or whose pose is not finite or
/// whose orientation is not a unit quaternion.
std::vector<WristPoseRecord> read_wrist_poses(const std::filesystem::path& dir);

}  // namespace hapticd::daemon::bag
