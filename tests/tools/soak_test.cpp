// Runs tools/hapticd-soak for 60 s against the built daemon and asserts on its JSON report: no
// crash or hang, every fault kind injected and recovered from within the goal, no force above
// the device profiles, no NaN, no leak of file descriptors or threads, bounded memory growth.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The text of the JSON object value of `key` (first occurrence) in `json`, braces included.
std::string object(const std::string& json, const std::string& key) {
  const auto k = json.find("\"" + key + "\":{");
  if (k == std::string::npos) return {};
  const auto b = json.find('{', k);
  int depth = 0;
  for (auto i = b; i < json.size(); ++i) {
    if (json[i] == '{') ++depth;
    if (json[i] == '}' && --depth == 0) return json.substr(b, i - b + 1);
  }
  return {};
}

/// The scalar value of `key` (first occurrence) in `json` as text ("true", "12", "null").
std::string scalar(const std::string& json, const std::string& key) {
  const auto k = json.find("\"" + key + "\":");
  if (k == std::string::npos) return {};
  const auto b = k + key.size() + 3;
  const auto e = json.find_first_of(",}]", b);
  return json.substr(b, e - b);
}

double number(const std::string& json, const std::string& key) {
  const std::string v = scalar(json, key);
  EXPECT_FALSE(v.empty() || v == "null") << "no number for " << key;
  return v.empty() || v == "null" ? -1.0 : std::strtod(v.c_str(), nullptr);
}

// Under ThreadSanitizer every thread of the daemon and of the soak's own reader runs 5-15x slower
// and TSan's own shadow memory and history grow with the run: the soak's best-effort reader misses
// more hand states than the 5 % it allows a release build, ticks overrun, so the 10 ms fault ramp
// can end a tick late, and resident memory grows by tens of MiB that are TSan's. Those bounds
// measure speed and memory, which TSan does not test; the release and ASan runs hold them. Every
// check of behaviour stays.
// Under AddressSanitizer the daemon's exit includes LeakSanitizer's scan of its whole heap, which
// the SIGTERM-to-exit bound would otherwise charge to the daemon (1.2 s seen at load 5).
#if defined(__SANITIZE_THREAD__)
constexpr const char* kGapBound =
    " --max-gap-fraction 0.3 --stale-goal-ms 20 --max-rss-growth-mib 256 --stop-goal-ms 3000";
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

TEST(Soak, SixtySecondsOfFaultsLeaveTheDaemonHealthy) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("hapticd-soak-test-" + std::to_string(::getpid())))
          .string();
  std::filesystem::create_directories(dir);
  const std::string json_path = dir + "/report.json";
  const std::string cmd = std::string(HAPTICD_BIN_DIR) + "/hapticd-soak --duration 60s --seed 7" +
                          kGapBound + " --config-dir " + HAPTICD_CONFIG_DIR + " --hapticd " +
                          HAPTICD_BIN_DIR + "/hapticd --json-file " + json_path + " > " + dir +
                          "/report.txt 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string text = read_all(dir + "/report.txt");
  const std::string json = read_all(json_path);
  std::filesystem::remove_all(dir);
  ASSERT_FALSE(json.empty()) << "no JSON report; output:\n" << text;
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << text;
  EXPECT_EQ(scalar(json, "ok"), "true") << text;

  const std::string daemon = object(json, "daemon");
  EXPECT_EQ(scalar(daemon, "crashed"), "false");
  EXPECT_EQ(number(daemon, "hangs"), 0);
  EXPECT_EQ(number(daemon, "exit_status"), 0);
  EXPECT_LT(number(daemon, "stop_s"), kStopBoundS);

  // Every fault kind ran at least once and each one recovered within the goal.
  std::set<std::string> kinds;
  for (std::size_t p = json.find("{\"kind\":"); p != std::string::npos;
       p = json.find("{\"kind\":", p + 1)) {
    const auto f = json.substr(p, json.find('}', p) - p + 1);
    const std::string kind = scalar(f, "kind");
    kinds.insert(kind);
    EXPECT_EQ(scalar(f, "recovered"), "true") << f;
    EXPECT_LT(number(f, "recovery_s"), 1.0) << f;
    EXPECT_EQ(scalar(f, "ok"), "true") << f;
    if (kind == "\"glove_unplug\"") {
      EXPECT_EQ(scalar(f, "stale_seen"), "true") << f;
    }
  }
  for (const char* k : {"glove_unplug", "glove_garbage", "glove_dropped_bytes", "glove_stall",
                        "subscriber_burst", "sighup_corrupt_calibration", "calibration_replaced",
                        "slow_subscriber", "force_device_fault"}) {
    EXPECT_EQ(kinds.count("\"" + std::string(k) + "\""), 1U) << k << " never injected\n" << text;
  }

  // Safety: nothing above the device profiles, no NaN, the force reaches zero when stale.
  const std::string force = object(json, "force");
  EXPECT_GT(number(force, "samples"), 30'000);
  EXPECT_GT(number(force, "nonzero"), 0) << "no force rendered: the force checks proved nothing";
  EXPECT_EQ(number(force, "over_limit"), 0);
  EXPECT_LE(number(force, "max_wrist_n"), number(force, "wrist_limit_n"));
  EXPECT_LE(number(force, "max_finger_n"), number(force, "finger_limit_n"));
  EXPECT_EQ(number(json, "nan_samples"), 0);
  const std::string stale = object(json, "stale_to_zero");
  EXPECT_GT(number(stale, "episodes"), 0);
  EXPECT_EQ(number(stale, "never_zero"), 0);
  EXPECT_LE(number(stale, "max_s"), number(stale, "goal_s"));
  const std::string device = object(json, "device_faults");
  EXPECT_GT(number(device, "injected"), 0);
  EXPECT_LE(number(device, "to_zero_max_s"), number(stale, "goal_s"));
  // The bound the user's fingers feel: zero force within the detection time + 10 ms of the last
  // good glove record (or the device's last good tick), per glove silence and device fault.
  const std::string last = object(json, "last_record_to_zero");
  EXPECT_GT(number(last, "faults"), 0) << "no glove silence or device fault with force present";
  EXPECT_EQ(number(last, "over_bound"), 0);
  EXPECT_LE(number(json, "last_record_to_zero_ms_max"), number(last, "glove_detection_ms") + 10.0);

  // The process: no descriptor or thread leak, bounded memory growth.
  const std::string start = object(object(json, "process"), "start");
  const std::string end = object(object(json, "process"), "end");
  ASSERT_EQ(scalar(start, "valid"), "true");
  ASSERT_EQ(scalar(end, "valid"), "true");
  EXPECT_LE(number(end, "fds"), number(start, "fds"));
  EXPECT_LE(number(end, "threads"), number(start, "threads"));
  EXPECT_LT(number(end, "rss_kib") - number(start, "rss_kib"), kMaxRssGrowthKib);
}

}  // namespace
