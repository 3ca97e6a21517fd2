// hapticd on config/hapticd-sim.ini with the demo scene, checked over DDS (loopback, its own
// domain): the simulated wrist's scripted motion (wrist.sim_motion) brings the fingertips onto
// the scene, so with forces enabled over DDS there are contacts and forces within the device
// limits; a scene loaded live replaces the old one (forces re-arm and ramp back in) and a bad
// one (bad key, or a mesh that hangs assimp: killed at touch.mesh_import_timeout_s) is refused
// with the old one kept, and SIGTERM during such an import stops the daemon at once; a
// simulated force-device fault zeroes the force and the daemon recovers. Bounded waits everywhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "eventually_in_file.hpp"
#include "force_samples.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "sim_glove_fixture.hpp"
#include "test_domain.hpp"
#include "time_scale.hpp"
#include "udp_support.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = daemon::dds;

constexpr std::uint64_t kSeed = 11;
// A domain of this test process's own: ctest runs these three tests in parallel, and on a shared
// domain one test reads another's daemon (forces it did not enable, contacts of another scene).
const std::uint32_t kDomain = daemon::dds::test::test_domain_id();
constexpr std::uint64_t kMsNs = 1'000'000;

const std::string kBuildScene = HAPTICD_BIN_DIR "/../config/scenes/demo.ini";
constexpr const char* kHangPly = HAPTICD_SOURCE_DIR "/tests/collision/data/assimp-ply-hang.ply";

/// The children of process `pid` (all its threads), as "pid pid ..."; "" when it has none.
std::string child_processes(pid_t pid) {
  std::string out;
  std::error_code ec;
  for (const auto& t :
       std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream in(t.path() / "children");
    std::string c;
    while (in >> c)
      out += (out.empty() ? "" : " ") + c;
  }
  return out;
}

