// Every daemon configuration shipped in config/ (hapticd*.ini): `hapticd --check` passes on it and
// the daemon started on it runs (READY, a fresh calibrated hand state over DDS from the simulated
// glove, a clean stop). Only what a workstation's files cannot know is overridden: the glove's tty
// (a pty here), the calibration, the DDS domain and loopback config (security off: the site makes
// its own keystore), the real-time policy. A
// shipped config that --check passes but the start refuses (issue 15: kind = hardware) fails here.
// And --check refuses what the start refuses, with the same message.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "daemon_process.hpp"
#include "eventually_in_file.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "sim_glove_fixture.hpp"
#include "test_domain.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = daemon::dds;

const std::string kExe = HAPTICD_BIN_DIR "/hapticd";

/// The daemon configurations in config/ (file names), found rather than listed: a new one is
/// tested without anyone remembering to add it here.
std::vector<std::string> shipped_configs() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(HAPTICD_CONFIG_DIR)) {
    const auto name = e.path().filename().string();
    if (name.starts_with("hapticd") && e.path().extension() == ".ini") out.push_back(name);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ShippedConfigs, AtLeastTheWorkstationAndTheSimulatorConfigsAreShipped) {
  const auto c = shipped_configs();
  EXPECT_NE(std::find(c.begin(), c.end(), "hapticd.ini"), c.end());
  EXPECT_NE(std::find(c.begin(), c.end(), "hapticd-sim.ini"), c.end());
}

class ShippedConfig : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    // A two-hand configuration ([hand.right] and [hand.left]) gets a left glove too, and its
    // hands' keys and side-keyed topics.
    two_hands_ = read_file(config()).find("\n[hand.right]") != std::string::npos;
    sim::GloveSimConfig gc;
    gc.sensor_count = 22;
    gc.seed = 11;
    glove_ = std::make_unique<sim::SimGloveServer>(gc, std::make_shared<sim::RandomMotion>(11));
    link_ = (dir_.path() / "glove").string();
    glove_->serve_pty(link_);
    cal_path_ = (dir_.path() / "calibration.ini").string();
    calib::save_calibration(cal_path_,
                            sim::truth_calibration(sim::GloveSensorModel::random_glove(11, 22, 8)));
    dds::ParticipantConfig pc;
    pc.domain_id = dds::test::test_domain_id();
    pc.config = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";
    participant_ = std::make_unique<dds::Participant>(pc);
    const std::string topic = dds::side_topic(dds::kHandStateTopic, two_hands_ ? "right" : "");
    topic_.emplace(dds::make_topic<dds::HandStateMsg>(*participant_, topic));
    reader_.emplace(*participant_, *topic_, dds::qos_for_topic(topic));
    if (two_hands_) {
      sim::GloveSimConfig lc = gc;
      lc.right_hand = false;
      lc.seed = 13;
      left_glove_ =
          std::make_unique<sim::SimGloveServer>(lc, std::make_shared<sim::RandomMotion>(13));
      left_link_ = (dir_.path() / "glove-left").string();
      left_glove_->serve_pty(left_link_);
      left_cal_ = (dir_.path() / "calibration-left.ini").string();
      calib::save_calibration(
          left_cal_, sim::truth_calibration(sim::GloveSensorModel::random_glove(13, 22, 8), 1.0,
                                            /*right_hand=*/false));
      const std::string left = dds::side_topic(dds::kHandStateTopic, "left");
      left_topic_.emplace(dds::make_topic<dds::HandStateMsg>(*participant_, left));
      left_reader_.emplace(*participant_, *left_topic_, dds::qos_for_topic(left));
    }
  }
  std::string config() const { return std::string(HAPTICD_CONFIG_DIR "/") + GetParam(); }
  /// The key of the (right) hand's glove: glove.KEY, or hand.right.glove.KEY with two hands.
  std::string glove_key(const std::string& key) const {
    return (two_hands_ ? "hand.right.glove." : "glove.") + key;
  }
  std::vector<std::string> args() const {
    std::vector<std::string> a{
        "--config", config(),
        "--set",    glove_key("device=") + link_,
        "--set",    glove_key("calibration_file=") + cal_path_,
        "--set",    "dds.domain_id=" + std::to_string(dds::test::test_domain_id()),
        "--set",    "dds.config_file=" HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml",
        "--set",    "dds.security=off",
        "--set",    "realtime.policy=ignore"};
    if (two_hands_) {
      a.insert(a.end(), {"--set", "hand.left.glove.device=" + left_link_, "--set",
                         "hand.left.glove.calibration_file=" + left_cal_});
    }
    return a;
  }
  /// A fresh calibrated hand state within `timeout` (with two hands: of each hand).
  bool fresh_hand_state(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + scaled(timeout);
    bool fresh = false, left_fresh = !two_hands_;
    while (std::chrono::steady_clock::now() < end) {
      if (!reader_->wait(50ms)) continue;
      reader_->take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
        fresh = fresh || (!m.stale && m.calibrated);
      });
      if (left_reader_) {
        left_reader_->take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
          left_fresh = left_fresh || (!m.stale && m.calibrated);
        });
      }
      if (fresh && left_fresh) return true;
    }
    return false;
  }

  TempDir dir_;
  bool two_hands_ = false;
  std::unique_ptr<sim::SimGloveServer> glove_, left_glove_;
  std::string link_, cal_path_, left_link_, left_cal_;
  std::unique_ptr<dds::Participant> participant_;
  std::optional<dds::Topic> topic_, left_topic_;
  std::optional<dds::Reader<dds::HandStateMsg>> reader_, left_reader_;
};

