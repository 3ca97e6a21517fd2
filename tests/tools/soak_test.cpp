// Runs tools/hapticd-soak for 60 s against the built daemon and asserts on its JSON report: no
// crash or hang, every fault kind injected and recovered from within the goal, no force above
// the device profiles, no NaN, no leak of file descriptors or threads, bounded memory growth.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "test_files.hpp"

namespace {

using hapticd::test::read_file;

// Under ThreadSanitizer every thread of the daemon and of the soak's own reader runs 5-15x slower
// and TSan's own shadow memory and history grow with the run: the soak's best-effort reader misses
// more hand states than the 5 % it allows a release build, ticks overrun, so the 10 ms fault ramp
// can end a tick late, and resident memory grows by tens of MiB that are TSan's. Those bounds
// measure speed and memory, which TSan does not test; the release and ASan runs hold them. Every
// check of behaviour stays. The fault timing gets 20 ms on its bound and a hang is a silence of
// 3 s, not 1 (the clean-clone CI run before stop 28: a glove unplug zeroed 63.7 ms after its last
// good record, bound 60 ms, and one hand_state silence of 1.07 s, with ctest's other TSan test
// beside it); a force that never reaches zero, a missing fault event or a stalled daemon still
// fail. Under AddressSanitizer the daemon's exit includes LeakSanitizer's scan of its whole heap,
// which the SIGTERM-to-exit bound would otherwise charge to the daemon (1.2 s seen at load 5).
#if defined(__SANITIZE_THREAD__)
constexpr const char* kGapBound =
    " --max-gap-fraction 0.3 --stale-goal-ms 20 --max-rss-growth-mib 256 --stop-goal-ms 3000"
    " --fault-bound-slack-ms 20 --hang-s 3";
constexpr double kMaxRssGrowthKib = 256 * 1024;
constexpr double kStopBoundS = 3.0;
#elif defined(__SANITIZE_ADDRESS__)
constexpr const char* kGapBound = " --stop-goal-ms 3000";
constexpr double kMaxRssGrowthKib = 16 * 1024;
constexpr double kStopBoundS = 3.0;
#else
constexpr const char* kGapBound = "";
constexpr double kMaxRssGrowthKib = 16 * 1024;
constexpr double kStopBoundS = 1.0;
#endif

/// Runs a soak of `duration` (60 s) with `extra` options; its JSON report, and its text in
/// `text`. With `exit_status`, the soak's exit status goes there instead of being expected 0.
nlohmann::json run_soak(const std::string& extra, std::string& text, int* exit_status = nullptr,
                        const std::string& duration = "60s") {
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("hapticd-soak-test-" + std::to_string(::getpid())))
          .string();
  std::filesystem::create_directories(dir);
  const std::string json_path = dir + "/report.json";
  const std::string cmd = std::string(HAPTICD_BIN_DIR) + "/hapticd-soak --duration " + duration +
                          " --seed 7" + kGapBound + extra + " --config-dir " + HAPTICD_CONFIG_DIR +
                          " --hapticd " + HAPTICD_BIN_DIR + "/hapticd --json-file " + json_path +
                          " > " + dir + "/report.txt 2>&1";
  const int rc = std::system(cmd.c_str());
  text = read_file(dir + "/report.txt");
  const std::string json = read_file(json_path);
  std::filesystem::remove_all(dir);
  if (exit_status != nullptr) {
    *exit_status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    if (*exit_status == 77) return nlohmann::json::object();  // cannot run here: no report
  }
  EXPECT_FALSE(json.empty()) << "no JSON report; output:\n" << text;
  if (exit_status == nullptr) {
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << text;
  }
  auto report = nlohmann::json::parse(json, nullptr, false);
  EXPECT_TRUE(report.is_object()) << "the report is not one JSON object:\n" << json;
  return report.is_object() ? report : nlohmann::json::object();
}

/// The daemon's health, safety and fault timing in a soak's report, as for every soak.
void expect_healthy(const nlohmann::json& report, const std::string& text);