class DaemonForces : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kBuildScene)) GTEST_SKIP() << "no demo scene (target demo-scene)";
    wrist_ = drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cyberforce.ini");
    fingers_ = drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cybergrasp.ini");
    // The simulated user curls and opens the fingers while the wrist explores.
    glove_ = std::make_unique<SimGloveForDaemon>(dir_.path(), kSeed);

    dds::ParticipantConfig pc;
    pc.domain_id = kDomain;
    pc.config = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";
    participant_ = std::make_unique<dds::Participant>(pc);
    hand_topic_.emplace(dds::make_topic<dds::HandStateMsg>(*participant_, dds::kHandStateTopic));
    force_topic_.emplace(
        dds::make_topic<dds::ForceCommandMsg>(*participant_, dds::kForceCommandTopic));
    contacts_topic_.emplace(dds::make_topic<dds::ContactsMsg>(*participant_, dds::kContactsTopic));
    status_topic_.emplace(dds::make_topic<dds::DaemonStatusMsg>(*participant_, dds::kStatusTopic));
    hand_reader_.emplace(*participant_, *hand_topic_, dds::qos_for_topic(dds::kHandStateTopic));
    force_reader_.emplace(*participant_, *force_topic_,
                          dds::qos_for_topic(dds::kForceCommandTopic));
    contacts_reader_.emplace(*participant_, *contacts_topic_,
                             dds::qos_for_topic(dds::kContactsTopic));
    status_reader_.emplace(*participant_, *status_topic_, dds::qos_for_topic(dds::kStatusTopic));
    client_ = std::make_unique<dds::CommandClient>(*participant_);
  }

  void start_daemon(bool forces_on_start, std::vector<std::string> env = {}) {
    std::vector<std::string> args{
        "--config", HAPTICD_CONFIG_DIR "/hapticd-sim.ini", "--set", "glove.device=" + glove_->link,
        "--set", "glove.calibration_file=" + glove_->calibration, "--set",
        "touch.scene=" + kBuildScene, "--set", "dds.domain_id=" + std::to_string(kDomain),
        // Short, so that the hanging mesh below is refused quickly; still long enough for the
        // demo sculpture (1.9 MB PLY) under a sanitizer (TSan took over 3 s).
        "--set", "touch.mesh_import_timeout_s=" + std::to_string(import_timeout_s_)};
    if (forces_on_start) {
      args.emplace_back("--set");
      args.emplace_back("force.enable_on_start=true");
    }
    args.insert(args.end(), extra_args_.begin(), extra_args_.end());
    daemon_ = std::make_unique<ChildProcess>(HAPTICD_BIN_DIR "/hapticd", args, std::move(env),
                                             err_path());
  }

  std::string err_path() const { return (dir_.path() / "hapticd.err").string(); }

  /// A scene whose one mesh hangs assimp (the fuzzer's PLY): only the import timeout ends it.
  std::string write_hang_scene() {
    return dir_.write("hang.ini",
                      "[scene]\nname = hang\n[object.x]\nmesh = " + std::string(kHangPly) +
                          "\nunits = m\nstiffness_n_per_m = 500\n");
  }

  /// Takes every new sample of the four topics into the vectors below, for `d` (longer under a
  /// sanitizer: time_scale.hpp), returning early once `until` (checked after each batch) is true.
  /// Returns `until`'s last value.
  template <typename Until>
  bool collect(std::chrono::milliseconds d, Until until) {
    const auto end = std::chrono::steady_clock::now() + scaled(d);
    while (std::chrono::steady_clock::now() < end) {
      (void)force_reader_->wait(5ms);
      force_reader_->take(
          [&](const dds::ForceCommandMsg& m, const dds_sample_info_t&) { forces_.push_back(m); });
      contacts_reader_->take(
          [&](const dds::ContactsMsg& m, const dds_sample_info_t&) { contacts_.push_back(m); });
      hand_reader_->take(
          [&](const dds::HandStateMsg& m, const dds_sample_info_t&) { hands_.push_back(m); });
      status_reader_->take([&](const dds::DaemonStatusMsg& m, const dds_sample_info_t&) {
        last_scene_ = m.scene_file != nullptr ? m.scene_file : "";
        last_announcement_ = m.announcement != nullptr ? m.announcement : "";
      });
      if (until()) return true;
    }
    return until();
  }

  bool forces_seen() const {
    for (const auto& f : forces_) {
      if (any_force(f)) return true;
    }
    return false;
  }

  /// start_daemon with the forces on at start, then collects until the first non-zero force (the
  /// wrist on the sculpture, within 45 s): false if none came.
  [[nodiscard]] bool start_touching(std::vector<std::string> env = {}) {
    start_daemon(true, std::move(env));
    return collect(45s, [&] { return forces_seen(); });
  }

  /// Collects until hapticd/status announces `what` (within 3 s): false if it did not.
  [[nodiscard]] bool announced(const std::string& what) {
    return collect(3s, [&] { return last_announcement_ == what; });
  }

  /// Every force sample so far is finite and within the device profiles.
  void expect_within_limits() const {
    for (const auto& f : forces_) {
      ASSERT_TRUE(std::isfinite(norm3(f)));
      EXPECT_LE(norm3(f), wrist_.max_force_n + 1e-9);
      for (double t : f.finger_tension_n) {
        ASSERT_TRUE(std::isfinite(t));
        EXPECT_GE(t, 0.0);
        EXPECT_LE(t, fingers_.max_force_n + 1e-9);
      }
    }
  }

  dds::CommandReply call(const std::string& cmd, const std::string& arg) {
    const auto r = client_->call(cmd, arg, 20s);
    if (!r) return dds::CommandReply{false, dds::CommandCode::kFailed, "no reply"};
    return *r;
  }

  /// The daemon's `status` reply, parsed.
  nlohmann::json status() {
    const auto r = call(std::string(dds::kCmdStatus), "");
    EXPECT_TRUE(r.ok) << r.message;
    return nlohmann::json::parse(r.message, nullptr, false);
  }

  double import_timeout_s_ = 3 * kTimeScale;
  std::vector<std::string> extra_args_;  ///< more of hapticd's arguments (--set ...)
  TempDir dir_;
  drivers::ForceDeviceProfile wrist_, fingers_;
  std::unique_ptr<SimGloveForDaemon> glove_;
  std::unique_ptr<dds::Participant> participant_;
  std::optional<dds::Topic> hand_topic_, force_topic_, contacts_topic_, status_topic_;
  std::optional<dds::Reader<dds::HandStateMsg>> hand_reader_;
  std::optional<dds::Reader<dds::ForceCommandMsg>> force_reader_;
  std::optional<dds::Reader<dds::ContactsMsg>> contacts_reader_;
  std::optional<dds::Reader<dds::DaemonStatusMsg>> status_reader_;
  std::unique_ptr<dds::CommandClient> client_;
  std::unique_ptr<ChildProcess> daemon_;
  std::vector<dds::ForceCommandMsg> forces_;
  std::vector<dds::ContactsMsg> contacts_;
  std::vector<dds::HandStateMsg> hands_;
  std::string last_scene_;
  std::string last_announcement_;
};

TEST_F(DaemonForces, SimWristBringsContactsAndForcesWithinTheDeviceLimits) {
  start_daemon(false);
  // Forces off: the wrist reaches the sculpture (about 5 s into its motion) with zero force.
  ASSERT_TRUE(collect(12s, [&] {
    for (const auto& c : contacts_) {
      for (const auto& f : c.fingers) {
        if (f.in_contact) return true;
      }
    }
    return false;
  })) << read_file(err_path());
  EXPECT_FALSE(forces_seen()) << "force while disabled";
  // Enabled over DDS: they arm once no finger is inside an object, then render the contacts.
  const auto r = call(std::string(dds::kCmdEnableForces), "");
  ASSERT_TRUE(r.ok) << r.message;
  bool wrist = false, finger = false;
  std::size_t seen = 0;
  (void)collect(45s, [&] {
    for (; seen < forces_.size(); ++seen) {
      wrist |= norm3(forces_[seen]) > 0.05;
      finger |= max_tension(forces_[seen]) > 0.05;
    }
    return wrist && finger;
  });
  EXPECT_TRUE(wrist) << "no wrist force";
  EXPECT_TRUE(finger) << "no finger tension";
  expect_within_limits();
  for (const auto& h : hands_)
    ASSERT_TRUE(std::isfinite(h.wrist_pose.position_m.y));
}

