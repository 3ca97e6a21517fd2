#include <unistd.h>

#include <chrono>
#include <string>

#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "soak.hpp"

namespace hapticd::soak {
namespace dds = hapticd::daemon::dds;
using namespace std::chrono_literals;

std::uint32_t pid_soak_domain() {
  return kFirstSoakDomain + static_cast<std::uint32_t>(::getpid()) % kSoakDomainCount;
}

std::uint32_t unused_domain(std::uint32_t first, const std::string& dds_xml) {
  for (std::uint32_t k = 0; k < kSoakDomainCount; ++k) {
    const std::uint32_t d = kFirstSoakDomain + (first - kFirstSoakDomain + k) % kSoakDomainCount;
    dds::ParticipantConfig pc;
    pc.domain_id = d;
    pc.config = dds_xml;
    pc.name = "hapticd-soak-probe";
    dds::Participant p(pc);
    const auto status_topic = dds::make_topic<dds::DaemonStatusMsg>(p, dds::kStatusTopic);
    const auto hand_topic = dds::make_topic<dds::HandStateMsg>(p, dds::kHandStateTopic);
    dds::Reader<dds::DaemonStatusMsg> status(p, status_topic, dds::qos::latched());
    dds::Reader<dds::HandStateMsg> hand(p, hand_topic, dds::qos::state());
    bool busy = false;
    const auto end = std::chrono::steady_clock::now() + 1s;
    while (!busy && std::chrono::steady_clock::now() < end) {
      (void)hand.wait(50ms);
      busy = hand.take([](const dds::HandStateMsg&, const dds_sample_info_t&) {}) > 0 ||
             status.take([](const dds::DaemonStatusMsg&, const dds_sample_info_t&) {}) > 0;
    }
    if (!busy) return d;
  }
  return first;
}

}  // namespace hapticd::soak