/// Each device error the daemon timed was judged against the bound for where the devices are
/// (force_control/fault_bounds.hpp, as shipped: 10 ms in process; behind a bridge 20 ms for the
/// wrist, whose interval holds the link, 10 ms for the fingers, whose interval starts at the
/// daemon's own tick). The bound's choice itself: soak_bounds_test.
void expect_device_bounds(const nlohmann::json& report, double wrist_bound_ms) {
  for (const auto& f : report.at("faults")) {
    if (!f.contains("daemon_reason")) continue;
    const auto reason = f.at("daemon_reason").get<std::string>();
    if (reason == "wrist_device_error") {
      EXPECT_DOUBLE_EQ(f.at("last_record_bound_ms").get<double>(), wrist_bound_ms) << f;
    } else if (reason == "finger_device_error") {
      EXPECT_DOUBLE_EQ(f.at("last_record_bound_ms").get<double>(), 10.0) << f;
    }
  }
}

/// Every bridge fault (killed, replies stopped, its device faulted) ran, on both devices, and
/// only device faults were injected (force_via udp, udp-netns).
void expect_every_bridge_fault(const nlohmann::json& report, const std::string& text) {
  std::set<std::string> hows, devices;
  for (const auto& f : report.at("faults")) {
    EXPECT_EQ(f.at("kind"), "force_device_fault") << f;
    const auto note = f.at("note").get<std::string>();
    for (const char* device : {"wrist", "fingers"}) {
      for (const char* how :
           {"bridge killed", "bridge replies stopped", "bridge's device faulted"}) {
        if (note.rfind(std::string(device) + " via udp: " + how, 0) == 0) {
          hows.insert(how);
          devices.insert(device);
        }
      }
    }
  }
  EXPECT_EQ(hows.size(), 3U) << "not every bridge fault:\n" << text;
  EXPECT_EQ(devices.size(), 2U) << "not both devices:\n" << text;
}

TEST(Soak, SixtySecondsOfFaultsLeaveTheDaemonHealthy) {
  std::string text;
  const auto report = run_soak("", text);
  ASSERT_TRUE(report.contains("ok")) << text;
  EXPECT_EQ(report.at("ok"), true) << text;
  EXPECT_EQ(report.at("force_via"), "sim");
  std::set<std::string> kinds;
  for (const auto& f : report.at("faults"))
    kinds.insert(f.at("kind").get<std::string>());
  for (const char* k : {"glove_unplug", "glove_garbage", "glove_dropped_bytes", "glove_stall",
                        "subscriber_burst", "sighup_corrupt_calibration", "calibration_replaced",
                        "slow_subscriber", "force_device_fault"}) {
    EXPECT_EQ(kinds.count(k), 1U) << k << " never injected\n" << text;
  }
  expect_device_bounds(report, 10.0);
  expect_healthy(report, text);
}

// The force devices behind one hapticd-force-bridge each, over the udp plug-in on loopback: the
// device faults go through the bridges (killed, stopped, its device faulted, for the wrist and
// the fingers by turns), with the same fault timing and bounds as in-process.
TEST(Soak, SixtySecondsWithTheForceDevicesBehindUdpBridges) {
#if defined(__SANITIZE_THREAD__)
  // Under TSan the bridges' and the daemon's threads run 5-15x slower and their watchdogs trip
  // with no fault injected; the udp plug-in's behaviour under TSan is held by
  // daemon_force_udp_test, and the in-process soak above runs here.
  GTEST_SKIP() << "the udp soak runs in the release and ASan passes; daemon_force_udp_test here";
#endif
  std::string text;
  // Only the device faults, a second apart: each bridge fault on each device twice or more in
  // 60 s. Watchdogs of 100 periods (100 ms): this 2-core machine, loaded, starves the servo and
  // the bridges for over 10 ms often enough (hundreds of times a minute, measured) that the
  // shipped 10 would trip without a fault and leave little force to see go to zero.
  const auto report = run_soak(
      " --force-via udp --udp-watchdog-periods 100 --kinds force_device_fault --fault-gap 1", text);
  ASSERT_TRUE(report.contains("ok")) << text;
  EXPECT_EQ(report.at("ok"), true) << text;
  EXPECT_EQ(report.at("force_via"), "udp");
  // Each fault waits up to 10 s for a force: a loaded machine leaves room for few. Three hold
  // every bridge fault (the devices alternate, the kinds cycle by threes); six, each on both.
  expect_every_bridge_fault(report, text);
  expect_device_bounds(report, 20.0);
  expect_healthy(report, text);
}