TEST_P(ShippedConfig, CheckPassesAndTheDaemonStartsStreamsAndStops) {
  const auto err = (dir_.path() / "check.err").string();
  ChildProcess check(kExe, {"--config", config(), "--check"}, {}, err);
  ASSERT_EQ(check.wait_exit(10s).value_or(-1), 0) << read_file(err);
  EXPECT_NE(read_file(err).find("configuration valid"), std::string::npos) << read_file(err);

  const auto sock = (dir_.path() / "notify").string();
  NotifySocket notify(sock);
  const auto log = (dir_.path() / "hapticd.err").string();
  ChildProcess d(kExe, args(), {"NOTIFY_SOCKET=" + sock}, log);
  ASSERT_TRUE(notify.wait_for("READY=1", 10s)) << read_file(log);
  EXPECT_TRUE(fresh_hand_state(10s)) << read_file(log);
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(3s).value_or(-1), 0) << read_file(log);
  const auto text = read_file(log);
  EXPECT_EQ(text.find("<3>"), std::string::npos) << text;  // no error at all
  EXPECT_NE(text.find("stopped cleanly"), std::string::npos) << text;
}

// glove.expected_info: the glove on the port is not the one configured: no hand state from it,
// and the log names what it said and what was expected.
TEST_P(ShippedConfig, AGloveWithAnotherIdentityIsRefusedNamingBoth) {
  const auto log = (dir_.path() / "hapticd.err").string();
  auto a = args();
  a.insert(a.end(), {"--set", glove_key("expected_info=CyberGlove s/n 42")});
  ChildProcess d(kExe, a, {}, log);
  ASSERT_TRUE(eventually_in_file(log,
                                 "glove identity ?i = 'CyberGlove (hapticd simulator)', "
                                 "expected 'CyberGlove s/n 42'",
                                 10s))
      << read_file(log);
  EXPECT_FALSE(fresh_hand_state(500ms));
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(3s).value_or(-1), 0) << read_file(log);
}