/// systemd's NOTIFY_SOCKET for the daemon, read on a thread of its own (an unread datagram queue
/// fills after a few messages and would block the daemon's sd_notify): counts watchdog pings.
class WatchdogCounter {
 public:
  explicit WatchdogCounter(const std::string& path)
      : socket_(path), reader_([this] {
          while (!stop_.load()) {
            (void)socket_.wait_for("(none)", std::chrono::milliseconds(50));
            std::size_t n = 0;
            for (const auto& m : socket_.messages())
              n += m.find("WATCHDOG=1") != std::string::npos ? 1 : 0;
            pings_.store(n);
          }
        }) {}
  WatchdogCounter(const WatchdogCounter&) = delete;
  WatchdogCounter& operator=(const WatchdogCounter&) = delete;
  ~WatchdogCounter() {
    stop_.store(true);
    reader_.join();
  }
  [[nodiscard]] std::size_t pings() const { return pings_.load(); }

 private:
  NotifySocket socket_;
  std::atomic<bool> stop_{false};
  std::atomic<std::size_t> pings_{0};
  std::thread reader_;
};

TEST_F(DaemonForces, LoadSceneSwapsLiveRampsBackInAndABadSceneKeepsTheOld) {
  // Under a systemd watchdog of 1 s (pings every 0.5 s while the servo loop ticks).
  WatchdogCounter watchdog((dir_.path() / "notify").string());
  ASSERT_TRUE(start_touching(
      {"NOTIFY_SOCKET=" + (dir_.path() / "notify").string(), "WATCHDOG_USEC=1000000"}))
      << read_file(err_path());
  ASSERT_EQ(last_scene_, std::filesystem::path(kBuildScene).lexically_normal().string());

  // A bad scene: refused, naming the file; the demo scene stays and keeps rendering.
  const std::string bad = dir_.write("bad.ini",
                                     "[scene]\nname = bad\n[object.x]\nmesh = m.ply\n"
                                     "units = furlongs\nstiffness_n_per_m = 500\n");
  auto r = call(std::string(dds::kCmdLoadScene), bad);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("scene in force stays"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("bad.ini"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("units"), std::string::npos) << r.message;
  r = call(std::string(dds::kCmdLoadScene), (dir_.path() / "missing.ini").string());
  EXPECT_FALSE(r.ok);
  // A mesh that hangs assimp (the fuzzer's PLY): the importer is killed at the configured 3 s (x
  // the sanitizer's slowdown),
  // the command is refused naming the mesh, and no importer is left behind.
  const std::string hang = write_hang_scene();
  const std::size_t pings_before = watchdog.pings();
  const auto t_hang = std::chrono::steady_clock::now();
  r = call(std::string(dds::kCmdLoadScene), hang);
  const double hang_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_hang).count();
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("scene in force stays"), std::string::npos) << r.message;
  const double timeout_s = 3.0 * kTimeScale;  // as configured in start_daemon
  EXPECT_NE(r.message.find("assimp-ply-hang.ply: mesh import timed out after " +
                           std::to_string(3 * kTimeScale) + " s"),
            std::string::npos)
      << r.message;
  EXPECT_GE(hang_s, timeout_s);
  EXPECT_LT(hang_s, 2.0 * timeout_s);
  EXPECT_EQ(child_processes(daemon_->pid()), "") << "the importer outlived load_scene";
  // The control thread kept feeding the watchdog while it waited for the importer (systemd's
  // WatchdogSec=2s would otherwise kill the daemon during a 20 s import).
  EXPECT_GE(watchdog.pings() - pings_before, 4u);
  forces_.clear();
  ASSERT_TRUE(collect(3s, [&] { return !forces_.empty() && forces_.back().enabled; }));
  EXPECT_EQ(last_scene_, std::filesystem::path(kBuildScene).lexically_normal().string());

  // A good one: the shell alone, where the demo scene has it.
  const std::string meshes = std::filesystem::path(kBuildScene).parent_path() / "meshes";
  const std::string shell_only =
      dir_.write("shell-only.ini", "[scene]\nname = shell-only\n[object.shell]\nmesh = " + meshes +
                                       "/demo-shell.ply\nunits = mm\nposition_m = 0.3 0.45 0.05\n"
                                       "stiffness_n_per_m = 400\ndamping_ns_per_m = 0.3\n");
  forces_.clear();
  contacts_.clear();
  const std::uint64_t t_swap = drivers::monotonic_ns();
  r = call(std::string(dds::kCmdLoadScene), shell_only);
  ASSERT_TRUE(r.ok) << r.message << read_file(err_path());
  ASSERT_TRUE(collect(3s, [&] { return last_scene_ == shell_only; })) << last_scene_;
  // The forces re-arm and then ramp back in: after the swap the enable ramp starts again from 0
  // (0.5 s to full). The zero-output arming itself may last only ~10 ticks, which a best-effort
  // keep-last-1 reader on a loaded machine can miss; the first half of the ramp it cannot.
  (void)collect(2s, [] { return false; });
  // Not checked under TSan, where the ramp (counted in ticks) and the wrist's scripted motion
  // (wall clock) drift apart: in the TSan runs of 2026-12-15 the reader once saw no re-arming
  // sample, and once the first force after the re-arm came when the ramp had already ended (no
  // contact during it). The swap itself, the race TSan is here for, is exercised all the same;
  // release and ASan check the ramp.
