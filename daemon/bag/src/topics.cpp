#include "hapticd/daemon/bag/topics.hpp"

#include <array>

#include "hapticd/daemon/dds/topics.hpp"

namespace hapticd::daemon::bag {
namespace {

namespace d = daemon::dds;

const std::array<BagTopic, 11> kTopics{{
    {d::kGloveRawTopic, "/hapticd/glove_raw", "hapticd/msg/GloveRaw", &hapticd_msg_GloveRaw_desc,
     QosKind::kState, true},
    {d::kHandStateTopic, "/hapticd/hand_state", "hapticd/msg/HandState",
     &hapticd_msg_HandState_desc, QosKind::kState, true},
    {d::kForceCommandTopic, "/hapticd/force_command", "hapticd/msg/ForceCommand",
     &hapticd_msg_ForceCommand_desc, QosKind::kState, true},
    {d::kContactsTopic, "/hapticd/contacts", "hapticd/msg/Contacts", &hapticd_msg_Contacts_desc,
     QosKind::kState, true},
    {d::kDiagnosticsTopic, "/hapticd/diagnostics", "hapticd/msg/LoopDiagnostics",
     &hapticd_msg_LoopDiagnostics_desc, QosKind::kLatched, true},
    {d::kStatusTopic, "/hapticd/status", "hapticd/msg/DaemonStatus", &hapticd_msg_DaemonStatus_desc,
     QosKind::kLatched, true},
    {d::kCommandRequestTopic, "/hapticd/command/request", "hapticd/msg/CommandRequest",
     &hapticd_msg_CommandRequest_desc, QosKind::kCommand, true},
    {d::kCommandReplyTopic, "/hapticd/command/reply", "hapticd/msg/CommandReply",
     &hapticd_msg_CommandReply_desc, QosKind::kCommand, true},
    {d::kRosJointStatesTopic, "/hapticd/joint_states", "sensor_msgs/msg/JointState",
     &sensor_msgs_msg_dds__JointState__desc, QosKind::kState, false},
    {d::kRosWristPoseTopic, "/hapticd/wrist_pose", "geometry_msgs/msg/PoseStamped",
     &geometry_msgs_msg_dds__PoseStamped__desc, QosKind::kState, false},
    {d::kRosWristWrenchTopic, "/hapticd/wrist_wrench", "geometry_msgs/msg/WrenchStamped",
     &geometry_msgs_msg_dds__WrenchStamped__desc, QosKind::kState, false},
}};

std::string_view short_name(std::string_view dds_name) {
  for (std::string_view prefix : {"rt/hapticd/", "hapticd/"}) {
    if (dds_name.starts_with(prefix)) return dds_name.substr(prefix.size());
  }
  return dds_name;
}

}  // namespace

std::span<const BagTopic> all_topics() noexcept {
  return kTopics;
}

const BagTopic* find_topic(std::string_view name) noexcept {
  for (const auto& t : kTopics) {
    if (name == t.dds_name || name == t.bag_name || name == short_name(t.dds_name)) return &t;
  }
  return nullptr;
}

const BagTopic* find_bag_topic(std::string_view bag_name) noexcept {
  for (const auto& t : kTopics) {
    if (bag_name == t.bag_name) return &t;
  }
  return nullptr;
}

std::string offered_qos_yaml(const BagTopic& topic) {
  // rmw enums: history 1 keep-last; reliability 1 reliable, 2 best-effort; durability 1
  // transient-local, 2 volatile; liveliness 1 automatic. Durations: Humble's "infinite".
  int reliability = 2, durability = 2, depth = 1;
  switch (topic.qos) {
    case QosKind::kState:
      break;
    case QosKind::kLatched:
      reliability = 1;
      durability = 1;
      break;
    case QosKind::kCommand:
      reliability = 1;
      depth = 32;
      break;
  }
  const std::string inf = "\n    sec: 9223372036\n    nsec: 854775807";
  return "- history: 1\n  depth: " + std::to_string(depth) +
         "\n  reliability: " + std::to_string(reliability) +
         "\n  durability: " + std::to_string(durability) + "\n  deadline:" + inf +
         "\n  lifespan:" + inf + "\n  liveliness: 1\n  liveliness_lease_duration:" + inf +
         "\n  avoid_ros_namespace_conventions: " + (topic.raw_dds_name ? "true" : "false");
}

}  // namespace hapticd::daemon::bag