// glove.side (issue 17), through a simulated left glove (its ?R answers left): bound as right it
// is refused at connect, the log naming what the glove said and the key; bound as left with a
// right hand's calibration the hand stays uncalibrated, the log naming the file's hand and the
// key; bound as left with a left hand's calibration the daemon poses a left hand (its thumb's
// TM joint on the -x side of the wrist frame, where the left model puts it).
TEST_P(ShippedConfig, ALeftGloveIsCheckedAgainstTheSideItIsBoundTo) {
  // A two-hand configuration binds each glove to its section's side (glove.side is not a key
  // there); its left glove's checks are the one-hand ones of config/hapticd-sim.ini.
  if (two_hands_) GTEST_SKIP() << GetParam() << ": two hands, each glove bound by its section";
  sim::GloveSimConfig gc;
  gc.right_hand = false;
  gc.seed = 12;
  sim::SimGloveServer left_glove(gc, std::make_shared<sim::RandomMotion>(12));
  const auto left_link = (dir_.path() / "left-glove").string();
  left_glove.serve_pty(left_link);
  const auto left_cal = (dir_.path() / "left-calibration.ini").string();
  {
    calib::Calibration cal = calib::load_calibration(cal_path_);
    cal.meta.hand = "left";
    calib::save_calibration(left_cal, cal);
  }
  auto run = [&](const std::string& side, const std::string& cal, const std::string& log) {
    auto a = args();
    a.insert(a.end(), {"--set", "glove.device=" + left_link, "--set", "glove.side=" + side, "--set",
                       "glove.calibration_file=" + cal});
    return std::make_unique<ChildProcess>(kExe, a, std::vector<std::string>{}, log);
  };
  {
    const auto log = (dir_.path() / "as-right.err").string();
    auto d = run("right", cal_path_, log);
    const std::string want =
        "glove ?R = 2: a left glove, bound as right (--set glove.side: key 'glove.side' = "
        "'right')";
    EXPECT_TRUE(eventually([&] { return read_file(log).find(want) != std::string::npos; }, 10s))
        << read_file(log);
    EXPECT_FALSE(fresh_hand_state(500ms));
    d->signal(SIGTERM);
    EXPECT_EQ(d->wait_exit(3s).value_or(-1), 0) << read_file(log);
  }
  {
    const auto log = (dir_.path() / "right-cal.err").string();
    auto d = run("left", cal_path_, log);
    const std::string want = cal_path_ +
                             ": key 'calibration.hand' = 'right': a calibration of the right "
                             "hand, but the glove is bound as left (--set glove.side: key "
                             "'glove.side' = 'left')";
    EXPECT_TRUE(eventually([&] { return read_file(log).find(want) != std::string::npos; }, 10s))
        << read_file(log);
    EXPECT_FALSE(fresh_hand_state(500ms));  // uncalibrated
    d->signal(SIGTERM);
    EXPECT_EQ(d->wait_exit(3s).value_or(-1), 0) << read_file(log);
  }
  {
    const auto log = (dir_.path() / "left.err").string();
    auto d = run("left", left_cal, log);
    ASSERT_TRUE(fresh_hand_state(10s)) << read_file(log);
    const hand::HandGeometry lg =
        hand::HandGeometry::from_hand_size(0.19, 0.085, hand::Side::kLeft);
    bool seen = false;
    const auto end = std::chrono::steady_clock::now() + scaled(5s);
    while (!seen && std::chrono::steady_clock::now() < end) {
      if (!reader_->wait(50ms)) continue;
      reader_->take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
        if (m.stale || !m.calibrated || seen) return;
        const auto& o = m.wrist_pose.orientation;
        const auto& p = m.wrist_pose.position_m;
        const Eigen::Quaterniond q(o.w, o.x, o.y, o.z);
        const auto& a = m.phalanges[0].a_m;  // the thumb's TM joint
        const Eigen::Vector3d tm =
            q.conjugate() * (Eigen::Vector3d(a.x, a.y, a.z) - Eigen::Vector3d(p.x, p.y, p.z));
        EXPECT_LT(tm.x(), 0.0);
        EXPECT_NEAR((tm - lg.base_m[0]).norm(), 0.0, 1e-6) << tm.transpose();
        seen = true;
      });
    }
    EXPECT_TRUE(seen);
    d->signal(SIGTERM);
    EXPECT_EQ(d->wait_exit(3s).value_or(-1), 0) << read_file(log);
    EXPECT_EQ(read_file(log).find("<3>"), std::string::npos) << read_file(log);
  }
  left_glove.stop();
}