// The same across a pair of network namespaces the soak makes itself: the bridges in one, the
// daemon and the soak's DDS in the other, a veth between (hapticd-soak --force-via udp-netns).
// Skipped, with the soak's reason, where namespaces cannot be made (it exits 77); runs in the
// release pass only (below).
TEST(Soak, SixtySecondsWithTheForceDevicesBehindBridgesAcrossANamespacePair) {
#if defined(__SANITIZE_THREAD__)
  // As the loopback udp soak above: under TSan the bridges' and the daemon's threads run 5-15x
  // slower and their watchdogs trip with no fault injected; daemon_force_udp_netns_test holds
  // the plug-in across the veth under TSan.
  GTEST_SKIP() << "the udp-netns soak runs in the release pass; "
                  "daemon_force_udp_netns_test here";
#elif defined(__SANITIZE_ADDRESS__)
  // Under ASan the loopback udp soak above runs the same plug-in, bridges and fault schedule, and
  // daemon_force_udp_netns_test the namespaces' code (tools/common netns) with the plug-in across
  // the veth; this minute adds nothing those two do not check there, and CI's time is bounded.
  GTEST_SKIP() << "the udp-netns soak runs in the release pass; under ASan the loopback udp soak "
                  "and daemon_force_udp_netns_test hold its code";
#endif
  std::string text;
  int status = 0;
  const auto report = run_soak(
      " --force-via udp-netns --udp-watchdog-periods 100 --kinds "
      "force_device_fault --fault-gap 1",
      text, &status);
  if (status == 77) GTEST_SKIP() << text;
  EXPECT_EQ(status, 0) << text;
  ASSERT_TRUE(report.contains("ok")) << text;
  EXPECT_EQ(report.at("ok"), true) << text;
  EXPECT_EQ(report.at("force_via"), "udp-netns");
  expect_every_bridge_fault(report, text);
  // The run said where it ran: the bridges' namespace and the daemon's, a veth between.
  bool across = false;
  for (const auto& n : report.at("notes")) {
    across = across || n.get<std::string>().find("a veth pair between") != std::string::npos;
  }
  EXPECT_TRUE(across) << text;
  expect_device_bounds(report, 20.0);
  expect_healthy(report, text);
}

// Two hands (hapticd-soak --hands 2, config/hapticd-sim-2hands.ini with force.fault_zeroes =
// own): each fault goes into one hand, chosen from the seed, and the other hand is checked
// unaffected from the injection to the faulted hand's recovery: its hand_state keeps arriving
// (none stale, no more lost than the gap bound), its force_command too, and its force stage's
// ramp never goes down (no hold for the other hand's fault). A short run: the glove silences
// and the force-device faults (the hand-level kinds that latch a fault), a second apart.
constexpr const char* kTwoHandKinds =
    " --hands 2 --kinds glove_stall,glove_unplug,force_device_fault --fault-gap 1";

/// The two-hand figures every two-hand run reports: each fault names its hand, the other hand's
/// record, and both sides' summaries adding up to the faults.
void expect_two_hand_report(const nlohmann::json& report, const std::string& text) {
  EXPECT_EQ(report.at("hands"), 2) << text;
  ASSERT_FALSE(report.at("faults").empty()) << "no fault injected:\n" << text;
  std::uint64_t into = 0, as_other = 0;
  for (const auto& f : report.at("faults")) {
    const auto side = f.at("side").get<std::string>();
    EXPECT_TRUE(side == "left" || side == "right") << f;
    const auto& other = f.at("other_hand");
    EXPECT_EQ(other.at("judged"), true) << f;
    EXPECT_NE(other.at("side"), side) << f;
  }
  for (const char* side : {"right", "left"}) {
    const auto& s = report.at("sides").at(side);
    into += s.at("faults").get<std::uint64_t>();
    as_other += s.at("as_other").get<std::uint64_t>();
  }
  EXPECT_EQ(into, report.at("faults").size()) << text;
  EXPECT_EQ(as_other, report.at("faults").size()) << text;
}

