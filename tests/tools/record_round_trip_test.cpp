// The recorder's round trip over a whole minute (issue 19, "Done when"): 60 s of the simulated
// demo session (config/hapticd-sim.ini with the demo scene, the simulated wrist exploring it)
// recorded by the daemon itself ([record]), its glove records served through hapticd-glove-sim
// --motion bag: into a second daemon with the same calibration and scene whose simulated
// CyberForce serves the bag's wrist poses (the contacts compared too), and the bag replayed on
// DDS with hapticd-replay while hapticd-echo and a subscriber of the test's own listen.
//
// Label `tool`, not `integration`: it takes three minutes of wall time in a release build (60 s
// recorded, the same served again, half of it replayed at --rate 2), so it runs in tools/check's
// release and ASan passes but not in the TSan pass, where the record_test round trip (10 s) runs.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "hand_state_topic.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "round_trip.hpp"
#include "sim_glove_fixture.hpp"
#include "test_domain.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = daemon::dds;
namespace fs = std::filesystem;

constexpr auto kSession = 60s;

/// hapticd on the sim config with the demo scene, on `link`, recording itself into `sessions`
/// (glove_raw, hand_state and contacts, one bag).
std::vector<std::string> daemon_args(const SimGloveForDaemon& glove, const std::string& link,
                                     const fs::path& sessions) {
  std::vector<std::string> a = glove.daemon_args(HAPTICD_DEMO_SCENE, dds::test::test_domain_id());
  for (auto& s : a)
    if (s.starts_with("glove.device=")) s = "glove.device=" + link;
  for (const std::string& set :
       {"dds.config_file=" + dds::test::loopback_config(), std::string("realtime.policy=ignore"),
        std::string("record.enabled=true"), "record.folder=" + sessions.string(),
        std::string("record.topics=glove_raw,hand_state,contacts"),
        std::string("record.bag_size_mib=4096"), std::string("record.total_size_mib=8192")}) {
    a.push_back("--set");
    a.push_back(set);
  }
  return a;
}

/// A hand_state subscriber of the test's own (deep best-effort history).
struct HandStates : dds::test::HandStateTopic {
  HandStates() : HandStateTopic("record_round_trip_test") {}
  dds::Reader<dds::HandStateMsg> reader{participant, topic,
                                        dds::Qos().best_effort().keep_last(4096)};
  /// Takes what is waiting (up to `wait` for the first): the seqs, in arrival order.
  std::size_t drain(std::chrono::milliseconds wait, std::vector<std::uint64_t>* seqs = nullptr) {
    std::size_t n = 0;
    if (!reader.wait(wait)) return 0;
    while (true) {
      const auto got = reader.take(
          [&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
            if (seqs != nullptr) seqs->push_back(m.seq);
          },
          256);
      if (got <= 0) break;
      n += static_cast<std::size_t>(got);
    }
    return n;
  }
};

bool streams(HandStates& l, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + scaled(timeout);
  while (std::chrono::steady_clock::now() < end)
    if (l.drain(50ms) > 0) return true;
  return false;
}

/// The one bag folder under `sessions`.
fs::path only_bag(const fs::path& sessions) {
  std::vector<fs::path> bags;
  for (const auto& e : fs::directory_iterator(sessions))
    if (e.is_directory()) bags.push_back(e.path());
  if (bags.size() != 1)
    throw std::runtime_error(sessions.string() + ": " + std::to_string(bags.size()) + " bags");
  return bags.front();
}

/// Runs a daemon for `span` once it streams, then stops it (SIGTERM: its bag closed).
void run_session(const std::vector<std::string>& args, const std::string& log,
                 std::chrono::milliseconds span) {
  HandStates l;
  ChildProcess d(HAPTICD_BIN_DIR "/hapticd", args, {}, log);
  ASSERT_TRUE(streams(l, 60s)) << read_file(log);
  const auto end = std::chrono::steady_clock::now() + span;
  while (std::chrono::steady_clock::now() < end)
    l.drain(100ms);  // keeps the subscriber's history from filling
  d.signal(SIGTERM);
  ASSERT_EQ(d.wait_exit(60s), std::optional<int>(0)) << read_file(log);
}

