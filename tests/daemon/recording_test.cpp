// The daemon's own [record] (daemon/src/recording.cpp) on a participant of the test's own, without
// the daemon: samples the test writes are queued in the recorder's readers before its thread
// starts, so its first pass takes them all at once, as a pass of a recorder the machine starved
// does. The limits must hold within one sample for such a pass, not within the pass.
#include "recording.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "hand_state_topic.hpp"
#include "hapticd/daemon/bag/reader.hpp"
#include "hapticd/daemon/bag/writer.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "time_scale.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = daemon::dds;
namespace fs = std::filesystem;

std::uintmax_t folder_bytes(const fs::path& dir) {
  std::uintmax_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) n += e.file_size();
  return n;
}

struct Burst : dds::test::HandStateTopic {
  Burst() : HandStateTopic("recording_test") {}
  dds::Writer<dds::HandStateMsg> writer{participant, topic,
                                        dds::qos_for_topic(dds::kHandStateTopic)};
  /// Writes hand states seq first..first+n-1 (delivered at once to the in-process readers).
  void write(std::uint64_t first, std::uint64_t n) {
    dds::HandStateMsg m{};
    m.sensor_count = 22;
    for (std::uint64_t k = 0; k < n; ++k) {
      m.seq = first + k;
      ASSERT_EQ(writer.write(m), DDS_RETCODE_OK);
    }
  }
};

/// The hand states' seqs in the bags under `folder`, every one.
std::vector<std::uint64_t> recorded_seqs(const fs::path& folder, std::size_t* bag_count) {
  std::vector<std::uint64_t> seqs;
  *bag_count = 0;
  for (const auto& e : fs::directory_iterator(folder)) {
    if (!e.is_directory()) continue;
    ++*bag_count;
    for (const auto& m :
         daemon::bag::read_topic(e.path(), "/hapticd/hand_state", "hapticd/msg/HandState")) {
      daemon::bag::CdrIn c(m.data);
      seqs.push_back(c.get<std::uint64_t>());
    }
  }
  std::sort(seqs.begin(), seqs.end());
  return seqs;
}

bool eventually_stopped(const daemon::detail::SelfRecorder& r) {
  const auto end = std::chrono::steady_clock::now() + scaled(30s);
  while (std::chrono::steady_clock::now() < end) {
    if (r.state().starts_with("stopped")) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

constexpr std::uintmax_t kPage = 65536;  // BagWriter's page size

/// [record] of hand_state alone into `dir`/sessions.
daemon::RecordConfig hand_states_into(const TempDir& dir, double bag_mib, double total_mib) {
  daemon::RecordConfig rc;
  rc.enabled = true;
  rc.folder = (dir.path() / "sessions").string();
  rc.topics = {"hand_state"};
  rc.bag_size_mib = bag_mib;
  rc.total_size_mib = total_mib;
  return rc;
}

/// The daemon's self-recorder on hand states into a folder of its own (bags of `bag_mib`, all of
/// them `total_mib`), started once 3000 hand states (seq 1..3000, 3.5 MB) are queued for it, so
/// that its first pass takes them all.
struct BurstRecording {
  BurstRecording(double bag_mib, double total_mib)
      : rc(hand_states_into(dir, bag_mib, total_mib)), recorder(rc, burst.participant) {
    burst.write(1, 3000);
    recorder.start();
  }
  TempDir dir;
  Burst burst;
  const daemon::RecordConfig rc;
  daemon::detail::SelfRecorder recorder;
};

TEST(SelfRecorderLimits, APassOfThousandsOfSamplesStopsAtTheTotalLimitWithinOneSample) {
  // About 3 000 x 1.2 kB: 3.5 MB queued, 3.5 times the limit, taken by the first pass.
  BurstRecording b(100, 1.0);
  auto& rc = b.rc;
  auto& recorder = b.recorder;
  ASSERT_TRUE(eventually_stopped(recorder)) << recorder.state();
  recorder.stop();
  EXPECT_NE(recorder.state().find("record.total_size_mib reached"), std::string::npos)
      << recorder.state();
  const std::uintmax_t limit = 1048576;
  const std::uintmax_t bytes = folder_bytes(rc.folder);
  std::size_t bags = 0;
  const auto seqs = recorded_seqs(rc.folder, &bags);
  std::printf("stopped at %ju bytes (limit %ju), %zu hand states in %zu bag\n", bytes, limit,
              seqs.size(), bags);
  // Past the limit by at most what the last sample's insert added: its b-tree pages (a table
  // leaf and an index leaf of 64 KiB; a checked-per-pass limit took all 3.5 MB here).
  EXPECT_LE(bytes, limit + 2 * kPage);
  EXPECT_GE(bytes, limit - kPage) << "stopped long before the limit";
  ASSERT_FALSE(seqs.empty());
  EXPECT_LT(seqs.size(), 3000U);
  // What was recorded is the start of the burst, without a gap.
  EXPECT_EQ(seqs.front(), 1U);
  EXPECT_EQ(seqs.back(), seqs.size());
  EXPECT_EQ(recorder.messages(), seqs.size());
}

TEST(SelfRecorderLimits, APassOfThousandsOfSamplesRotatesEachBagAtItsLimit) {
  BurstRecording b(0.75, 100);
  auto& rc = b.rc;
  auto& recorder = b.recorder;
  // All of it in bags of 0.75 MiB: 3000 hand states, four or more bags.
  const auto end = std::chrono::steady_clock::now() + scaled(30s);
  while (recorder.messages() < 3000 && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(10ms);
  recorder.stop();
  std::size_t bags = 0;
  const auto seqs = recorded_seqs(rc.folder, &bags);
  ASSERT_EQ(seqs.size(), 3000U);
  EXPECT_EQ(seqs.front(), 1U);
  EXPECT_EQ(seqs.back(), 3000U);
  EXPECT_GE(bags, 4U);
  for (const auto& e : fs::directory_iterator(rc.folder)) {
    SCOPED_TRACE(e.path().string());
    const auto db = daemon::bag::bag_database(e.path());
    const auto size = fs::file_size(db);
    std::printf("%s: %ju bytes\n", db.filename().c_str(), static_cast<std::uintmax_t>(size));
    // Each bag, metadata.yaml included, within one sample's pages of 0.75 MiB.
    EXPECT_LE(folder_bytes(e.path()), 786432U + 2 * kPage);
  }
}

}  // namespace
}  // namespace hapticd::test