#if !defined(__SANITIZE_THREAD__)
  bool armed = false, ramped = false;
  for (const auto& f : forces_) {
    if (f.tick_time_ns < t_swap) continue;
    if (!armed) {
      armed = f.enabled && f.ramp < 0.5;
    } else if (!ramped && any_force(f)) {
      EXPECT_LT(f.ramp, 1.0) << "full force at once after the swap";
      ramped = true;
    }
  }
  EXPECT_TRUE(armed) << "the enable ramp did not restart after the swap";
#endif
  // Contacts now come from the shell (object 0 of the new scene, x 0.2..0.4), never from where
  // the sculpture was: the wrist reaches the shell about 25 s into its 35 s loop.
  ASSERT_TRUE(collect(45s, [&] {
    for (const auto& c : contacts_) {
      for (const auto& f : c.fingers) {
        if (f.in_contact && c.tick_time_ns > t_swap + 100 * kMsNs) return true;
      }
    }
    return false;
  })) << read_file(err_path());
  for (const auto& c : contacts_) {
    if (c.tick_time_ns < t_swap + 100 * kMsNs) continue;  // the swap's own tick may be before
    for (const auto& f : c.fingers) {
      if (!f.in_contact) continue;
      EXPECT_EQ(f.object_index, 0);
      EXPECT_GT(f.point_m.x, 0.15) << "contact where the sculpture was";
    }
  }
  expect_within_limits();
}

// Levels of detail and scale switched while the simulated user explores the demo scene with the
// forces on: each switch is answered, announced on hapticd/status, shown in the status reply, and
// the forces stay on (no re-arm) and within the device limits; bad levels and factors are refused.
TEST_F(DaemonForces, DetailAndScaleSwitchWhileTouchingAreAnnouncedAndKeepTheForcesOn) {
  ASSERT_TRUE(start_touching()) << read_file(err_path());
  auto j = status();
  ASSERT_TRUE(j.contains("detail")) << j.dump();
  EXPECT_EQ(j["detail"]["sculpture"]["levels"], 3);
  EXPECT_EQ(j["detail"]["shell"]["levels"], 1);
  EXPECT_EQ(j["scale"], 1.0);

  auto r = call(std::string(dds::kCmdSetDetail), "2");
  ASSERT_TRUE(r.ok) << r.message << read_file(err_path());
  EXPECT_EQ(r.message, "level of detail 2 (coarser) for every object, 1 at their coarsest");
  ASSERT_TRUE(announced(r.message)) << last_announcement_;
  j = status();
  EXPECT_EQ(j["detail"]["sculpture"]["level"], 2);
  EXPECT_EQ(j["detail"]["shell"]["level"], 0);
  EXPECT_EQ(j["announcement"], r.message);

  r = call(std::string(dds::kCmdSetDetail), "3 sculpture");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("object 'sculpture' has levels 0..2, not 3"), std::string::npos)
      << r.message;
  r = call(std::string(dds::kCmdSetDetail), "1 statue");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("no object 'statue'"), std::string::npos) << r.message;
  r = call(std::string(dds::kCmdSetScale), "20");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("out of range [0.1, 10]"), std::string::npos) << r.message;

  forces_.clear();
  r = call(std::string(dds::kCmdSetScale), "2");
  ASSERT_TRUE(r.ok) << r.message << read_file(err_path());
  EXPECT_EQ(r.message.rfind("scene scaled to 2.00 times around ", 0), 0u) << r.message;
  ASSERT_TRUE(announced(r.message)) << last_announcement_;
  j = status();
  EXPECT_EQ(j["scale"], 2.0);
  EXPECT_EQ(j["detail"]["sculpture"]["level"], 2);  // the level stays
  r = call(std::string(dds::kCmdSetDetail), "0 sculpture");
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.message, "level of detail 0 (full) for sculpture");
  (void)collect(2s, [] { return false; });
  // The forces stayed enabled through the switches (a view switch does not re-arm them) and
  // within the device limits.
  ASSERT_FALSE(forces_.empty());
  for (const auto& f : forces_)
    EXPECT_TRUE(f.enabled);
  expect_within_limits();
}