INSTANTIATE_TEST_SUITE_P(Each, ShippedConfig, ::testing::ValuesIn(shipped_configs()),
                         [](const auto& param_info) {
                           std::string n = param_info.param;
                           for (auto& c : n)
                             if (c == '.' || c == '-') c = '_';
                           return n;
                         });

// What the package installs as /etc/hapticd/hapticd.ini (config/CMakeLists.txt rewrites the data
// paths), here pointing into this tree: --check passes and the data paths are absolute.
TEST(ShippedConfigs, TheInstalledWorkstationConfigPassesCheck) {
  const std::string installed = HAPTICD_INSTALLED_CONFIG_HERE;
  const auto text = read_file(installed);
  EXPECT_NE(text.find("profile = " HAPTICD_CONFIG_DIR "/devices/cyberglove2-22.ini"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("constraints_file = " HAPTICD_CONFIG_DIR "/hand/constraints.ini"),
            std::string::npos)
      << text;
  TempDir dir;
  // Where the package puts it, away from the data: only absolute data paths resolve.
  const auto cfg = dir.write("hapticd.ini", text);
  std::filesystem::copy_file(HAPTICD_CONFIG_DIR "/force_control.ini",
                             dir.path() / "force_control.ini");
  const auto err = (dir.path() / "check.err").string();
  ChildProcess check(kExe, {"--config", cfg, "--check"}, {}, err);
  EXPECT_EQ(check.wait_exit(10s).value_or(-1), 0) << read_file(err);
}

TEST(ShippedConfigs, TheWorkstationConfigRunsGloveOnlyAndSaysSo) {
  TempDir dir;
  const auto log = (dir.path() / "hapticd.err").string();
  const auto sock = (dir.path() / "notify").string();
  NotifySocket notify(sock);
  // No glove attached: the session keeps reconnecting, the service runs.
  ChildProcess d(kExe,
                 {"--config", HAPTICD_CONFIG_DIR "/hapticd.ini", "--set",
                  "glove.device=" + (dir.path() / "no-glove").string(), "--set",
                  "glove.calibration_file=" + (dir.path() / "none.ini").string(), "--set",
                  "dds.domain_id=" + std::to_string(dds::test::test_domain_id()), "--set",
                  "dds.config_file=" HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml", "--set",
                  "dds.security=off", "--set", "realtime.policy=ignore"},
                 {"NOTIFY_SOCKET=" + sock}, log);
  ASSERT_TRUE(notify.wait_for("READY=1", 10s)) << read_file(log);
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait_exit(3s).value_or(-1), 0) << read_file(log);
  EXPECT_NE(read_file(log).find("<5>hapticd: glove only: no force device configured"),
            std::string::npos)
      << read_file(log);
}

TEST(ShippedConfigs, CheckRefusesAHardwareForceDeviceWithTheStartsOwnMessage) {
  TempDir dir;
  for (const std::string dev : {"wrist", "fingers"}) {
    const std::vector<std::string> set = {
        "--config", HAPTICD_CONFIG_DIR "/hapticd.ini", "--set", dev + ".kind=hardware",
        "--set",    dev + ".device=/dev/null",         "--set", "realtime.policy=ignore"};
    const auto check_err = (dir.path() / (dev + "-check.err")).string();
    auto check_args = set;
    check_args.emplace_back("--check");
    ChildProcess check(kExe, check_args, {}, check_err);
    EXPECT_EQ(check.wait_exit(10s).value_or(-1), 1) << read_file(check_err);
    const auto start_err = (dir.path() / (dev + "-start.err")).string();
    ChildProcess start(kExe, set, {}, start_err);
    EXPECT_EQ(start.wait_exit(10s).value_or(-1), 1) << read_file(start_err);
    const std::string want = HAPTICD_CONFIG_DIR "/hapticd.ini: key '" + dev +
                             ".kind' = 'hardware': no force-device driver in this build";
    EXPECT_NE(read_file(check_err).find(want), std::string::npos) << read_file(check_err);
    EXPECT_NE(read_file(start_err).find(want), std::string::npos) << read_file(start_err);
  }
}

}  // namespace
}  // namespace hapticd::test
