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

namespace {

// A hapticd is there when its latched status or a hand state arrives within a second.
bool daemon_publishes_on(std::uint32_t d, const std::string& dds_xml) {
  dds::ParticipantConfig pc;
  pc.domain_id = d;
  pc.config = dds_xml;
  pc.name = "hapticd-soak-probe";
  dds::Participant p(pc);
  const auto status_topic = dds::make_topic<dds::DaemonStatusMsg>(p, dds::kStatusTopic);
  const auto hand_topic = dds::make_topic<dds::HandStateMsg>(p, dds::kHandStateTopic);
  dds::Reader<dds::DaemonStatusMsg> status(p, status_topic, dds::qos::latched());
  dds::Reader<dds::HandStateMsg> hand(p, hand_topic, dds::qos::state());
  const auto end = std::chrono::steady_clock::now() + 1s;
  while (std::chrono::steady_clock::now() < end) {
    (void)hand.wait(50ms);
    if (hand.take([](const dds::HandStateMsg&, const dds_sample_info_t&) {}) > 0 ||
        status.take([](const dds::DaemonStatusMsg&, const dds_sample_info_t&) {}) > 0) {
      return true;
    }
  }
  return false;
}

}  // namespace

tools::DomainClaim unused_domain(std::uint32_t first, const std::string& dds_xml) {
  for (std::uint32_t k = 0; k < kSoakDomainCount; ++k) {
    const std::uint32_t d = kFirstSoakDomain + (first - kFirstSoakDomain + k) % kSoakDomainCount;
    // The claim first: another soak (or soak_test) that is still starting its daemon publishes
    // nothing yet, and under load discovery can take longer than the probe's second; the claim
    // holds from the moment it is taken. The probe then catches whatever does not claim.
    tools::DomainClaim claim = tools::try_claim_domain(d);
    if (!claim.held()) continue;
    if (!daemon_publishes_on(d, dds_xml)) return claim;
  }
  return {first, -1};
}

}  // namespace hapticd::soak