TEST_F(DaemonForces, GuidanceRampsOnAndOffIsAnnouncedAndABadPathChangesNothing) {
  ASSERT_TRUE(start_touching()) << read_file(err_path());
  auto j = status();
  ASSERT_TRUE(j.contains("guidance")) << j.dump();
  EXPECT_EQ(j["guidance"]["on"], false);
  EXPECT_EQ(j["guidance"]["ramp"], 0.0);

  // A hostile file: refused with its line and column, nothing changes.
  const std::string bad =
      dir_.write("bad.csv", "corridor_radius_m,0.02\nx_m,y_m,z_m\n0,0.3,0.2\n0,zz,0.2\n");
  auto r = call(std::string(dds::kCmdGuide), bad);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("bad.csv:4:3: y_m = 'zz'"), std::string::npos) << r.message;
  EXPECT_EQ(status()["guidance"]["on"], false);

  const std::string tour = HAPTICD_CONFIG_DIR "/paths/demo-tour.csv";
  r = call(std::string(dds::kCmdGuide), tour + " --stiffness 250 --pull 0.3");
  ASSERT_TRUE(r.ok) << r.message << read_file(err_path());
  EXPECT_EQ(r.message.rfind("guidance on along demo-tour: 48 points, 0.61 metres, corridor 2.0 "
                            "centimetres, stiffness 250 newtons per metre, pull 0.3 newtons",
                            0),
            0u)
      << r.message;
  ASSERT_TRUE(announced(r.message)) << last_announcement_;
  // The controller has it: its ramp rises to 1 (ramp_in_s 0.5 s) and it measures the distance.
  double ramp = 0.0;
  const auto until = std::chrono::steady_clock::now() + scaled(10s);
  while (std::chrono::steady_clock::now() < until && ramp < 1.0) {
    (void)collect(100ms, [] { return false; });
    j = status();
    ramp = j["guidance"]["ramp"].get<double>();
  }
  EXPECT_EQ(ramp, 1.0) << j.dump();
  EXPECT_EQ(j["guidance"]["on"], true);
  EXPECT_EQ(j["guidance"]["path"], tour);
  EXPECT_EQ(j["guidance"]["stiffness_n_per_m"], 250.0);
  // The distance is measured on ticks whose forces flow (0 otherwise: a fault of stale input on
  // a loaded machine, re-arming): wait for one.
  const auto until_measured = std::chrono::steady_clock::now() + scaled(20s);
  while (std::chrono::steady_clock::now() < until_measured &&
         !(j["guidance"]["distance_m"].get<double>() > 0.0)) {
    (void)collect(100ms, [] { return false; });
    j = status();
  }
  EXPECT_GT(j["guidance"]["distance_m"].get<double>(), 0.0) << j.dump();
  EXPECT_LT(j["guidance"]["distance_m"].get<double>(), 1.0);
  EXPECT_GT(j["guidance"]["length_m"].get<double>(), 0.6) << j.dump();

  r = call(std::string(dds::kCmdGuide), "off");
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.message, "guidance off (ramping out)");
  ASSERT_TRUE(announced("guidance off")) << last_announcement_;
  const auto until_off = std::chrono::steady_clock::now() + scaled(10s);
  while (std::chrono::steady_clock::now() < until_off && ramp > 0.0) {
    (void)collect(100ms, [] { return false; });
    j = status();
    ramp = j["guidance"]["ramp"].get<double>();
  }
  EXPECT_EQ(ramp, 0.0) << j.dump();
  EXPECT_EQ(j["guidance"]["on"], false);
  // Forces stayed on and within the device limits throughout.
  ASSERT_FALSE(forces_.empty());
  expect_within_limits();
  EXPECT_EQ(status()["force_fault"], "none");
}

// What `tools/run-sim --guide config/paths/demo-tour.csv --pull 0.3` runs, without its terminal:
// config/hapticd-sim.ini with forces on at start, the glove holding the hand open (--motion
// still), the simulated wrist scripted along the tour (config/motions/wrist-tour-demo.ini) as an
// admittance, and once the daemon answers, `guide` with the tour. The status file the script
// reads says guidance is on, how far the index fingertip is from the path and how far along it;
// over the tour the fingertip is led along most of the path, near it.
TEST_F(DaemonForces, RunSimGuidedTourLeadsTheFingertipAlongTheTour) {
  glove_.reset();  // the same pty link, the hand held open
  glove_ = std::make_unique<SimGloveForDaemon>(
      dir_.path(), kSeed, std::make_shared<sim::ConstantMotion>(hand::SensorAngles{}));
  const std::string status_file = (dir_.path() / "status").string();
  extra_args_ = {"--set", "wrist.plugin_config=motion=motions/wrist-tour-demo.ini", "--status-file",
                 status_file};
  start_daemon(true);
  ASSERT_TRUE(collect(45s, [&] { return std::filesystem::exists(status_file); }))
      << read_file(err_path());
  const std::string tour = HAPTICD_CONFIG_DIR "/paths/demo-tour.csv";
  const auto r = call(std::string(dds::kCmdGuide), tour + " --pull 0.3");
  ASSERT_TRUE(r.ok) << r.message << read_file(err_path());
  // One pass of the scripted tour is 22.5 s; watch the status file as the script does.
  const auto field = [](const std::string& line, const std::string& key) {
    const auto at = line.find(" " + key + "=");
    return at == std::string::npos ? std::nan("")
                                   : std::strtod(line.c_str() + at + key.size() + 2, nullptr);
  };
  // Guidance is measured only while forces flow (guide_length_m 0 otherwise): on a loaded
  // machine the glove's records can come late enough to be stale, which faults the forces to
  // zero until they recover; those samples are counted apart.
  std::size_t samples = 0, flowing = 0, inside = 0;
  double sum_mm = 0.0, max_arc = 0.0, min_arc = 1e9, length = 0.0, ramp = 0.0;
  // The tour runs in real time under a sanitizer too: what is slower is the daemon, which shows
  // as fewer samples with forces flowing, so two passes' watch is enough there (TSan's full
  // scale, 200 s, was CI's longest test for no more evidence).
  const auto until = std::chrono::steady_clock::now() + std::min(scaled(40s), 80s);
  std::string line;
  while (std::chrono::steady_clock::now() < until) {
    (void)collect(250ms, [] { return false; });
    line = read_file(status_file);
    ++samples;
    ramp = std::max(ramp, field(line, "guide_ramp"));
    if (!(field(line, "guide_length_m") > 0.0)) continue;
    ++flowing;
    const double mm = field(line, "guide_mm");
    ASSERT_TRUE(std::isfinite(mm)) << line;
    sum_mm += mm;
    inside += field(line, "guide_inside") == 1.0 ? 1 : 0;
    const double arc = field(line, "guide_arc_m");
    max_arc = std::max(max_arc, arc);
    min_arc = std::min(min_arc, arc);
    length = field(line, "guide_length_m");
  }
  std::printf(
      "guided tour: %zu samples, %zu with forces flowing: mean %.1f mm from the path, %.0f %% "
      "inside, arc %.3f to %.3f of %.3f m\n",
      samples, flowing, flowing ? sum_mm / flowing : 0.0, flowing ? 100.0 * inside / flowing : 0.0,
      min_arc, max_arc, length);
  EXPECT_EQ(ramp, 1.0) << line;
  ASSERT_GE(flowing, 12U) << "forces flowed in " << flowing << " of " << samples
                          << " samples (stale input on a starved machine?): " << line;
  const double mean_mm = sum_mm / static_cast<double>(flowing);
  EXPECT_NEAR(length, 0.612, 0.005) << line;
  // Led along the tour: its nearest point travels over most of the path ...
  EXPECT_GT(max_arc - min_arc, 0.5 * length) << line;
  EXPECT_LE(max_arc, length + 1e-3) << line;
  // ... and the fingertip stays near it (on this VM, beside seven builds at normal priority,
  // the glove's records go stale often enough that forces fault and re-arm many times a pass:
  // mean 41 mm, 16 % inside; a relaxed user on the controller alone stays inside 96-100 %,
  // GuidedUser.*).
  EXPECT_LT(mean_mm, 60.0) << line;
  expect_within_limits();
}

