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
}  // namespace qos

Qos qos_for_topic(std::string_view topic) {
  if (topic == kGloveRawTopic || topic == kHandStateTopic || topic == kForceCommandTopic ||
      topic == kContactsTopic || topic == kRosJointStatesTopic || topic == kRosWristPoseTopic ||
      topic == kRosWristWrenchTopic) {
    return qos::state();
  }
  if (topic == kCommandRequestTopic || topic == kCommandReplyTopic) return qos::command();
  if (topic == kDiagnosticsTopic || topic == kStatusTopic || topic == kSceneTopic)
    return qos::latched();
  if (topic == kFaultTopic) return qos::events();
  throw DdsError("dds: unknown hapticd topic '" + std::string(topic) + "'");
}

}  // namespace hapticd::daemon::dds