TEST(RecordRoundTrip, SixtySecondsOfTheDemoSessionComeBackThroughADaemonAndOnDds) {
#if defined(__SANITIZE_ADDRESS__)
  // Three minutes and more of two daemons, a replay and an echo; under ASan it would cost CI
  // several more. The release pass runs it; the 10 s round trip (Record.ABagServedIntoASecond
  // DaemonGivesTheRecordedHandStates) runs here and under TSan, through the same code.
  GTEST_SKIP() << "the 60 s round trip runs in the release pass (CI time); the 10 s one runs here";
#endif
  TempDir dir;
  SimGloveForDaemon glove(dir.path(), 19);
  const fs::path s1 = dir.path() / "s1", s2 = dir.path() / "s2";

  // 1. The demo session, 60 s from the first hand state, recorded by the daemon itself.
  run_session(daemon_args(glove, glove.link, s1), (dir.path() / "hapticd1.err").string(), kSession);
  if (HasFatalFailure()) return;
  const fs::path bag1 = only_bag(s1);
  const Session first = read_session(bag1.string());
  const std::size_t n = first.glove.size();
  const double span_s =
      static_cast<double>(first.glove.back().sample_time_ns - first.glove.front().sample_time_ns) *
      1e-9;
  std::printf("recorded: %zu glove records over %.1f s, %zu hand states\n", n, span_s,
              first.hands.size());
  // The glove streams at about 100 Hz: a minute, even on a loaded machine.
  ASSERT_GT(span_s, 55.0);
  ASSERT_GT(n, 3000U);
  // Recorded from the session's first record (the readers exist before the daemon publishes).
  EXPECT_LE(first.glove.front().seq, 5U);

  // 2. Its glove records served into a second daemon (same calibration, config and scene) for the
  // bag's span and a little more.
  const std::string link2 = (dir.path() / "glove2").string();
  ChildProcess sim(HAPTICD_BIN_DIR "/hapticd-glove-sim",
                   {"--pty", "--link", link2, "--sensors", "22", "--keep-time", "--motion",
                    "bag:" + bag1.string()},
                   {}, (dir.path() / "sim.err").string());
  ASSERT_TRUE(eventually([&] { return fs::exists(link2); }, 10s))
      << read_file(dir.path() / "sim.err");
  // Its wrist: the simulated CyberForce serves the bag's recorded wrist poses (from its first
  // read, the second daemon's first tick, as the first daemon's bag starts at its first tick).
  std::vector<std::string> args2 = daemon_args(glove, link2, s2);
  if (std::getenv("HAPTICD_ROUND_TRIP_OWN_WRIST") == nullptr) {  // unset: the check it would fail
    args2.push_back("--set");
    args2.push_back("wrist.plugin_config=motion=bag:" + bag1.string());
  }
  run_session(args2, (dir.path() / "hapticd2.err").string(),
              std::chrono::milliseconds(static_cast<long>(span_s * 1000)) + scaled(5s));
  if (HasFatalFailure()) return;
  sim.signal(SIGTERM);
  const Session again = read_session(only_bag(s2).string());
  ASSERT_GT(again.glove.size(), n * 9 / 10) << read_file(dir.path() / "hapticd2.err");

  // What "the hand states match" means: each of the second daemon's glove records is the bag's
  // record (22 raw counts exactly) next in order, from the bag's first; and for every glove record
  // both daemons' servo computed a hand state from, the first such hand state has the same sensor,
  // projected and joint angles to 1e-9 rad (they are computed by the same code from the same
  // counts and calibration: measured equal to the bit), the same active constraints and both
  // calibrated. Left out: records whose deadband hold the bags do not determine (after a gap in
  // either glove stream; docs/RECORDING.md).
  const RoundTrip r = compare_round_trip(first, again);
  ASSERT_EQ(check_served(r, first, again), "");
  // Left out too: records no servo tick took (a tick takes the newest) and records read in one
  // burst (the same arrival time: which one a tick took is not known), both many on a loaded
  // machine (4 030 and 1 979 of about 5 800 compared in two runs at load 13-16, the servo at
  // 250 Hz instead of 1 kHz). A tenth still compares hundreds of hand states.
  EXPECT_GT(r.compared, n / 10);
  EXPECT_EQ(r.differing, 0U) << r.compared << " compared, worst " << r.worst << " rad, first "
                             << r.first_diff;

  // The wrist: the second daemon's simulated CyberForce served the recorded wrist poses, each at
  // its time since the first tick: at every compared record its wrist is the recorded one at that
  // time (linear between recorded ticks; the read comes a little after the tick's start, at the
  // demo's at most 0.15 m/s 1 ms is 0.15 mm). Its own scripted motion instead is 11 mm off at the
  // median, 71 mm at p99 (HAPTICD_ROUND_TRIP_OWN_WRIST=1, 2026-12-24).
  ASSERT_EQ(r.wrist_m.size(), r.compared - r.differing);
  EXPECT_LE(quantile(r.wrist_m, 0.5), 0.5e-3);
  EXPECT_LE(quantile(r.wrist_m, 0.99), 2e-3);
  // The contacts, where the glove and the wrist replays are in step: the glove record came as long
  // after the first tick in both sessions, within 15 ms (at the demo's at most 0.15 m/s, 2.3 mm of
  // wrist motion). The simulator keeps the bag's time across the second daemon's reconnects
  // (--keep-time), as the wrist does, so what remains is the two daemons' start (their first glove
  // record 52 and 62 ms after their first tick in two runs) and the load's delays in reading the
  // glove. There the same fingers touch the same objects but for a finger at an edge that the
  // wrist's motion in those milliseconds takes across (at most 1 %; 11 of 16 045 and 23 of 25 325
  // measured), the tracked fingertips are within 3 mm at p99 (1.3-1.6 mm measured), the contact
  // points within 1 mm at the median and 15 mm at p99 (0.07-0.19 and 6.5-8.4 mm in three runs:
  // the god-object proxy carries its path's history).
  std::printf("%zu of %zu compared records in step\n", r.in_step, r.compared);
  if (r.in_step >= 100) {
    EXPECT_LE(r.contact_differing, r.contact_fingers / 100) << r.first_contact_diff;
    EXPECT_LE(quantile(r.tracked_m, 0.99), 3e-3);
    // Contact points where some fingers touch (a run's records in step may all be in free space).
    if (r.point_m.size() >= 50) {
      EXPECT_LE(quantile(r.point_m, 0.5), 1e-3);
      EXPECT_LE(quantile(r.point_m, 0.99), 15e-3);
    }
  }

  // 3. The bag on DDS at twice its speed: hapticd-echo sees the recorded glove records (seq and
  // raw counts) in their order, and a subscriber of the test's own the recorded hand states.
  std::vector<std::uint64_t> recorded_hands;
  for (const auto& h : first.hands)
    recorded_hands.push_back(h.seq);
  std::sort(recorded_hands.begin(), recorded_hands.end());
  const std::string echo_out = (dir.path() / "echo.jsonl").string();
  ChildProcess echo(
      HAPTICD_BIN_DIR "/hapticd-echo",
      {"glove_raw", "--json", "--depth", "1000", "--domain",
       std::to_string(dds::test::test_domain_id()), "--dds-config", dds::test::loopback_config()},
      {}, echo_out);
  HandStates l;
  std::this_thread::sleep_for(scaled(2s));  // echo's reader discovered before the replay starts
  const std::string replay_log = (dir.path() / "replay.err").string();
  ChildProcess replay(HAPTICD_BIN_DIR "/hapticd-replay",
                      {bag1.string(), "--domain", std::to_string(dds::test::test_domain_id()),
                       "--rate", "2", "--wait", "10"},
                      {"CYCLONEDDS_URI=file://" + dds::test::loopback_config()}, replay_log);
  std::vector<std::uint64_t> seen;
  std::optional<int> rc;
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::milliseconds(static_cast<long>(span_s * 500)) + scaled(60s);
  while (!rc && std::chrono::steady_clock::now() < end) {
    l.drain(20ms, &seen);
    rc = replay.wait_exit(1ms);
  }
  ASSERT_EQ(rc, std::optional<int>(0)) << read_file(replay_log);
  // What is still on its way (the test's own receive thread starved on a loaded machine): until
  // nothing came for a second.
  while (l.drain(scaled(1000ms), &seen) > 0) {
  }
  // hapticd-echo prints behind the stream on a loaded machine (its --depth queue holds what it
  // has not printed) and a signal ends it without printing the rest: until its output has not
  // grown for 2 s.
  {
    std::uintmax_t size = 0;
    int still = 0;
    const auto until = std::chrono::steady_clock::now() + scaled(60s);
    while (still < 4 && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(500ms);
      std::error_code ec;
      const auto now = fs::file_size(echo_out, ec);
      still = now == size ? still + 1 : 0;
      size = now;
    }
  }
  echo.signal(SIGINT);
  ASSERT_EQ(echo.wait_exit(10s), std::optional<int>(0)) << read_file(echo_out);

  // The recorded hand states, in their order (best-effort on loopback may drop one, rarely).
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_GT(seen.size(), recorded_hands.size() * 95 / 100);
  // To the end (best-effort: the very last may be the one lost).
  EXPECT_GE(seen.back(), recorded_hands[recorded_hands.size() * 99 / 100]);
  for (const auto s : seen)
    ASSERT_TRUE(std::binary_search(recorded_hands.begin(), recorded_hands.end(), s)) << s;

  // hapticd-echo's glove records: each the bag's record of that seq, counts exactly, in order.
  std::map<std::uint64_t, const GloveRow*> by_seq;
  for (const auto& g : first.glove)
    by_seq.emplace(g.seq, &g);
  std::ifstream in(echo_out);
  std::string line;
  std::vector<std::uint64_t> echoed;
  while (std::getline(in, line)) {
    if (!line.starts_with("{")) continue;
    const auto j = nlohmann::json::parse(line);
    const auto seq = j.at("seq").get<std::uint64_t>();
    const auto it = by_seq.find(seq);
    ASSERT_NE(it, by_seq.end()) << "echoed seq " << seq << " is not in the bag";
    const auto raw = j.at("raw").get<std::vector<std::uint16_t>>();
    ASSERT_EQ(raw.size(), 22U);
    for (std::size_t i = 0; i < 22; ++i)
      ASSERT_EQ(raw[i], it->second->raw[i]) << "seq " << seq << " sensor " << i;
    echoed.push_back(seq);
  }
  std::printf("replayed: %zu of %zu hand states seen, hapticd-echo %zu of %zu glove records\n",
              seen.size(), recorded_hands.size(), echoed.size(), n);
  ASSERT_FALSE(echoed.empty()) << read_file(echo_out);
  EXPECT_TRUE(std::is_sorted(echoed.begin(), echoed.end()));
  EXPECT_GT(echoed.size(), n * 95 / 100);
  EXPECT_GE(echoed.back(), first.glove[n * 99 / 100].seq);
}

}  // namespace
}  // namespace hapticd::test
