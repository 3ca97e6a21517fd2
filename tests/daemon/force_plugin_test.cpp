// The force-device plug-in loader (daemon/src/force_plugin.cpp) on the `sim` plug-in and on the
// small test plug-ins of tests/daemon/plugins (plain C): refusals at set-up name the key, the
// value and the file; misbehaviour on the servo side is an error status, reported naming the
// plug-in; the daemon's limits apply to whatever goes to the plug-in.
#include "force_plugin.hpp"

#include <dlfcn.h>
#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "daemon_process.hpp"
#include "hapticd/daemon/bag/writer.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/force_control/fault_bounds.hpp"
#include "hapticd/force_control/force_device_abi.h"
#include "hapticd/force_control/settings.hpp"
#include "modules.hpp"
#include "test_files.hpp"
#include "time_scale.hpp"

namespace hapticd::daemon {
namespace {

/// The test plug-in's knobs (tests/daemon/plugins/test_plugin.c, the same layout).
struct TestPluginState {
  int opens, closes, recovers;
  int health;
  int status;
  int pose;
  long call_us;
  double force_n[3];
  double tension_n[5];
  int writes;
  char config[128];
  char config_dir[256];
};

std::string bin_path(const std::string& name) {
  return std::string(HAPTICD_BIN_DIR) + "/hapticd-force-" + name + ".so";
}

/// Keeps the test plug-in loaded for the whole test (so its state outlives the daemon's
/// dlclose) and resets its knobs.
class TestPlugin {
 public:
  TestPlugin() : dl_(dlopen(bin_path("test-good").c_str(), RTLD_NOW | RTLD_LOCAL)) {
    if (dl_ == nullptr) throw std::runtime_error(dlerror());
    auto get = reinterpret_cast<TestPluginState* (*)()>(dlsym(dl_, "test_plugin_state_get"));
    if (get == nullptr) throw std::runtime_error("test_plugin_state_get missing");
    s_ = get();
    *s_ = TestPluginState{};
    s_->health = HAPTICD_FORCE_HEALTH_OK;
    s_->status = HAPTICD_FORCE_OK;
  }
  ~TestPlugin() { dlclose(dl_); }
  TestPlugin(const TestPlugin&) = delete;
  TestPlugin& operator=(const TestPlugin&) = delete;
  TestPluginState& operator*() const { return *s_; }
  TestPluginState* operator->() const { return s_; }

