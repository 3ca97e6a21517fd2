// The shipped loopback configuration: two processes discover each other with it, and Cyclone's
// own trace shows that nothing but 127.0.0.1 on "lo" is used.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <thread>

#include "hapticd/daemon/dds/entity.hpp"
#include "test_domain.hpp"

namespace hapticd::daemon::dds {
namespace {

using namespace std::chrono_literals;

// Waits until a remote participant whose user data equals `name` is discovered.
bool discover(const Participant& self, const std::string& name, std::chrono::seconds timeout) {
  const dds_entity_t reader =
      dds_create_reader(self.handle(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
  if (reader < 0) return false;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  bool found = false;
  while (!found && std::chrono::steady_clock::now() < deadline) {
    void* buffers[16] = {};
    dds_sample_info_t infos[16];
    const dds_return_t n = dds_take(reader, buffers, infos, 16, 16);
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* p = static_cast<const dds_builtintopic_participant_t*>(buffers[i]);
      void* data = nullptr;
      size_t size = 0;
      if (dds_qget_userdata(p->qos, &data, &size) && data != nullptr) {
        found = found || std::string(static_cast<const char*>(data), size) == name;
        dds_free(data);
      }
    }
    if (n > 0) dds_return_loan(reader, buffers, n);
    if (!found) std::this_thread::sleep_for(20ms);
  }
  dds_delete(reader);
  return found;
}

TEST(DdsLoopback, TwoProcessesDiscoverEachOtherOnlyOverLoopback) {
  const std::uint32_t domain = test::test_domain_id();
  const std::string config = test::loopback_config();
  const auto trace = std::filesystem::temp_directory_path() /
                     ("hapticd_dds_loopback_" + std::to_string(::getpid()) + ".log");
  std::filesystem::remove(trace);

  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // No DDS entity exists in the parent yet, so the child starts from a clean library.
    int rc = 1;
    try {
      const Participant peer({domain, config, "loopback-test-child"});
      rc = discover(peer, "loopback-test-parent", 20s) ? 0 : 2;
      std::this_thread::sleep_for(500ms);  // let the parent see us too
    } catch (...) {
      rc = 3;
    }
    ::_exit(rc);
  }

  bool found = false;
  {
    const std::string traced = "file://" + std::filesystem::absolute(config).string() +
                               ",<Tracing><Category>trace</Category><OutputFile>" + trace.string() +
                               "</OutputFile></Tracing>";
    const Participant self({domain, traced, "loopback-test-parent"});
    found = discover(self, "loopback-test-child", 20s);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "the child did not discover the parent";
  }
  EXPECT_TRUE(found) << "the parent did not discover the child";

  // Cyclone's trace: the interface, our own address, and every locator used.
  std::ifstream in(trace);
  ASSERT_TRUE(in) << trace;
  const std::regex locator(R"(udp/(\d+\.\d+\.\d+\.\d+))");
  bool interface_lo = false;
  bool ownip_loopback = false;
  std::set<std::string> addresses;
  std::size_t lines = 0;
  for (std::string line; std::getline(in, line);) {
    ++lines;
    if (line.find("selected interfaces: lo (") != std::string::npos &&
        line.find(',') == std::string::npos) {
      interface_lo = true;  // exactly one interface selected, and it is lo
    }
    if (line.find("ownip: udp/127.0.0.1") != std::string::npos) ownip_loopback = true;
    // The configuration dump, the list of the host's interfaces Cyclone chooses from, and the
    // (unused, AllowMulticast=false) multicast defaults name addresses that are never sent to;
    // every other address in the trace is a locator in use.
    if (line.find("config:") != std::string::npos || line.find(" MC: ") != std::string::npos ||
        line.find(": interfaces: ") != std::string::npos) {
      continue;
    }
    for (std::sregex_iterator it(line.begin(), line.end(), locator), end; it != end; ++it) {
      addresses.insert((*it)[1]);
    }
  }
  EXPECT_GT(lines, 50U);
  EXPECT_TRUE(interface_lo);
  EXPECT_TRUE(ownip_loopback);
  ASSERT_FALSE(addresses.empty());
  for (const auto& a : addresses)
    EXPECT_EQ(a, "127.0.0.1");
  std::filesystem::remove(trace);
}

TEST(DdsLoopback, MissingConfigFileIsNamedInTheError) {
  try {
    const Participant p({test::test_domain_id(), "/nonexistent/cyclone.xml", "x"});
    FAIL() << "no exception";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cyclone.xml"), std::string::npos)
        << e.what();
  }
}

TEST(DdsLoopback, OutOfRangeDomainIsRejected) {
  EXPECT_THROW(Participant({233, test::loopback_config(), "x"}), DdsError);
}

TEST(DdsLoopback, SecondParticipantMustUseTheSameConfig) {
  const Participant a({test::test_domain_id(), test::loopback_config(), "a"});
  const Participant b({test::test_domain_id(), test::loopback_config(), "b"});
  EXPECT_GT(b.handle(), 0);
  EXPECT_THROW(Participant({test::test_domain_id(), "<Tracing/>", "c"}), DdsError);
}

TEST(DdsTestDomain, AClaimedDomainIsNotHandedOutAgainWhileHeld) {
  // Two test processes starting from the same pid-derived id get different domains: the claim
  // from this process's start is already held (by test_domain_id), so another claim moves on.
  const std::uint32_t mine = test::test_domain_id();
  ASSERT_GE(mine, 20u);
  ASSERT_LE(mine, 219u);
  EXPECT_EQ(test::test_domain_id(), mine) << "not stable within a process";
  const std::uint32_t other = test::claim_test_domain(mine - 20);
  EXPECT_NE(other, mine);
  EXPECT_GE(other, 20u);
  EXPECT_LE(other, 219u);
  // The claim is visible to a separate process, through the lock file.
  const std::string lock = std::string(test::kDomainLockDir) + "/" + std::to_string(mine) + ".lock";
  EXPECT_NE(std::system(("flock -n " + lock + " true").c_str()), 0)
      << lock << " not locked by this process";
}

}  // namespace
}  // namespace hapticd::daemon::dds
