// hapticd-soak's choice of DDS domain (unused_domain): a domain where a hapticd publishes, seen by
// its latched status or by its stream of hand states, is passed over for the next soak domain.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <string_view>
#include <thread>

#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/tools/domain_claim.hpp"
#include "soak.hpp"
#include "status_sample.hpp"

namespace {

namespace dds = hapticd::daemon::dds;
namespace soak = hapticd::soak;
using namespace std::chrono_literals;

const std::string kLoopback = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";

bool in_soak_range(std::uint32_t d) {
  return d >= soak::kFirstSoakDomain && d < soak::kFirstSoakDomain + soak::kSoakDomainCount;
}

dds::Participant participant(std::uint32_t domain) {
  dds::ParticipantConfig pc;
  pc.domain_id = domain;
  pc.config = kLoopback;
  pc.name = "soak-domain-test";
  return dds::Participant(pc);
}

/// The first soak domain nobody holds, claimed. The passed-over tests publish only on such a
/// domain, so that a soak running beside them (the ctest -j suite runs soak_test at the same time)
/// never reads their fake samples; they give the claim up just before the choice, which must then
/// see the traffic itself.
hapticd::tools::DomainClaim claim_soak_domain() {
  return hapticd::tools::claim_domain(soak::kFirstSoakDomain, soak::kSoakDomainCount, 0);
}

/// A writer of T on `topic_name` on the first soak domain nobody holds, claimed
/// (claim_soak_domain): what a passed-over test publishes with.
template <typename T>
struct ClaimedDomainWriter {
  ClaimedDomainWriter(std::string_view topic_name, const dds::Qos& qos)
      : claim(claim_soak_domain()),
        p(participant(claim.id())),
        topic(dds::make_topic<T>(p, topic_name)),
        w(p, topic, qos) {}
  hapticd::tools::DomainClaim claim;
  dds::Participant p;
  dds::Topic topic;
  dds::Writer<T> w;
};

/// Gives `mine` up and checks that the choice beside it passes it over for another soak domain.
void expect_passed_over(hapticd::tools::DomainClaim& mine, const char* what) {
  const std::uint32_t busy = mine.id();
  mine.release();
  const std::uint32_t d = soak::unused_domain(busy, kLoopback).id();
  EXPECT_NE(d, busy) << "chose the domain " << what;
  EXPECT_TRUE(in_soak_range(d)) << d;
}

TEST(SoakDomain, ADomainWithALatchedDaemonStatusIsPassedOver) {
  ClaimedDomainWriter<dds::DaemonStatusMsg> mine(dds::kStatusTopic, dds::qos::latched());
  ASSERT_TRUE(mine.claim.held()) << "every soak domain is held";
  hapticd::test::StatusSample status;  // "running", "test"
  ASSERT_EQ(mine.w.write(status.msg()), DDS_RETCODE_OK);
  expect_passed_over(mine.claim, "a daemon's status is latched on");
}

TEST(SoakDomain, ADomainWithHandStatesStreamingIsPassedOver) {
  ClaimedDomainWriter<dds::HandStateMsg> mine(dds::kHandStateTopic, dds::qos::state());
  ASSERT_TRUE(mine.claim.held()) << "every soak domain is held";
  std::atomic<bool> stop{false};
  std::thread pub([&] {
    dds::HandStateMsg h{};
    while (!stop.load()) {
      ++h.seq;
      (void)mine.w.write(h);
      std::this_thread::sleep_for(5ms);
    }
  });
  expect_passed_over(mine.claim, "a daemon streams hand states on");
  stop.store(true);
  pub.join();
}

TEST(SoakDomain, ADomainClaimedByAnotherSoakIsPassedOverBeforeItsDaemonPublishes) {
  // A soak still starting its daemon publishes nothing yet: only its claim says the domain is
  // taken (the 1-hour soak of 2026-12-17 read a test soak's uncalibrated start-up states so).
  // "Another soak": a claim on the first soak domain nobody holds (a soak running beside this
  // test, say the 1-hour one, holds one already).
  hapticd::tools::DomainClaim other = claim_soak_domain();
  ASSERT_TRUE(other.held()) << "every soak domain is held";
  const std::uint32_t first = other.id();
  const hapticd::tools::DomainClaim mine = soak::unused_domain(first, kLoopback);
  EXPECT_TRUE(mine.held());
  EXPECT_NE(mine.id(), first) << "chose a domain another soak holds";
  EXPECT_TRUE(in_soak_range(mine.id())) << mine.id();
  // While held, nobody else gets it; released, it is free again.
  EXPECT_FALSE(hapticd::tools::try_claim_domain(mine.id()).held());
  other.release();
  EXPECT_TRUE(hapticd::tools::try_claim_domain(first).held());
}

TEST(DomainClaim, ClaimsCycleFromTheStartAndSkipHeldIds) {
  for (std::uint32_t id = 230; id < 233; ++id) {  // ids no test or soak uses, unless this test
    if (!hapticd::tools::try_claim_domain(id).held()) GTEST_SKIP() << id << " held elsewhere";
  }
  const hapticd::tools::DomainClaim a = hapticd::tools::claim_domain(230, 3, 4);  // 230 + 4 % 3
  ASSERT_TRUE(a.held());
  EXPECT_EQ(a.id(), 231u);
  const hapticd::tools::DomainClaim b = hapticd::tools::claim_domain(230, 3, 1);
  EXPECT_EQ(b.id(), 232u) << "231 is held: the next one";
  const hapticd::tools::DomainClaim c = hapticd::tools::claim_domain(230, 3, 1);
  EXPECT_EQ(c.id(), 230u) << "cycles round";
  const hapticd::tools::DomainClaim d = hapticd::tools::claim_domain(230, 3, 1);
  EXPECT_FALSE(d.held()) << "all three held";
  EXPECT_EQ(d.id(), 231u);
}

TEST(SoakDomain, HandStatesFromASecondWriterOnTheDomainFailTheRunByName) {
  // Something that does not claim (another user's older soak, a daemon started by hand) on the
  // soak's domain: its hand states must not pass for the soak's daemon's.
  hapticd::tools::DomainClaim claim = soak::unused_domain(soak::pid_soak_domain(), kLoopback);
  ASSERT_TRUE(claim.held());
  soak::SoakOptions opt;
  opt.duration_s = 6.0;
  opt.seed = 3;
  opt.hapticd_path = std::string(HAPTICD_BIN_DIR) + "/hapticd";
  opt.config_dir = HAPTICD_CONFIG_DIR;
  opt.domain_id = claim.id();
  std::atomic<bool> stop{false};
  std::thread intruder([&] {
    std::this_thread::sleep_for(4s);  // the daemon's writer is the first the soak sees
    auto p = participant(claim.id());
    const auto topic = dds::make_topic<dds::HandStateMsg>(p, dds::kHandStateTopic);
    dds::Writer<dds::HandStateMsg> w(p, topic, dds::qos::state());
    dds::HandStateMsg h{};
    while (!stop.load()) {
      ++h.seq;
      (void)w.write(h);  // uncalibrated, stale: what a daemon starting up publishes
      std::this_thread::sleep_for(5ms);
    }
  });
  const soak::SoakReport report = soak::run_soak(opt);
  stop.store(true);
  intruder.join();
  bool named = false;
  for (const auto& f : report.failures) {
    named = named || f.find("second writer on DDS domain " + std::to_string(claim.id())) !=
                         std::string::npos;
  }
  EXPECT_TRUE(named) << "no failure names the second writer; failures: " << report.failures.size();
}

}  // namespace