TEST(Soak, TwoHandsAFaultInOneHandLeavesTheOtherHandsStateAndForcesFlowing) {
  std::string text;
  int status = 0;
  const auto report = run_soak(kTwoHandKinds, text, &status, "25s");
  ASSERT_TRUE(report.contains("ok")) << text;
  EXPECT_EQ(status, 0) << text;
  EXPECT_EQ(report.at("ok"), true) << text;
  EXPECT_EQ(report.at("fault_zeroes"), "own");
  expect_two_hand_report(report, text);
  // The faulted hand: judged as the one-hand soak judges it.
  for (const auto& f : report.at("faults")) {
    EXPECT_EQ(f.at("ok"), true) << f;
    EXPECT_EQ(f.at("recovered"), true) << f;
    EXPECT_EQ(f.at("stale_seen"), true) << f;  // a glove silence or a device fault
  }
  // The other hand: its samples flowed through every fault, and its forces were on as some
  // fault came (else the drop check saw nothing) and never dropped.
  std::uint64_t judged = 0;
  for (const auto& f : report.at("faults")) {
    const auto& other = f.at("other_hand");
    EXPECT_EQ(other.at("ok"), true) << f;
    EXPECT_GT(other.at("hand_states").get<double>(), 0) << f;
    EXPECT_GT(other.at("force_commands").get<double>(), 0) << f;
    EXPECT_EQ(other.at("stale_states"), 0) << f;
    if (other.at("forces_on_at_start") == true) ++judged;
  }
  EXPECT_GT(judged, 0U) << "the other hand's forces were never on as a fault came:\n" << text;
  for (const char* side : {"right", "left"}) {
    const auto& s = report.at("sides").at(side);
    EXPECT_EQ(s.at("forces_dropped"), 0) << side << "\n" << text;
    EXPECT_EQ(s.at("stale_during"), 0) << side << "\n" << text;
    EXPECT_EQ(s.at("flow_failures"), 0) << side << "\n" << text;
    EXPECT_GT(report.at("topics")
                  .at(std::string("hapticd/") + side + "/hand_state")
                  .at("received")
                  .get<double>(),
              0);
  }
  const auto& daemon = report.at("daemon");
  EXPECT_EQ(daemon.at("crashed"), false) << text;
  EXPECT_EQ(daemon.at("hangs"), 0) << text;
  EXPECT_EQ(daemon.at("exit_status"), 0);
  EXPECT_EQ(report.at("force").at("over_limit"), 0);
  EXPECT_EQ(report.at("nan_samples"), 0);
}

// The check above can fail: with force.fault_zeroes = both (the daemon's default) a fault in one
// hand holds the other hand's forces at zero, its ramp goes down with no fault episode of its own,
// and the soak must say so and fail. Device faults only: injected while the faulted hand renders
// a force, they latch at once (a glove silence latches 50 ms later, when an overrun streak on a
// loaded machine may have latched first).
TEST(Soak, TwoHandsWithFaultZeroesBothTheOtherHandsForcesDropAndTheSoakFails) {
  std::string text;
  int status = 0;
  const auto report = run_soak(
      " --hands 2 --fault-zeroes both --kinds force_device_fault "
      "--fault-gap 1",
      text, &status, "25s");
  ASSERT_TRUE(report.contains("ok")) << text;
  EXPECT_EQ(status, 1) << text;
  EXPECT_EQ(report.at("ok"), false) << text;
  EXPECT_EQ(report.at("fault_zeroes"), "both");
  expect_two_hand_report(report, text);
  std::uint64_t dropped = 0;
  for (const char* side : {"right", "left"})
    dropped += report.at("sides").at(side).at("forces_dropped").get<std::uint64_t>();
  EXPECT_GT(dropped, 0U) << text;
  bool named = false;
  for (const auto& f : report.at("failures")) {
    const auto s = f.get<std::string>();
    named = named || (s.find("hand was affected") != std::string::npos &&
                      s.find("its forces dropped") != std::string::npos);
  }
  EXPECT_TRUE(named) << "no failure names the other hand's forces dropping:\n" << text;
}

