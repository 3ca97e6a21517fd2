// The hapticd topics a bag can carry: DDS name, the name and type a rosbag2 bag (and ROS 2) gives
// them, the idlc descriptor and the QoS the daemon offers (docs/RECORDING.md). Shared by
// hapticd-record and hapticd-replay.
#pragma once

#include <dds/dds.h>

#include <span>
#include <string>
#include <string_view>

namespace hapticd::daemon::bag {

/// Which of hapticd's QoS profiles (daemon/dds/src/topics.cpp) the daemon's writer offers.
enum class QosKind { kState, kLatched, kCommand };

struct BagTopic {
  std::string_view dds_name;  ///< e.g. "rt/hapticd/joint_states", "hapticd/hand_state"
  std::string_view bag_name;  ///< as ROS spells it: "/hapticd/joint_states", "/hapticd/hand_state"
  std::string_view ros_type;  ///< "sensor_msgs/msg/JointState", "hapticd/msg/HandState"
  const dds_topic_descriptor_t* descriptor;
  QosKind qos;
  /// ROS's avoid_ros_namespace_conventions: true for hapticd's own topics, whose DDS name has no
  /// "rt/" prefix (a ROS node with this QoS setting uses exactly the DDS name).
  bool raw_dds_name;
};

/// Every hapticd topic, in a fixed order (the bag's topic ids follow it).
std::span<const BagTopic> all_topics() noexcept;

/// The topic named `name` in any spelling: DDS name, bag name, or the short name after
/// "hapticd/" ("hand_state", "joint_states", "command/reply"); nullptr when none.
const BagTopic* find_topic(std::string_view name) noexcept;

/// The topic whose bag name is `bag_name` exactly; nullptr when none.
const BagTopic* find_bag_topic(std::string_view bag_name) noexcept;

/// The offered_qos_profiles YAML (rosbag2 Humble's encoding: a YAML list of one profile) of the
/// daemon's writer on this topic.
std::string offered_qos_yaml(const BagTopic& topic);

}  // namespace hapticd::daemon::bag