 private:
  void* dl_;
  TestPluginState* s_ = nullptr;
};

DaemonConfig config(const std::string& devices) {
  return parse_config(devices + "[force]\nsettings_file = force_control.ini\n", "plugin_test.ini",
                      HAPTICD_CONFIG_DIR);
}

std::string wrist_plugin(const std::string& plugin, const std::string& extra = "") {
  return "[wrist]\nkind = plugin\nplugin = " + plugin + "\nprofile = devices/cyberforce.ini\n" +
         extra;
}
std::string finger_plugin(const std::string& plugin, const std::string& extra = "") {
  return "[fingers]\nkind = plugin\nplugin = " + plugin + "\nprofile = devices/cybergrasp.ini\n" +
         extra;
}

/// The message build_modules (and check_modules) throws for `cfg`; "" when it builds.
std::string refusal(const DaemonConfig& cfg) {
  try {
    check_modules(cfg);
  } catch (const std::exception& e) {
    const std::string checked = e.what();
    try {
      (void)build_modules(cfg);
    } catch (const std::exception& e2) {
      // --check and the start refuse alike: the same key and value (the start may say open
      // failed where the check said the configuration was refused).
      const std::string started = e2.what();
      const auto key_end = checked.find("': ");
      EXPECT_EQ(checked.substr(0, key_end), started.substr(0, key_end)) << started;
      EXPECT_EQ(checked.substr(checked.rfind(": ")), started.substr(started.rfind(": ")));
      return checked;
    }
    ADD_FAILURE() << "build_modules accepted what check_modules refused: " << checked;
    return checked;
  }
  try {
    (void)build_modules(cfg);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "check_modules passed what build_modules refuses: " << e.what();
    return e.what();
  }
  return {};
}

void expect_has(const std::string& msg, const std::string& part) {
  EXPECT_NE(msg.find(part), std::string::npos) << "'" << part << "' not in: " << msg;
}

TEST(ForcePlugin, TheSimPluginServesBothDevicesThroughTheLoader) {
  const auto cfg =
      config(wrist_plugin("sim", "plugin_config = motion=motions/wrist-explore-demo.ini\n") +
             finger_plugin("sim"));
  EXPECT_EQ(refusal(cfg), "");
  ModuleSet m = build_modules(cfg);
  ASSERT_TRUE(m.wrist && m.fingers && m.force);
  const auto profile =
      drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cyberforce.ini");
  WristSample w;
  ASSERT_EQ(m.wrist->read_pose(w), DeviceStatus::kOk);
  EXPECT_EQ(m.wrist->health(), DeviceHealth::kOk);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(w.pose.translation()[i], profile.workspace_min_m[static_cast<std::size_t>(i)]);
    EXPECT_LE(w.pose.translation()[i], profile.workspace_max_m[static_cast<std::size_t>(i)]);
  }
  EXPECT_GT(w.time_ns, 0u);
  EXPECT_EQ(m.wrist->write_force({1.0, 0.0, 0.0}), DeviceStatus::kOk);
  EXPECT_EQ(m.fingers->write_tensions({1, 1, 1, 1, 1}), DeviceStatus::kOk);
  EXPECT_EQ(m.wrist->take_report(), "");
  m.wrist->close();
  m.fingers->close();
  EXPECT_EQ(m.wrist->read_pose(w), DeviceStatus::kNotActive);
}

// A motion's [motion] hand_stiffness_n_per_m is the simulated user's grip: the same steady push
// moves a hand held at 60 N/m five times as far as one held by the profile's 300 N/m (F/k at
// rest: 33 mm against 6.7 mm for 2 N).
TEST(ForcePlugin, TheSimPluginTakesTheMotionsGrip) {
  const auto displacement = [](const std::string& grip) {
    const std::string motion =
        test::write_tmp("hapticd-force-plugin-test", "still" + std::to_string(grip.size()) + ".ini",
                        "[motion]\n" + grip +
                            "[waypoint.a]\nt_s = 0\nposition_m = 0 0 0.1\n"
                            "[waypoint.b]\nt_s = 1\nposition_m = 0 0 0.1\n");
    ModuleSet m =
        build_modules(config(wrist_plugin("sim", "plugin_config = motion=" + motion + "\n")));
    WristSample w;
    EXPECT_EQ(m.wrist->write_force({2.0, 0.0, 0.0}), DeviceStatus::kOk);
    // The arm (1.5 kg, 8 N s/m) settles within about 1.5 s even on the soft grip.
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (std::chrono::steady_clock::now() < end) {
      EXPECT_EQ(m.wrist->write_force({2.0, 0.0, 0.0}), DeviceStatus::kOk);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    EXPECT_EQ(m.wrist->read_pose(w), DeviceStatus::kOk);
    m.wrist->close();
    return w.pose.translation().x();
  };
  EXPECT_NEAR(displacement("hand_stiffness_n_per_m = 60\n"), 2.0 / 60.0, 0.004);
  EXPECT_NEAR(displacement(""), 2.0 / 300.0, 0.002);
}

// The servo side of the loader and the sim plug-in allocates nothing (the plug-in's operator new
// is the test binary's counting one: libstdc++ is shared).
TEST(ForcePlugin, TheServoCallsAllocateNothing) {
  ModuleSet m = build_modules(
      config(wrist_plugin("sim", "plugin_config = motion=motions/wrist-explore-demo.ini\n") +
             finger_plugin("sim")));
  WristSample w;
  (void)m.wrist->read_pose(w);
  const test::ThreadAllocationScope scope;
  for (int i = 0; i < 200; ++i) {
    (void)m.wrist->read_pose(w);
    (void)m.wrist->write_force({0.1 * (i % 10), 0.0, 0.0});
    (void)m.fingers->write_tensions({0.01 * (i % 10), 0, 0, 0, 0});
  }
  EXPECT_EQ(scope.count(), 0u);
  // A counted allocation, so the count above could have failed.
  const test::ThreadAllocationScope probe;
  (void)m.wrist->take_report();
  auto p = std::make_unique<int>(1);
  EXPECT_GE(probe.count(), 1u);
}

// The soak's device faults (sim_fault) reach the simulator through the plug-in's fault hook: the
// device reports its error, the link recovers it once the fault has passed.
TEST(ForcePlugin, SimFaultGoesThroughThePluginAndRecovers) {
  for (const bool wrist : {true, false}) {
    ModuleSet m = build_modules(config(wrist ? wrist_plugin("sim") : finger_plugin("sim")));
    auto& inject = wrist ? m.wrist_sim_fault : m.fingers_sim_fault;
    ASSERT_TRUE(inject);
    auto tick = [&] {
      WristSample w;
      return wrist ? m.wrist->read_pose(w) : m.fingers->write_tensions({0, 0, 0, 0, 0});
    };
    auto health = [&] { return wrist ? m.wrist->health() : m.fingers->health(); };
    inject(50'000'000);  // 50 ms
    EXPECT_EQ(tick(), DeviceStatus::kError);
    (void)tick();
    EXPECT_EQ(health(), DeviceHealth::kError);
    const std::string report = wrist ? m.wrist->take_report() : m.fingers->take_report();
    expect_has(report, "plug-in 'sim'");
    expect_has(report, "sim_fault");
    const auto deadline = std::chrono::steady_clock::now() + test::scaled(std::chrono::seconds(5));
    while (health() != DeviceHealth::kOk && std::chrono::steady_clock::now() < deadline) {
      (void)tick();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    EXPECT_EQ(health(), DeviceHealth::kOk) << "recovered after the fault";
    EXPECT_EQ(tick(), DeviceStatus::kOk);
  }
}

/// A HandState message's CDR (XCDR1, little-endian, hapticd_msgs.idl's field order) with the
/// given seq, tick time and wrist pose; everything else zero, the joint names "j".
std::vector<std::uint8_t> hand_state_cdr(std::uint64_t seq, std::uint64_t tick_ns,
                                         const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  std::vector<std::uint8_t> b = {0, 1, 0, 0};
  auto put = [&b](const auto& v) {
    const std::size_t a = sizeof(v);
    while ((b.size() - 4) % a != 0)
      b.push_back(0);
    const auto* c = reinterpret_cast<const std::uint8_t*>(&v);
    b.insert(b.end(), c, c + sizeof(v));
  };
  put(seq);
  put(std::uint64_t{0});  // sample_time_ns
  put(tick_ns);
  put(std::uint64_t{0});  // publish_time_ns
  put(std::uint8_t{0});   // stale
  put(std::uint8_t{1});   // calibrated
  put(std::uint8_t{22});  // sensor_count
  for (int i = 0; i < 45; ++i)
    put(0.0);  // sensor, projected angles, projection distance
  put(std::uint32_t{0});
  for (int i = 0; i < 23; ++i) {
    put(std::uint32_t{2});  // "j" and its NUL
    b.push_back('j');
    b.push_back(0);
  }
  for (int i = 0; i < 23 + 7 * 15 + 3 * 5; ++i)
    put(0.0);  // joints, capsules, fingertips
  for (int i = 0; i < 3; ++i)
    put(p[i]);
  put(q.x());
  put(q.y());
  put(q.z());
  put(q.w());
  return b;
}

std::uint64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

// The recorded motion of the bag test below: x moves at 0.1 m/s and the wrist turns about z at
// 1 rad/s over 0.4 s (1 ms ticks), from the workspace's centre.
constexpr double kBagSpan_s = 0.4;
Eigen::Vector3d bag_position(double t) {
  return {0.1 * std::clamp(t, 0.0, kBagSpan_s), 0.05, 0.1};
}
double bag_angle(double t) {
  return 1.0 * std::clamp(t, 0.0, kBagSpan_s);
}

/// A bag of hand states every ms over kBagSpan_s (the recorded clock starts at 7 s).
void write_wrist_bag(const std::filesystem::path& dir) {
  namespace bag = hapticd::daemon::bag;
  bag::BagWriter w(dir, {bag::find_topic("hand_state")}, {});
  for (int k = 0; k <= static_cast<int>(kBagSpan_s * 1000); ++k) {
    const double t = k * 1e-3;
    const std::uint64_t tick = 7'000'000'000ull + 1'000'000ull * static_cast<std::uint64_t>(k);
    const auto cdr = hand_state_cdr(
        static_cast<std::uint64_t>(k + 1), tick, bag_position(t),
        Eigen::Quaterniond(Eigen::AngleAxisd(bag_angle(t), Eigen::Vector3d::UnitZ())));
    ASSERT_TRUE(w.write(0, static_cast<std::int64_t>(tick), cdr)) << w.error();
  }
  w.close();
}

// plugin_config motion=bag:DIR: the simulated CyberForce reports the bag's recorded wrist poses,
// the first at its first read and each later one at its recorded time since (interpolated
// between recorded ticks), then holds the last; writes and the unit's state are the model's.
TEST(ForcePlugin, TheSimPluginServesABagsWristPosesAtTheirRecordedTimes) {
  test::TempDir tmp;
  const auto dir = tmp.path() / "bag";
  write_wrist_bag(dir);
  if (HasFatalFailure()) return;
  const auto cfg = config(wrist_plugin("sim", "plugin_config = motion=bag:" + dir.string() + "\n"));
  EXPECT_EQ(refusal(cfg), "");
  ModuleSet m = build_modules(cfg);
  ASSERT_TRUE(m.wrist);
  // Each read's time since the first read lies between what the clock said around them: the
  // pose must be the recorded one of some time in that interval (x and the angle only grow).
  std::uint64_t first_before = 0, first_after = 0;
  int reads = 0;
  const auto until = monotonic_ns() + 300'000'000ull;
  for (std::uint64_t now = 0; (now = monotonic_ns()) < until; ++reads) {
    WristSample w;
    const std::uint64_t before = monotonic_ns();
    ASSERT_EQ(m.wrist->read_pose(w), DeviceStatus::kOk);
    const std::uint64_t after = monotonic_ns();
    if (reads == 0) {
      first_before = before;
      first_after = after;
    }
    const double lo = static_cast<double>(before > first_after ? before - first_after : 0) * 1e-9;
    const double hi = static_cast<double>(after - first_before) * 1e-9;
    const Eigen::Vector3d p = w.pose.translation();
    EXPECT_GE(p.x(), bag_position(lo).x() - 1e-9) << "read " << reads;
    EXPECT_LE(p.x(), bag_position(hi).x() + 1e-9) << "read " << reads;
    EXPECT_NEAR(p.y(), 0.05, 1e-12);
    EXPECT_NEAR(p.z(), 0.1, 1e-12);
    const Eigen::AngleAxisd a(Eigen::Quaterniond(w.pose.rotation()));
    EXPECT_NEAR(std::abs(a.axis().z() * a.angle()), a.angle(), 1e-6) << "about z";
    EXPECT_GE(a.angle(), bag_angle(lo) - 1e-6) << "read " << reads;
    EXPECT_LE(a.angle(), bag_angle(hi) + 1e-6) << "read " << reads;
    EXPECT_EQ(m.wrist->write_force({2.0, 0.0, 0.0}), DeviceStatus::kOk);  // moves no recorded pose
    std::this_thread::sleep_for(std::chrono::milliseconds(3));
  }
  EXPECT_GT(reads, 10);
  {
    // The servo's side of a replay allocates nothing either.
    const test::ThreadAllocationScope scope;
    for (int i = 0; i < 200; ++i) {
      WristSample w;
      (void)m.wrist->read_pose(w);
    }
    EXPECT_EQ(scope.count(), 0u);
  }
  // After the bag's end: its last pose, held.
  while (monotonic_ns() < first_after + static_cast<std::uint64_t>(kBagSpan_s * 1e9) + 10'000'000)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  for (int i = 0; i < 3; ++i) {
    WristSample w;
    ASSERT_EQ(m.wrist->read_pose(w), DeviceStatus::kOk);
    EXPECT_NEAR(w.pose.translation().x(), bag_position(kBagSpan_s).x(), 1e-12);
    EXPECT_NEAR(Eigen::AngleAxisd(Eigen::Quaterniond(w.pose.rotation())).angle(),
                bag_angle(kBagSpan_s), 1e-9);
  }
  EXPECT_EQ(m.wrist->take_report(), "");
  m.wrist->close();
}

// A bag that cannot be served is refused at set-up (check and start alike), naming the plug-in's
// key, the bag and what is wrong: nothing is served from a partial or foreign bag.
TEST(ForcePlugin, ABagTheSimPluginCannotServeIsRefusedNamingIt) {
  namespace bag = hapticd::daemon::bag;
  test::TempDir tmp;
  auto refused = [&](const std::filesystem::path& dir) {
    return refusal(
        config(wrist_plugin("sim", "plugin_config = motion=bag:" + dir.string() + "\n")));
  };
  const std::string missing = refused(tmp.path() / "none");
  expect_has(missing, "key 'wrist.plugin' = 'sim'");
  expect_has(missing, (tmp.path() / "none").string() + ": not a bag folder (does not exist)");

  const auto no_topic = tmp.path() / "no-hand-state";
  { bag::BagWriter(no_topic, {bag::find_topic("glove_raw")}, {}).close(); }
  expect_has(refused(no_topic), "no /hapticd/hand_state topic");

  const auto empty = tmp.path() / "empty";
  { bag::BagWriter(empty, {bag::find_topic("hand_state")}, {}).close(); }
  expect_has(refused(empty), "holds no /hapticd/hand_state message");

  const auto q = Eigen::Quaterniond::Identity();
  const auto truncated = tmp.path() / "truncated";
  {
    bag::BagWriter w(truncated, {bag::find_topic("hand_state")}, {});
    auto cdr = hand_state_cdr(1, 1000, {0, 0, 0}, q);
    cdr.resize(cdr.size() - 20);
    ASSERT_TRUE(w.write(0, 1000, cdr));
    w.close();
  }
  const std::string t = refused(truncated);
  expect_has(t, "message id 1");
  expect_has(t, "ends inside a field");

  // Bags of hand states whose wrist poses are given.
  auto pose_bag = [&](const std::string& name,
                      const std::vector<std::pair<Eigen::Vector3d, Eigen::Quaterniond>>& poses) {
    const auto dir = tmp.path() / name;
    bag::BagWriter w(dir, {bag::find_topic("hand_state")}, {});
    std::uint64_t seq = 0;
    for (const auto& [p, o] : poses) {
      ++seq;
      EXPECT_TRUE(
          w.write(0, static_cast<std::int64_t>(1000 * seq), hand_state_cdr(seq, 1000 * seq, p, o)));
    }
    w.close();
    return dir;
  };
  const std::string o = refused(pose_bag("outside", {{{0, 0, 0}, q}, {{0, 0, 0.9}, q}}));
  expect_has(o, "hand state seq 2: wrist position z = 0.900000 m is outside");
  expect_has(o, "cyberforce.ini's workspace");
  expect_has(refused(pose_bag("bad-orientation", {{{0, 0, 0}, Eigen::Quaterniond(0, 0, 0, 0)}})),
             "not a finite position and unit quaternion");

  expect_has(refusal(config(wrist_plugin("sim", "plugin_config = motion=bag:\n"))),
             "motion=bag: names no folder");
  write_wrist_bag(tmp.path() / "good");
  if (HasFatalFailure()) return;
  expect_has(refusal(config(finger_plugin(
                 "sim", "plugin_config = motion=bag:" + (tmp.path() / "good").string() + "\n"))),
             "only for a wrist device");
}

// The daemon judges a wrist device error against the bound of where the device is: behind the
// udp plug-in (by name or path) with the bridge's link detection time (20 ms as shipped: the
// 10 ms wrist_stale_input_s plus the 10 ms to zero), in process 10 ms (fault_bounds.hpp).
TEST(ForcePlugin, ABridgedWristsFaultsAreJudgedWithTheLinksDetectionTime) {
  const auto profile =
      drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cyberforce.ini");
  const auto settings = force::load_settings(HAPTICD_CONFIG_DIR "/force_control.ini");
  ForceDeviceConfig w;
  w.kind = ForceDeviceSource::kPlugin;
  force::DeviceFaultTiming t;
  t.link = force::DeviceLink::kUdp;
  t.bridge_period_ns = 1'000'000;
  t.wrist_stale_ns = static_cast<std::uint64_t>(std::llround(settings.wrist_stale_input_s * 1e9));
  for (const char* udp : {"udp", "/usr/lib/x86_64-linux-gnu/hapticd/hapticd-force-udp.so"}) {
    w.plugin = udp;
    EXPECT_EQ(wrist_device_fault_bound_ns(w, profile, settings), force::device_fault_bound_ns(t))
        << udp;
    EXPECT_EQ(wrist_device_fault_bound_ns(w, profile, settings), 20'000'000U) << udp;
  }
  for (const char* in_process : {"sim", "vht", "udp-test"}) {
    w.plugin = in_process;
    EXPECT_EQ(wrist_device_fault_bound_ns(w, profile, settings), force::kFaultToZero_ns)
        << in_process;
  }
  w.kind = ForceDeviceSource::kSim;
  w.plugin = "udp";  // kind sim is the sim plug-in whatever `plugin` says
  EXPECT_EQ(wrist_device_fault_bound_ns(w, profile, settings), force::kFaultToZero_ns);
}

TEST(ForcePlugin, AMissingPluginIsRefusedNamingIt) {
  const std::string msg = refusal(config(wrist_plugin("/nonexistent/hapticd-force-x.so")));
  expect_has(msg, "plugin_test.ini: key 'wrist.plugin' = '/nonexistent/hapticd-force-x.so'");
  expect_has(msg, "cannot load");
  const std::string bare = refusal(config(finger_plugin("nosuch")));
  expect_has(bare, "key 'fingers.plugin' = 'nosuch'");
  expect_has(bare, "no hapticd-force-nosuch.so");
}

TEST(ForcePlugin, AWrongAbiVersionIsRefused) {
  const std::string msg = refusal(config(wrist_plugin("test-wrong-version")));
  expect_has(msg, "key 'wrist.plugin' = 'test-wrong-version'");
  expect_has(msg, "built for force-device ABI version 99, this hapticd speaks version 1");
  expect_has(refusal(config(wrist_plugin("test-refuses"))),
             "does not serve force-device ABI version 1");
}

TEST(ForcePlugin, ASharedObjectThatIsNoPluginIsRefused) {
  expect_has(refusal(config(wrist_plugin("test-no-entry"))),
             "exports no hapticd_force_plugin(): not a hapticd force-device plug-in");
  expect_has(refusal(config(wrist_plugin("test-null-write"))),
             "the call write_wrist is NULL (a wrist device needs it)");
  expect_has(refusal(config(finger_plugin("test-null-write"))),
             "the call write_fingers is NULL (a fingers device needs it)");
}

TEST(ForcePlugin, ThePluginChecksItsConfigAndTheProfileKindIsTheDaemons) {
  const TestPlugin tp;
  const std::string msg = refusal(config(wrist_plugin("test-good", "plugin_config = bad\n")));
  expect_has(msg, "plugin_config 'bad' refused: the test plug-in refuses 'bad'");
  const std::string sim_msg =
      refusal(config(wrist_plugin("sim", "plugin_config = motion=motions/none-such.ini\n")));
  expect_has(sim_msg, "key 'wrist.plugin' = 'sim'");
  expect_has(sim_msg, "none-such.ini");
  const std::string kind = refusal(
      config("[wrist]\nkind = plugin\nplugin = test-good\nprofile = devices/cybergrasp.ini\n"));
  expect_has(kind, "key 'wrist.profile'");
  expect_has(kind, "cybergrasp.ini: not a wrist device profile");
  EXPECT_EQ(tp->opens, 0) << "nothing opened for a refused configuration";
}

TEST(ForcePlugin, TheConfigStringAndFolderReachThePlugin) {
  const TestPlugin tp;
  ModuleSet m =
      build_modules(config(wrist_plugin("test-good", "plugin_config = host=10.0.0.2 port=7\n")));
  EXPECT_EQ(tp->opens, 1);
  EXPECT_STREQ(tp->config, "host=10.0.0.2 port=7");
  EXPECT_STREQ(tp->config_dir, HAPTICD_CONFIG_DIR);
  m.wrist->close();
  EXPECT_EQ(tp->closes, 1);
  m.wrist->close();
  EXPECT_EQ(tp->closes, 1) << "closed once";
}

// Safety stays with the daemon: what reaches the plug-in is finite and inside the profile.
TEST(ForcePlugin, TheDaemonsLimitsApplyBeforeThePlugin) {
  const TestPlugin tp;
  ModuleSet m = build_modules(config(wrist_plugin("test-good") + finger_plugin("test-good")));
  const auto wp = drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cyberforce.ini");
  const auto fp = drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cybergrasp.ini");
  EXPECT_EQ(m.wrist->write_force({1000.0, 0.0, 0.0}), DeviceStatus::kOk);
  const Eigen::Vector3d got(tp->force_n[0], tp->force_n[1], tp->force_n[2]);
  EXPECT_NEAR(got.norm(), wp.max_force_n, 1e-9);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(m.wrist->write_force({nan, 1.0, 1.0}), DeviceStatus::kError);
  EXPECT_EQ(tp->force_n[0], 0.0);
  EXPECT_EQ(tp->force_n[1], 0.0);
  EXPECT_EQ(tp->force_n[2], 0.0);
  EXPECT_EQ(m.fingers->write_tensions({-3.0, 1000.0, 1.0, 2.0, 0.5}), DeviceStatus::kOk);
  EXPECT_EQ(tp->tension_n[0], 0.0);
  EXPECT_EQ(tp->tension_n[1], fp.max_force_n);
  EXPECT_EQ(tp->tension_n[2], 1.0);
  EXPECT_EQ(m.fingers->write_tensions({1.0, 1.0, nan, 1.0, 1.0}), DeviceStatus::kError);
  for (double t : tp->tension_n)
    EXPECT_EQ(t, 0.0);
}

TEST(ForcePlugin, ABadPoseIsAnErrorReportedNamingThePlugin) {
  const TestPlugin tp;
  ModuleSet m = build_modules(config(wrist_plugin("test-good")));
  WristSample w;
  ASSERT_EQ(m.wrist->read_pose(w), DeviceStatus::kOk);
  EXPECT_NEAR(w.pose.translation().x(), 0.1, 1e-12);
  const struct {
    int pose;
    const char* text;
  } cases[] = {{1, "non-finite pose"},
               {2, "sample time 0 or in the future"},
               {3, "orientation not a unit quaternion"}};
  for (const auto& c : cases) {
    tp->pose = c.pose;
    EXPECT_EQ(m.wrist->read_pose(w), DeviceStatus::kError) << c.text;
    const std::string r = m.wrist->take_report();
    expect_has(r, "wrist plug-in 'test' (" + bin_path("test-good") + ")");
    expect_has(r, std::string("1 x ") + c.text);
  }
  tp->pose = 0;
  EXPECT_EQ(m.wrist->read_pose(w), DeviceStatus::kOk);
  EXPECT_EQ(m.wrist->take_report(), "") << "reported once";
}

TEST(ForcePlugin, AReturnCodeOutsideTheAbiIsAnError) {
  const TestPlugin tp;
  ModuleSet m = build_modules(config(finger_plugin("test-good")));
  tp->status = 7;
  EXPECT_EQ(m.fingers->write_tensions({1, 1, 1, 1, 1}), DeviceStatus::kError);
  expect_has(m.fingers->take_report(), "return values outside the ABI's codes");
}

TEST(ForcePlugin, AnUnhealthyUnitIsRecoveredAndItsReasonReported) {
  const TestPlugin tp;
  ModuleSet m = build_modules(config(wrist_plugin("test-good")));
  tp->health = HAPTICD_FORCE_HEALTH_ERROR;
  WristSample w;
  (void)m.wrist->read_pose(w);
  EXPECT_EQ(m.wrist->health(), DeviceHealth::kError);
  EXPECT_EQ(tp->recovers, 1);
  expect_has(m.wrist->take_report(), "in error: test e-stop");
  tp->health = HAPTICD_FORCE_HEALTH_OK;
  (void)m.wrist->read_pose(w);
  EXPECT_EQ(m.wrist->health(), DeviceHealth::kOk);
}

// A call that overruns its budget: the third in a row is an error and the device's health says
// error, until a call is in time again.
TEST(ForcePlugin, OverrunningCallsFaultTheDevice) {
  const TestPlugin tp;
  ModuleSet m = build_modules(config(wrist_plugin("test-good", "plugin_call_budget_us = 100\n")));
  tp->call_us = 2000;  // 2 ms: far over 100 us on any machine
  EXPECT_EQ(m.wrist->write_force({0, 0, 0}), DeviceStatus::kOk);
  EXPECT_EQ(m.wrist->write_force({0, 0, 0}), DeviceStatus::kOk);
  EXPECT_EQ(m.wrist->write_force({0, 0, 0}), DeviceStatus::kError);
  EXPECT_EQ(m.wrist->health(), DeviceHealth::kError);
  WristSample w;
  EXPECT_EQ(m.wrist->read_pose(w), DeviceStatus::kError);
  const std::string r = m.wrist->take_report();
  expect_has(r, "2 x calls overran the call budget");
  expect_has(r, "budget 100 us");
  tp->call_us = 0;
  // In time again (a loaded machine may still preempt one call: a few tries).
  DeviceStatus st = DeviceStatus::kError;
  for (int i = 0; i < 50 && st != DeviceStatus::kOk; ++i)
    st = m.wrist->read_pose(w);
  EXPECT_EQ(st, DeviceStatus::kOk);
}

}  // namespace
}  // namespace hapticd::daemon
