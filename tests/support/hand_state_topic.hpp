// A participant of a test's own, on the test's DDS domain (test_domain.hpp) and the shipped
// loopback configuration, with the hand_state topic on it: for the tests that write hand states
// themselves or read the daemon's.
#pragma once

#include <string>

#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "test_domain.hpp"

namespace hapticd::daemon::dds::test {

/// The participant `name` and its hand_state topic; a test's writer or reader takes both.
struct HandStateTopic {
  explicit HandStateTopic(const std::string& name)
      : participant(ParticipantConfig(test_domain_id(), loopback_config(), name)) {}
  Participant participant;
  Topic topic = make_topic<HandStateMsg>(participant, kHandStateTopic);
};

}  // namespace hapticd::daemon::dds::test