void expect_healthy(const nlohmann::json& report, const std::string& text) {
  const auto& daemon = report.at("daemon");
  EXPECT_EQ(daemon.at("crashed"), false) << text;
  EXPECT_EQ(daemon.at("hangs"), 0) << text;
  EXPECT_EQ(daemon.at("exit_status"), 0);
  EXPECT_LT(daemon.at("stop_s").get<double>(), kStopBoundS);

  // Each fault recovered within the goal.
  for (const auto& f : report.at("faults")) {
    const auto kind = f.at("kind").get<std::string>();
    EXPECT_EQ(f.at("recovered"), true) << f;
    EXPECT_LT(f.at("recovery_s").get<double>(), 1.0) << f;
    EXPECT_EQ(f.at("ok"), true) << f;
    if (kind == "glove_unplug") {
      EXPECT_EQ(f.at("stale_seen"), true) << f;
    }
  }
  // Safety: nothing above the device profiles, no NaN, the force reaches zero when stale.
  const auto& force = report.at("force");
  EXPECT_GT(force.at("samples").get<double>(), 30'000);
  EXPECT_GT(force.at("nonzero").get<double>(), 0) << "no force rendered: the checks proved nothing";
  EXPECT_EQ(force.at("over_limit"), 0);
  EXPECT_LE(force.at("max_wrist_n").get<double>(), force.at("wrist_limit_n").get<double>());
  EXPECT_LE(force.at("max_finger_n").get<double>(), force.at("finger_limit_n").get<double>());
  EXPECT_EQ(report.at("nan_samples"), 0);
  // The diagnostics are numbered: one per window, none out of order (they were all seq 0 once,
  // and every one after the first counted as out of order).
  const auto& diag = report.at("topics").at("hapticd/diagnostics");
  EXPECT_GT(diag.at("received").get<double>(), 10);
  EXPECT_EQ(diag.at("out_of_order"), 0) << diag;
  EXPECT_GT(report.at("loop").at("wakeup_max_us").get<double>(), 0.0);
  const auto& stale = report.at("stale_to_zero");
  EXPECT_GT(stale.at("episodes").get<double>(), 0);
  EXPECT_EQ(stale.at("never_zero"), 0);
  EXPECT_LE(stale.at("max_s").get<double>(), stale.at("goal_s").get<double>());
  const auto& device = report.at("device_faults");
  EXPECT_GT(device.at("injected").get<double>(), 0);
  EXPECT_LE(device.at("to_zero_max_s").get<double>(), stale.at("goal_s").get<double>());
  // The bound the user's fingers feel: zero force within the detection time + 10 ms of the last
  // good glove record (or the device's last good tick), per glove silence and device fault.
  // Timed by the daemon itself (hapticd/fault), every fault with force present has its event.
  const auto& last = report.at("last_record_to_zero");
  EXPECT_GT(last.at("faults").get<double>(), 0)
      << "no glove silence or device fault with force present";
  EXPECT_EQ(last.at("source"), "daemon");
  EXPECT_EQ(last.at("over_bound"), 0);
  EXPECT_EQ(last.at("events_missing"), 0);
  EXPECT_LE(report.at("last_record_to_zero_ms_max").get<double>(),
            last.at("glove_detection_ms").get<double>() + 10.0);
  const auto& events = report.at("daemon_fault_events");
  EXPECT_GE(events.at("events").get<double>(), last.at("faults").get<double>());
  // The episodes nobody injected (an overrun streak on a loaded machine) are reported, not
  // judged here: without real-time scheduling a starved servo misses any bound.
  EXPECT_TRUE(events.contains("over_bound"));
  EXPECT_EQ(events.at("dropped"), 0);
  for (const auto& f : report.at("faults")) {
    if (f.contains("last_record_to_zero_ms")) {
      EXPECT_GT(f.at("daemon_event").get<double>(), 0) << f;
      EXPECT_LE(f.at("last_record_to_zero_ms").get<double>(),
                f.at("last_record_bound_ms").get<double>())
          << f;
    }
  }
  // The soak's own cross-check is reported beside it.
  EXPECT_TRUE(report.contains("dds_last_record_to_zero_ms_max"));

  // The process: no descriptor or thread leak, bounded memory growth.
  const auto& start = report.at("process").at("start");
  const auto& end = report.at("process").at("end");
  ASSERT_EQ(start.at("valid"), true);
  ASSERT_EQ(end.at("valid"), true);
  EXPECT_LE(end.at("fds").get<double>(), start.at("fds").get<double>());
  EXPECT_LE(end.at("threads").get<double>(), start.at("threads").get<double>());
  EXPECT_LT(end.at("rss_kib").get<double>() - start.at("rss_kib").get<double>(), kMaxRssGrowthKib);
}

}  // namespace