TEST_F(DaemonForces, SigtermDuringASlowMeshImportStopsTheDaemonPromptly) {
  // A mesh that hangs assimp, under the shipped 20 s import timeout (here 60 s): SIGTERM must not
  // wait for it. The daemon abandons the import, kills the importer and exits cleanly.
  import_timeout_s_ = 60;
  start_daemon(true);
  ASSERT_TRUE(collect(20s, [&] { return !hands_.empty(); })) << read_file(err_path());
  const std::string hang = write_hang_scene();
  std::optional<dds::CommandReply> reply;
  std::thread caller([&] { reply = call(std::string(dds::kCmdLoadScene), hang); });
  // The importer is running: the import is under way.
  const auto until = std::chrono::steady_clock::now() + scaled(10s);
  while (child_processes(daemon_->pid()).empty() && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(10ms);
  }
  const std::string importer = child_processes(daemon_->pid());
  const bool importing = !importer.empty();
  std::this_thread::sleep_for(300ms);
  const auto t_term = std::chrono::steady_clock::now();
  daemon_->signal(SIGTERM);
  const auto exit_status = daemon_->wait_exit(10s);
  const double stop_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_term).count();
  caller.join();
  ASSERT_TRUE(importing) << "the importer never started: " << read_file(err_path());
  ASSERT_TRUE(exit_status.has_value()) << "still running 10 s after SIGTERM";
  EXPECT_EQ(*exit_status, 0) << read_file(err_path());
  // The importer's poll slice is 100 ms; then the servo and threads stop as on any SIGTERM.
  EXPECT_LT(stop_s, 2.0 * kTimeScale) << read_file(err_path());
  const std::string log = read_file(err_path());
  EXPECT_NE(log.find("mesh import abandoned"), std::string::npos) << log;
  EXPECT_NE(log.find("SIGTERM: stopping"), std::string::npos) << log;
  // Abandoned means killed and reaped: the importer does not outlive the daemon.
  std::istringstream pids(importer);
  for (std::string pid; pids >> pid;) {
    EXPECT_FALSE(std::filesystem::exists("/proc/" + pid)) << "importer " << pid << " outlived it";
  }
  // The client's reply, if it got one before the daemon went, is a refusal.
  if (reply && reply->message != "no reply") {
    EXPECT_FALSE(reply->ok) << reply->message;
  }
}

