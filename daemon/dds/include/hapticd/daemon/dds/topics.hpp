// The hapticd topics: names, types and QoS in one place (docs/DDS.md is the reader's version).
#pragma once

#include <hapticd_msgs.h>
#include <ros2_msgs.h>

#include <string>
#include <string_view>

#include "hapticd/daemon/dds/entity.hpp"

namespace hapticd::daemon::dds {

// ---- topic names ------------------------------------------------------------------------------
inline constexpr std::string_view kGloveRawTopic = "hapticd/glove_raw";
inline constexpr std::string_view kHandStateTopic = "hapticd/hand_state";
inline constexpr std::string_view kForceCommandTopic = "hapticd/force_command";
inline constexpr std::string_view kContactsTopic = "hapticd/contacts";
inline constexpr std::string_view kDiagnosticsTopic = "hapticd/diagnostics";
inline constexpr std::string_view kStatusTopic = "hapticd/status";
inline constexpr std::string_view kSceneTopic = "hapticd/scene";
inline constexpr std::string_view kFaultTopic = "hapticd/fault";
inline constexpr std::string_view kCommandRequestTopic = "hapticd/command/request";
inline constexpr std::string_view kCommandReplyTopic = "hapticd/command/reply";
// ROS 2 mirrors (rmw_cyclonedds naming: ROS topic /hapticd/x is DDS topic rt/hapticd/x).
inline constexpr std::string_view kRosJointStatesTopic = "rt/hapticd/joint_states";
inline constexpr std::string_view kRosWristPoseTopic = "rt/hapticd/wrist_pose";
inline constexpr std::string_view kRosWristWrenchTopic = "rt/hapticd/wrist_wrench";
// What RViz2 needs to draw the hand and the scene with nothing else running (docs/DDS.md, "RViz").
inline constexpr std::string_view kRosRobotDescriptionTopic = "rt/robot_description";
inline constexpr std::string_view kRosTfTopic = "rt/tf";
inline constexpr std::string_view kRosTfStaticTopic = "rt/tf_static";
inline constexpr std::string_view kRosMarkersTopic = "rt/hapticd/markers";
inline constexpr std::string_view kRosSceneMarkersTopic = "rt/hapticd/scene_markers";

// ---- generated types, by their C++ names ------------------------------------------------------
using GloveRawMsg = hapticd_msg_GloveRaw;
using HandStateMsg = hapticd_msg_HandState;
using ForceCommandMsg = hapticd_msg_ForceCommand;
using ContactsMsg = hapticd_msg_Contacts;
using LoopDiagnosticsMsg = hapticd_msg_LoopDiagnostics;
using DaemonStatusMsg = hapticd_msg_DaemonStatus;
using SceneMsg = hapticd_msg_Scene;
using FaultEventMsg = hapticd_msg_FaultEvent;
using CommandRequestMsg = hapticd_msg_CommandRequest;
using CommandReplyMsg = hapticd_msg_CommandReply;
using RosJointStateMsg = sensor_msgs_msg_dds__JointState_;
using RosPoseStampedMsg = geometry_msgs_msg_dds__PoseStamped_;
using RosWrenchStampedMsg = geometry_msgs_msg_dds__WrenchStamped_;
using RosStringMsg = std_msgs_msg_dds__String_;
using RosTfMsg = tf2_msgs_msg_dds__TFMessage_;
using RosTransformStampedMsg = geometry_msgs_msg_dds__TransformStamped_;
using RosMarkerMsg = visualization_msgs_msg_dds__Marker_;
using RosMarkerArrayMsg = visualization_msgs_msg_dds__MarkerArray_;

/// The idlc descriptor of a generated type.
template <class T>
const dds_topic_descriptor_t* descriptor() noexcept;
template <>
inline const dds_topic_descriptor_t* descriptor<GloveRawMsg>() noexcept {
  return &hapticd_msg_GloveRaw_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<HandStateMsg>() noexcept {
  return &hapticd_msg_HandState_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<ForceCommandMsg>() noexcept {
  return &hapticd_msg_ForceCommand_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<ContactsMsg>() noexcept {
  return &hapticd_msg_Contacts_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<LoopDiagnosticsMsg>() noexcept {
  return &hapticd_msg_LoopDiagnostics_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<DaemonStatusMsg>() noexcept {
  return &hapticd_msg_DaemonStatus_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<SceneMsg>() noexcept {
  return &hapticd_msg_Scene_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<FaultEventMsg>() noexcept {
  return &hapticd_msg_FaultEvent_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<CommandRequestMsg>() noexcept {
  return &hapticd_msg_CommandRequest_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<CommandReplyMsg>() noexcept {
  return &hapticd_msg_CommandReply_desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<RosJointStateMsg>() noexcept {
  return &sensor_msgs_msg_dds__JointState__desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<RosPoseStampedMsg>() noexcept {
  return &geometry_msgs_msg_dds__PoseStamped__desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<RosWrenchStampedMsg>() noexcept {
  return &geometry_msgs_msg_dds__WrenchStamped__desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<RosStringMsg>() noexcept {
  return &std_msgs_msg_dds__String__desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<RosTfMsg>() noexcept {
  return &tf2_msgs_msg_dds__TFMessage__desc;
}
template <>
inline const dds_topic_descriptor_t* descriptor<RosMarkerArrayMsg>() noexcept {
  return &visualization_msgs_msg_dds__MarkerArray__desc;
}

// ---- QoS profiles -----------------------------------------------------------------------------
namespace qos {
/// High-rate state (glove_raw, hand_state, force_command, contacts, the ROS mirrors): best-effort,
/// keep-last 1, volatile. A slow subscriber never slows the daemon; a reader may be best-effort
/// or (it will not match) must not ask for reliable.
Qos state();
/// Commands and replies: reliable, keep-last 32, volatile.
Qos command();
/// Current-value topics (status, diagnostics, scene): reliable, keep-last 1, transient-local, so a
/// late joiner gets the last sample at once.
Qos latched();
/// Events every one of which matters (hapticd/fault): reliable, keep-last 256, transient-local,
/// so neither a slow reader nor one that joins late within 256 events misses one.
Qos events();
/// rt/tf: reliable, keep-last 100, volatile (tf2's listener and broadcaster). The writer blocks
/// at most 5 ms on a reader that does not acknowledge (the publisher thread must keep draining).
Qos tf();
/// rt/hapticd/markers: reliable, keep-last 5, volatile (RViz's Marker display default), with the
/// same 5 ms bound on blocking.
Qos markers();
}  // namespace qos

/// A per-hand topic of a two-hand daemon (docs/DDS.md, "Two hands"): `topic` with `side` after its
/// "hapticd/" ("hapticd/left/hand_state", "rt/hapticd/right/joint_states"). `side` empty: `topic`
/// as it is (what a one-hand daemon publishes).
std::string side_topic(std::string_view topic, std::string_view side);

/// The QoS hapticd uses for a topic name above, or for one of them keyed by side (side_topic);
/// readers should use the same. Throws DdsError for an unknown name.
Qos qos_for_topic(std::string_view topic);

/// A topic of type T with its hapticd QoS.
template <class T>
Topic make_topic(const Participant& participant, std::string_view name) {
  return Topic(participant, std::string(name), descriptor<T>(), qos_for_topic(name));
}

}  // namespace hapticd::daemon::dds