/// A command run to its end with its output in `dir` (then removed): how it exited (-1: by a
/// signal), how long it took and what it printed.
struct ShellRun {
  int status = -1;
  double took_s = 0.0;
  std::string text;
};
ShellRun run_in(const std::filesystem::path& dir, const std::string& command) {
  const std::string out = (dir / "out.txt").string();
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system((command + " > " + out + " 2>&1").c_str());
  ShellRun r;
  r.took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.text = read_file(out);
  std::filesystem::remove_all(dir);
  return r;
}

// A soak without the generated demo scene renders no force, so every force check would see zeros
// for the whole run and fail at its end (an hour lost on 2026-12-23): it refuses at start, naming
// the build target.
TEST(Soak, WithoutTheDemoSceneItRefusesAtStartNamingTheBuildTarget) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("hapticd-soak-noscene-" + std::to_string(::getpid()));
  // The daemon through a folder with no generated config/ beside it, and the source config/ (no
  // generated meshes there).
  std::filesystem::create_directories(dir / "bin");
  std::filesystem::create_symlink(std::string(HAPTICD_BIN_DIR) + "/hapticd", dir / "bin/hapticd");
  const auto r =
      run_in(dir, std::string(HAPTICD_BIN_DIR) + "/hapticd-soak --duration 60s" + " --config-dir " +
                      HAPTICD_CONFIG_DIR + " --hapticd " + (dir / "bin/hapticd").string());
  // A set-up error is a failed run (exit 1) whose report says why.
  EXPECT_EQ(r.status, 1) << r.text;
  EXPECT_NE(r.text.find("no generated demo scene"), std::string::npos) << r.text;
  EXPECT_NE(r.text.find("demo-scene"), std::string::npos) << r.text;
  EXPECT_LT(r.took_s, 30.0) << "it ran instead of refusing:\n" << r.text;
}

// Where no network namespace can be made (here: CAP_NET_ADMIN and CAP_SYS_ADMIN dropped from the
// bounding set by util-linux's setpriv), --force-via udp-netns refuses at once with exit 77 and
// the reason, which the namespace soak above takes as its skip.
TEST(Soak, AcrossNamespacesWithoutCapNetAdminItExits77NamingWhy) {
  if (::access("/usr/bin/setpriv", X_OK) != 0) GTEST_SKIP() << "no /usr/bin/setpriv";
  const auto dir =
      std::filesystem::temp_directory_path() / ("hapticd-soak-nocap-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto r = run_in(
      dir, "/usr/bin/setpriv --bounding-set=-net_admin,-sys_admin " + std::string(HAPTICD_BIN_DIR) +
               "/hapticd-soak --duration 60s --force-via udp-netns --config-dir " +
               HAPTICD_CONFIG_DIR + " --hapticd " + HAPTICD_BIN_DIR + "/hapticd");
  EXPECT_EQ(r.status, 77) << r.text;
  EXPECT_NE(r.text.find("--force-via udp-netns: network namespaces unavailable"), std::string::npos)
      << r.text;
  EXPECT_NE(r.text.find("CAP_NET_ADMIN"), std::string::npos) << r.text;
  EXPECT_LT(r.took_s, 30.0) << "it ran instead of refusing:\n" << r.text;
}