TEST_F(DaemonForces, ForceDeviceFaultZeroesTheForceThenRecovers) {
  ASSERT_TRUE(start_touching()) << read_file(err_path());
  EXPECT_FALSE(call(std::string(dds::kCmdSimFault), "arm 100").ok);
  for (const char* device : {"wrist", "fingers"}) {
    SCOPED_TRACE(device);
    hands_.clear();
    forces_.clear();
    const std::uint64_t t0 = drivers::monotonic_ns();
    const auto r = call(std::string(dds::kCmdSimFault), std::string(device) + " 200");
    ASSERT_TRUE(r.ok) << r.message;
    const std::uint64_t fault_end = t0 + 200 * kMsNs;
    // Stale from the fault, then fresh again within 1 s of its end.
    std::uint64_t stale_tick = 0, fresh_tick = 0;
    ASSERT_TRUE(collect(3s, [&] {
      for (const auto& h : hands_) {
        if (h.stale && stale_tick == 0 && h.tick_time_ns >= t0) stale_tick = h.tick_time_ns;
        if (stale_tick != 0 && !h.stale && h.tick_time_ns > fault_end && fresh_tick == 0) {
          fresh_tick = h.tick_time_ns;
        }
      }
      return fresh_tick != 0;
    })) << read_file(err_path());
    ASSERT_NE(stale_tick, 0u);
    EXPECT_LT(fresh_tick - fault_end, 1'000 * kMsNs);
    // Zero force from the fault ramp (10 ms) plus one period on, while the device is faulted:
    // until the first fresh hand state after the fault's first stale one. (Not until t0 + 200 ms:
    // t0 is taken before the command, whose round trip under TSan on a loaded machine can use up
    // most of those 200 ms; the daemon's fault lasts 200 ms from when it applies it.)
    std::uint64_t stale_end = fresh_tick;
    for (const auto& h : hands_) {
      if (h.tick_time_ns > stale_tick && !h.stale) {
        stale_end = h.tick_time_ns;
        break;
      }
    }
    std::size_t zero_checked = 0;
    for (const auto& f : forces_) {
      if (f.tick_time_ns >= stale_tick + 11 * kMsNs && f.tick_time_ns < stale_end) {
        EXPECT_TRUE(all_zero(f)) << "force at " << (f.tick_time_ns - stale_tick) / kMsNs
                                 << " ms into the fault";
        ++zero_checked;
      }
    }
    EXPECT_GT(zero_checked, 10u);
    // Forces come back (the motion keeps touching the scene).
    forces_.clear();
    EXPECT_TRUE(collect(40s, [&] { return forces_seen(); })) << read_file(err_path());
  }
  expect_within_limits();
}

// The daemon times each fault itself (hapticd/fault, reliable): a glove unplugged while the
// forces are on and touching gives one event, whose last good record is the last record the
// daemon received from the simulator (its glove_raw sample) and whose force reached zero within
// the glove's detection time + 10 ms of it.
TEST_F(DaemonForces, GloveUnplugWhileTouchingIsReportedWithItsLastRecordToZeroTime) {
  std::optional<dds::Topic> raw_topic, fault_topic;
  raw_topic.emplace(dds::make_topic<dds::GloveRawMsg>(*participant_, dds::kGloveRawTopic));
  fault_topic.emplace(dds::make_topic<dds::FaultEventMsg>(*participant_, dds::kFaultTopic));
  dds::Reader<dds::GloveRawMsg> raw_reader(*participant_, *raw_topic,
                                           dds::qos_for_topic(dds::kGloveRawTopic));
  dds::Reader<dds::FaultEventMsg> fault_reader(*participant_, *fault_topic,
                                               dds::qos_for_topic(dds::kFaultTopic));
  struct Raw {
    std::uint64_t seq, sample_time_ns;
  };
  std::vector<Raw> raws;
  struct Event {
    std::uint64_t seq;
    std::string reason, input;
    std::uint64_t last_input_ns, latch_ns, zero_ns;
    double last_to_zero_ms, latch_to_zero_ms, bound_ms, force_before_n;
    bool within;
  };
  std::vector<Event> events;
  auto take = [&] {
    raw_reader.take([&](const dds::GloveRawMsg& m, const dds_sample_info_t&) {
      raws.push_back({m.seq, m.sample_time_ns});
    });
    fault_reader.take([&](const dds::FaultEventMsg& m, const dds_sample_info_t&) {
      // FaultEvent.hand: "" from a one-hand daemon (its one hand).
      EXPECT_STREQ(m.hand != nullptr ? m.hand : "?", "") << "episode " << m.seq;
      events.push_back({m.seq, m.reason, m.input, m.last_input_time_ns, m.latch_tick_ns,
                        m.zero_tick_ns, m.last_record_to_zero_ms, m.latch_to_zero_ms, m.bound_ms,
                        m.force_before_n, m.within_bound});
    });
  };
  start_daemon(true);
  std::uint64_t unplug_ns = 0, sent_at_unplug = 0;
  auto after_unplug = [&] {
    std::vector<std::size_t> i;
    for (std::size_t k = 0; k < events.size(); ++k) {
      if (events[k].latch_ns >= unplug_ns) i.push_back(k);
    }
    return i;
  };
  // The episode the unplug began is the first latched after it. On a loaded machine the glove
  // simulator can be starved and the hand go stale just before: that episode latched earlier and
  // the forces stay off until the glove is back, so then again, after a replug.
  for (int attempt = 0; attempt < 3 && (unplug_ns == 0 || after_unplug().empty()); ++attempt) {
    if (attempt > 0) {
      glove_->server->replug();
      forces_.clear();
      contacts_.clear();
    }
    // Forces on and a fingertip touching the scene.
    ASSERT_TRUE(collect(45s, [&] {
      take();
      bool touching = false;
      for (const auto& c : contacts_) {
        for (const auto& f : c.fingers)
          touching = touching || f.in_contact;
      }
      return touching && !forces_.empty() && any_force(forces_.back());
    })) << read_file(err_path());
    take();
    unplug_ns = drivers::monotonic_ns();
    glove_->server->unplug();
    sent_at_unplug = glove_->server->records_sent();
    (void)collect(5s, [&] {
      take();
      return !after_unplug().empty();
    });
  }
  ASSERT_FALSE(after_unplug().empty()) << "no hapticd/fault event after the unplug\n"
                                       << read_file(err_path());
  collect(200ms, [&] {
    take();
    return false;
  });
  EXPECT_EQ(glove_->server->records_sent(), sent_at_unplug);  // the simulator is silent
  ASSERT_EQ(after_unplug().size(), 1u) << "one event for one fault";
  const Event& e = events[after_unplug().front()];
  std::printf("fault %s: last record to zero %.2f ms (bound %.0f), latch to zero %.2f ms\n",
              e.reason.c_str(), e.last_to_zero_ms, e.bound_ms, e.latch_to_zero_ms);
  EXPECT_TRUE(e.reason == "glove_error" || e.reason == "stale_input") << e.reason;
  EXPECT_EQ(e.input, "glove");
  EXPECT_GT(e.force_before_n, 0.0);
  // The bound: config/force_control.ini's stale_input_s (50 ms) + 10 ms.
  EXPECT_DOUBLE_EQ(e.bound_ms, 60.0);
  EXPECT_TRUE(e.within) << e.last_to_zero_ms << " ms";
  EXPECT_LE(e.last_to_zero_ms, e.bound_ms);
  EXPECT_NEAR(e.last_to_zero_ms, static_cast<double>(e.zero_ns - e.last_input_ns) * 1e-6, 1e-9);
  EXPECT_NEAR(e.latch_to_zero_ms, static_cast<double>(e.zero_ns - e.latch_ns) * 1e-6, 1e-9);
  EXPECT_LE(e.latch_ns, e.zero_ns);
  // The last good record is the last record the daemon received from the simulator: the newest
  // glove_raw sample (the daemon's own copy of each record, with its sample time), from before
  // the unplug; the simulator sent nothing after it.
  ASSERT_FALSE(raws.empty());
  const Raw* newest = &raws.front();
  for (const auto& r : raws) {
    if (r.sample_time_ns > newest->sample_time_ns) newest = &r;
  }
  EXPECT_EQ(e.last_input_ns, newest->sample_time_ns);
  EXPECT_LE(newest->sample_time_ns, unplug_ns);
  // Its zero: no force command after the event's zero tick is nonzero while the glove is away.
  for (const auto& f : forces_) {
    if (f.tick_time_ns >= e.zero_ns) {
      EXPECT_TRUE(all_zero(f)) << "force " << (f.tick_time_ns - e.zero_ns) / kMsNs
                               << " ms after the reported zero";
    }
  }
}

// The wrist through the udp plug-in to hapticd-force-bridge (serving the sim wrist, the same
// motion): forces render; the bridge killed, the daemon's force is exact zero within the bound
// docs/FORCE_DEVICES.md states: the plug-in's watchdog (10 periods) and the next tick, the fault
// ramp (10 ms) and one period, checked on the daemon's own tick times (a late tick on the loaded
// machine moves its decision by as much: the largest gap between published ticks is added).
TEST_F(DaemonForces, AKilledUdpBridgeZeroesTheForceWithinTheBound) {
  udp_test::BridgeProcess bridge(dir_, HAPTICD_CONFIG_DIR "/devices/cyberforce.ini", "sim",
                                 "motion=" HAPTICD_CONFIG_DIR "/motions/wrist-explore-demo.ini",
                                 10);
  extra_args_ = {"--set", "wrist.plugin=udp", "--set",
                 "wrist.plugin_config=bridge=127.0.0.1:" + std::to_string(bridge.port()) +
                     " watchdog_periods=10"};
  start_daemon(true);
  ASSERT_TRUE(collect(45s,
                      [&] {
                        for (const auto& f : forces_) {
                          if (norm3(f) > 0.05) return true;
                        }
                        return false;
                      }))
      << read_file(err_path()) << bridge.output();
  forces_.clear();
  bridge.kill();
  const std::uint64_t dead = drivers::monotonic_ns();
  (void)collect(1500ms, [] { return false; });
  ASSERT_FALSE(forces_.empty());
  std::uint64_t gap = 0, last = dead;
  for (const auto& f : forces_) {
    if (f.tick_time_ns < dead) continue;
    gap = std::max(gap, f.tick_time_ns - last);
    last = f.tick_time_ns;
  }
  const std::uint64_t bound = (10 + 1 + 10 + 1) * kMsNs + gap;
  std::size_t checked = 0;
  for (const auto& f : forces_) {
    if (f.tick_time_ns >= dead + bound) {
      EXPECT_TRUE(all_zero(f)) << "force " << norm3(f) << " N at " << (f.tick_time_ns - dead) / 1e6
                               << " ms after the kill";
      ++checked;
    }
  }
  EXPECT_GT(checked, 10u);
  EXPECT_TRUE(eventually_in_file(err_path(), "no state from the bridge at 127.0.0.1:", 5000ms))
      << read_file(err_path());
}

}  // namespace
}  // namespace hapticd::test
