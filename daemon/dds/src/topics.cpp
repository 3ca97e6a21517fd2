#include "hapticd/daemon/dds/topics.hpp"

#include <string>

namespace hapticd::daemon::dds {

namespace qos {
Qos state() {
  return Qos().best_effort().keep_last(1).volatile_durability();
}
Qos command() {
  return Qos().reliable().keep_last(32).volatile_durability();
}
Qos latched() {
  return Qos().reliable().keep_last(1).transient_local();
}
Qos events() {
  return Qos().reliable().keep_last(256).transient_local_history(256);
}
Qos tf() {
  return Qos().reliable(std::chrono::milliseconds(5)).keep_last(100).volatile_durability();
}
Qos markers() {
  return Qos().reliable(std::chrono::milliseconds(5)).keep_last(5).volatile_durability();
}
}  // namespace qos

std::string side_topic(std::string_view topic, std::string_view side) {
  if (side.empty()) return std::string(topic);
  constexpr std::string_view kRoot = "hapticd/";
  const auto at = topic.find(kRoot);
  if (at == std::string_view::npos) {
    throw DdsError("dds: topic '" + std::string(topic) + "' has no hapticd/ to key by side");
  }
  const auto cut = at + kRoot.size();
  return std::string(topic.substr(0, cut)) + std::string(side) + "/" +
         std::string(topic.substr(cut));
}

Qos qos_for_topic(std::string_view topic) {
  // A per-hand topic (side_topic) has the QoS of the topic it keys.
  for (const std::string_view side : {"left/", "right/"}) {
    constexpr std::string_view kRoot = "hapticd/";
    const auto at = topic.find(kRoot);
    if (at != std::string_view::npos && topic.substr(at + kRoot.size()).starts_with(side)) {
      std::string plain(topic);
      plain.erase(at + kRoot.size(), side.size());
      return qos_for_topic(plain);
    }
  }
  if (topic == kGloveRawTopic || topic == kHandStateTopic || topic == kForceCommandTopic ||
      topic == kContactsTopic || topic == kRosJointStatesTopic || topic == kRosWristPoseTopic ||
      topic == kRosWristWrenchTopic) {
    return qos::state();
  }
  if (topic == kCommandRequestTopic || topic == kCommandReplyTopic) return qos::command();
  // robot_description and tf_static as robot_state_publisher writes them; the scene's meshes too.
  if (topic == kDiagnosticsTopic || topic == kStatusTopic || topic == kSceneTopic ||
      topic == kRosRobotDescriptionTopic || topic == kRosTfStaticTopic ||
      topic == kRosSceneMarkersTopic)
    return qos::latched();
  if (topic == kFaultTopic) return qos::events();
  if (topic == kRosTfTopic) return qos::tf();
  if (topic == kRosMarkersTopic) return qos::markers();
  throw DdsError("dds: unknown hapticd topic '" + std::string(topic) + "'");
}

}  // namespace hapticd::daemon::dds
