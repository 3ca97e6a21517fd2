// hapticd started with config/hapticd-sim.ini on simulated devices: the simulated CyberGlove
// serves the real protocol on a pty (the daemon's serial driver reads it), the force devices are
// simulated, and everything is checked over DDS on loopback. Bounded waits everywhere.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "daemon_process.hpp"
#include "dds_wait.hpp"
#include "eventually_in_file.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "hapticd/hand_model/constraints.hpp"
#include "test_domain.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
using hand::Sensor;
namespace dds = daemon::dds;

constexpr std::uint64_t kSeed = 7;

/// A motion the test switches between poses while the simulator runs.
class SwitchableMotion final : public sim::MotionSource {
 public:
  void angles_at(double, hand::SensorAngles& out) const noexcept override {
    out = poses_[index_.load()];
  }
  void set(int i) { index_.store(i); }
  std::array<hand::SensorAngles, 2> poses_{};

 private:
  std::atomic<int> index_{0};
};

double& at(hand::SensorAngles& a, Sensor s) {
  return a[static_cast<std::size_t>(s)];
}

// What the simulated glove answers to ?i: quotes and a backslash, which a JSON reply must escape.
constexpr const char* kGloveInfo = "CyberGlove \"sim\" 22\\hapticd";

auto fresh = [](const dds::HandStateMsg& m) { return !m.stale && m.calibrated; };

class DaemonSim : public ::testing::Test {
 protected:
  void SetUp() override {
    // A mild, feasible pose (projected onto the shipped constraints so it is exactly feasible).
    hand::SensorAngles want{};
    for (Sensor s : {Sensor::kIndexMp, Sensor::kMiddleMp, Sensor::kRingMp, Sensor::kLittleMp}) {
      at(want, s) = 0.4;
    }
    for (Sensor s : {Sensor::kIndexPip, Sensor::kMiddlePip, Sensor::kRingPip, Sensor::kLittlePip}) {
      at(want, s) = 0.5;
    }
    for (Sensor s : {Sensor::kIndexDip, Sensor::kMiddleDip, Sensor::kRingDip, Sensor::kLittleDip}) {
      at(want, s) = 0.5 * 2.0 / 3.0;
    }
    at(want, Sensor::kThumbMp) = 0.2;
    at(want, Sensor::kThumbIndexAbduction) = 0.4;
    at(want, Sensor::kThumbRotation) = 0.2;
    const auto set = hand::ConstraintSet::load(HAPTICD_CONFIG_DIR "/hand/constraints.ini");
    hand::Projector proj(set);
    hand::ProjectionReport rep;
    proj.project(want, feasible_, rep);
    // An infeasible one: the index MP hyperextended, below constraint 3's 0..90 degree range.
    infeasible_ = feasible_;
    at(infeasible_, Sensor::kIndexMp) = -0.3;
    motion_ = std::make_shared<SwitchableMotion>();
    motion_->poses_ = {feasible_, infeasible_};

    sim::GloveSimConfig gc;
    gc.realtime_priority = 60;  // streams like hardware on a loaded machine
    gc.sensor_count = 22;
    gc.seed = kSeed;
    gc.info = kGloveInfo;  // with characters JSON must escape
    glove_ = std::make_unique<sim::SimGloveServer>(gc, motion_);
    link_ = (dir_.path() / "glove").string();
    glove_->serve_pty(link_);
    model_ = sim::GloveSensorModel::random_glove(kSeed, 22, 8);
    cal_path_ = (dir_.path() / "calibration.ini").string();
    calib::save_calibration(cal_path_, sim::truth_calibration(model_));

    // A domain of this test process's own: ctest runs these tests in parallel, and on a shared
    // domain one test's reader takes another test's daemon's hand states.
    dds::ParticipantConfig pc;
    pc.domain_id = dds::test::test_domain_id();
    pc.config = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";
    participant_ = std::make_unique<dds::Participant>(pc);
    hand_topic_.emplace(dds::make_topic<dds::HandStateMsg>(*participant_, dds::kHandStateTopic));
    force_topic_.emplace(
        dds::make_topic<dds::ForceCommandMsg>(*participant_, dds::kForceCommandTopic));
    hand_reader_.emplace(*participant_, *hand_topic_, dds::qos_for_topic(dds::kHandStateTopic));
    force_reader_.emplace(*participant_, *force_topic_,
                          dds::qos_for_topic(dds::kForceCommandTopic));
  }

  void start_daemon() {
    daemon_ = std::make_unique<ChildProcess>(
        HAPTICD_BIN_DIR "/hapticd",
        std::vector<std::string>{
            "--config", HAPTICD_CONFIG_DIR "/hapticd-sim.ini", "--set", "glove.device=" + link_,
            "--set", "glove.calibration_file=" + cal_path_, "--set",
            "glove.calibration_dir=" + state_dir(), "--set", "force.enable_on_start=true", "--set",
            "dds.domain_id=" + std::to_string(dds::test::test_domain_id())},
        std::vector<std::string>{}, err_path());
  }

  /// start_daemon, then a fresh hand state within 10 s: false if none came.
  [[nodiscard]] bool start_daemon_streaming() {
    start_daemon();
    return hand_state(fresh, 10s).has_value();
  }

  std::string err_path() const { return (dir_.path() / "hapticd.err").string(); }
  /// glove.calibration_dir: where set_calibration writes what it is handed.
  std::string state_dir() const { return (dir_.path() / "state").string(); }

  /// The newest hand state, waiting up to `timeout` for one that satisfies `pred`.
  template <typename Pred>
  std::optional<dds::HandStateMsg> hand_state(Pred pred, std::chrono::milliseconds timeout) {
    return hapticd::test::newest_matching(*hand_reader_, pred, timeout);
  }

  std::optional<dds::ForceCommandMsg> force_command(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      if (!force_reader_->wait(50ms)) continue;
      std::optional<dds::ForceCommandMsg> last;
      force_reader_->take(
          [&](const dds::ForceCommandMsg& m, const dds_sample_info_t&) { last = m; });
      if (last) return last;
    }
    return std::nullopt;
  }

  static double max_error(const double* got, const hand::SensorAngles& want) {
    double e = 0.0;
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
      e = std::max(e, std::abs(got[i] - want[i]));
    return e;
  }

  /// The feasible pose with every angle doubled: what a calibration of doubled gains reads.
  hand::SensorAngles feasible_doubled() const {
    hand::SensorAngles a = feasible_;
    for (auto& v : a)
      v *= 2.0;
    return a;
  }

  /// True for a fresh hand state within 2 tolerances of `pose`.
  auto reads(const hand::SensorAngles& pose) const {
    return [this, pose](const dds::HandStateMsg& m) {
      return fresh(m) && max_error(m.sensor_angles_rad, pose) < 2.0 * tolerance_rad();
    };
  }

  /// The newest fresh hand state (within 5 s) still reads `pose`, within 2 tolerances.
  void expect_still_reads(const hand::SensorAngles& pose) {
    const auto m = hand_state(fresh, 5s);
    ASSERT_TRUE(m.has_value());
    EXPECT_LT(max_error(m->sensor_angles_rad, pose), 2.0 * tolerance_rad());
  }

  /// Noise +/-2 counts, the +/-1 deadband and quantisation: a few counts of the largest gain.
  double tolerance_rad() const {
    double g = 0.0;
    for (double v : model_.gain_rad)
      g = std::max(g, std::abs(v));
    return 4.0 * g;
  }

  TempDir dir_;
  hand::SensorAngles feasible_{}, infeasible_{};
  std::shared_ptr<SwitchableMotion> motion_;
  std::unique_ptr<sim::SimGloveServer> glove_;
  sim::GloveSensorModel model_;
  std::string link_, cal_path_;
  std::unique_ptr<dds::Participant> participant_;
  std::optional<dds::Topic> hand_topic_, force_topic_;
  std::optional<dds::Reader<dds::HandStateMsg>> hand_reader_;
  std::optional<dds::Reader<dds::ForceCommandMsg>> force_reader_;
  std::unique_ptr<ChildProcess> daemon_;
};

TEST_F(DaemonSim, KnownPoseArrivesCalibratedWithinTolerance) {
  start_daemon();
  const auto m = hand_state(fresh, 10s);
  ASSERT_TRUE(m.has_value()) << read_file(err_path());
  EXPECT_LT(max_error(m->sensor_angles_rad, feasible_), tolerance_rad()) << read_file(err_path());
  // Feasible: the projection barely moves it.
  EXPECT_LT(m->projection_distance_rad, 2.0 * tolerance_rad());
  EXPECT_EQ(m->sensor_count, 22);
}

TEST_F(DaemonSim, InfeasiblePoseRaisesProjectionFlags) {
  motion_->set(1);
  start_daemon();
  const auto m = hand_state(fresh, 10s);
  ASSERT_TRUE(m.has_value()) << read_file(err_path());
  const auto mp = static_cast<std::size_t>(Sensor::kIndexMp);
  EXPECT_NEAR(m->sensor_angles_rad[mp], -0.3, tolerance_rad());
  EXPECT_GT(m->projection_distance_rad, 0.3 - tolerance_rad());
  EXPECT_NE(m->active_constraints & (1u << 2), 0u) << "constraint 3 not flagged";
  EXPECT_NEAR(m->projected_angles_rad[mp], 0.0, 1e-6);  // onto the range's bound
}

TEST_F(DaemonSim, ReloadTakesANewCalibrationAndABadOneKeepsTheOld) {
  ASSERT_TRUE(start_daemon_streaming()) << read_file(err_path());
  // A calibration with every gain doubled: the angles double.
  calib::save_calibration(cal_path_, sim::truth_calibration(model_, 2.0));
  daemon_->signal(SIGHUP);
  const hand::SensorAngles doubled = feasible_doubled();
  ASSERT_TRUE(hand_state(reads(doubled), 5s).has_value()) << read_file(err_path());
  // A truncated calibration file: refused, the doubled one stays in force.
  { std::ofstream(cal_path_) << "[calibration]\nformat = 1\n"; }
  daemon_->signal(SIGHUP);
  ASSERT_TRUE(eventually_in_file(err_path(), "reload refused", 5s)) << read_file(err_path());
  std::this_thread::sleep_for(100ms);
  expect_still_reads(doubled);
}

TEST_F(DaemonSim, UnpluggedGloveIsStaleWithZeroForceThenRecovers) {
  ASSERT_TRUE(start_daemon_streaming()) << read_file(err_path());
  glove_->unplug();
  const auto stale = hand_state([](const dds::HandStateMsg& m) { return m.stale; }, 5s);
  ASSERT_TRUE(stale.has_value()) << read_file(err_path());
  // Zero force within the fault ramp: take the commands after a short while.
  std::this_thread::sleep_for(200ms);
  const auto f = force_command(2s);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->wrist_force_n.x, 0.0);
  EXPECT_EQ(f->wrist_force_n.y, 0.0);
  EXPECT_EQ(f->wrist_force_n.z, 0.0);
  for (double t : f->finger_tension_n)
    EXPECT_EQ(t, 0.0);
  glove_->replug();
  EXPECT_TRUE(hand_state(fresh, 15s).has_value()) << read_file(err_path());
}

TEST_F(DaemonSim, StatusNamesTheGloveAsItIdentifiedItself) {
  // hapticd/status (latched) and the status command carry the glove's ?R, ?i and ?V replies.
  const auto status_topic = dds::make_topic<dds::DaemonStatusMsg>(*participant_, dds::kStatusTopic);
  dds::Reader<dds::DaemonStatusMsg> status(*participant_, status_topic,
                                           dds::qos_for_topic(dds::kStatusTopic));
  start_daemon();
  std::string hand, info, version, daemon_version;
  const auto end = std::chrono::steady_clock::now() + 15s;
  while (info.empty() && std::chrono::steady_clock::now() < end) {
    (void)status.wait(50ms);
    status.take([&](const dds::DaemonStatusMsg& m, const dds_sample_info_t&) {
      hand = m.glove_hand != nullptr ? m.glove_hand : "";
      info = m.glove_info != nullptr ? m.glove_info : "";
      version = m.glove_version != nullptr ? m.glove_version : "";
      daemon_version = m.version != nullptr ? m.version : "";
    });
  }
  EXPECT_EQ(info, kGloveInfo) << read_file(err_path());
  EXPECT_EQ(hand, "right");
  EXPECT_EQ(version, "hapticd-sim 1.0");
  EXPECT_EQ(daemon_version, HAPTICD_VERSION);  // the CMake project's, not a copy of it
  dds::CommandClient client(*participant_);
  const auto r = client.call(std::string(dds::kCmdStatus), "", 10s);
  ASSERT_TRUE(r.has_value()) << "no reply to status";
  EXPECT_TRUE(r->ok) << r->message;
  const auto reply = nlohmann::json::parse(r->message, nullptr, false);
  ASSERT_TRUE(reply.is_object()) << "not one JSON object: " << r->message;
  EXPECT_EQ(reply.value("glove_hand", ""), "right") << r->message;
  EXPECT_EQ(reply.value("glove_info", ""), kGloveInfo) << r->message;
  EXPECT_EQ(reply.value("glove_version", ""), "hapticd-sim 1.0") << r->message;
}

TEST_F(DaemonSim, StatusReplyHoldsALongCalibrationPathWhole) {
  // A calibration file 2.6 KiB deep (paths may be up to 4 KiB): the status reply, JSON, must hold
  // all of it and still close its object (a fixed 1-2 KiB buffer cut it off mid-string).
  std::filesystem::path deep = dir_.path();
  for (int i = 0; i < 10; ++i)
    deep /= std::string(250, static_cast<char>('a' + i));
  std::filesystem::create_directories(deep);
  const std::string long_cal = (deep / "calibration.ini").string();
  std::filesystem::copy_file(cal_path_, long_cal);
  ASSERT_GT(long_cal.size(), 2500u);
  start_daemon();
  dds::CommandClient client(*participant_);
  auto r = client.call(std::string(dds::kCmdSetCalibrationFile), long_cal, 10s);
  ASSERT_TRUE(r.has_value()) << "no reply to set_calibration_file";
  ASSERT_TRUE(r->ok) << r->message;
  r = client.call(std::string(dds::kCmdStatus), "", 10s);
  ASSERT_TRUE(r.has_value()) << "no reply to status";
  const auto status = nlohmann::json::parse(r->message, nullptr, false);
  ASSERT_TRUE(status.is_object())
      << "not one JSON object, ending: "
      << r->message.substr(r->message.size() - std::min<std::size_t>(r->message.size(), 120));
  EXPECT_EQ(status.value("calibration_file", ""), long_cal) << r->message.substr(0, 200);
}

// set_calibration hands the calibration over by content (from another host, or a user whose files
// the service cannot read): the daemon validates it, writes it as USER-HAND.ini under its state
// folder and switches to it; what it refuses writes nothing and changes nothing.
TEST_F(DaemonSim, SetCalibrationByContentIsWrittenUnderTheStateFolderAndTakesEffect) {
  ASSERT_TRUE(start_daemon_streaming()) << read_file(err_path());
  calib::Calibration doubled = sim::truth_calibration(model_, 2.0);
  doubled.meta.user = "ann";
  doubled.meta.hand = "right";
  const std::string text = calib::format_calibration(doubled);
  dds::CommandClient client(*participant_);
  auto r = client.call(std::string(dds::kCmdSetCalibration), text, 10s);
  ASSERT_TRUE(r.has_value()) << "no reply to set_calibration";
  const std::string written = state_dir() + "/ann-right.ini";
  ASSERT_TRUE(r->ok) << r->message;
  EXPECT_EQ(r->message, "calibration in force: " + written);
  EXPECT_EQ(read_file(written), text);
  const hand::SensorAngles twice = feasible_doubled();
  ASSERT_TRUE(hand_state(reads(twice), 5s).has_value()) << read_file(err_path());
  r = client.call(std::string(dds::kCmdStatus), "", 10s);
  ASSERT_TRUE(r.has_value());
  const auto status = nlohmann::json::parse(r->message, nullptr, false);
  ASSERT_TRUE(status.is_object()) << r->message;
  EXPECT_EQ(status.value("calibration_file", ""), written) << r->message;
  // A one-hand daemon takes its configured side as the command's hand (CommandRequest.hand) and
  // refuses the other by name.
  r = client.call(std::string(dds::kCmdSetCalibration), text, "right", 10s);
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->ok) << r->message;
  EXPECT_EQ(r->message, "calibration in force: " + written);
  r = client.call(std::string(dds::kCmdSetCalibration), text, "left", 10s);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->ok);
  EXPECT_EQ(r->message,
            "set_calibration: hand 'left': this daemon has one hand, the right (glove.side)");

  // Refused, each naming why; nothing new in the state folder, the calibration in force stays.
  calib::Calibration sneaky = doubled;
  sneaky.meta.user = "x";
  std::string escape = calib::format_calibration(sneaky);
  escape.replace(escape.find("user = x"), 8, "user = ../../etc/x");
  calib::Calibration eighteen =
      sim::truth_calibration(sim::GloveSensorModel::random_glove(3, 18, 8));
  eighteen.meta.user = "bob";
  calib::Calibration left = doubled;  // the glove is bound as right (glove.side's default)
  left.meta.hand = "left";
  const std::vector<std::pair<std::string, std::string>> refused = {
      {text.substr(0, text.size() / 2), "set_calibration:"},  // truncated: no [end]
      {escape, "key 'calibration.user' = '../../etc/x'"},
      {calib::format_calibration(eighteen), "a calibration for 18 sensors, the glove has 22"},
      {calib::format_calibration(left),
       "a calibration of the left hand, but the glove is bound as right"},
  };
  for (const auto& [bad, why] : refused) {
    r = client.call(std::string(dds::kCmdSetCalibration), bad, 10s);
    ASSERT_TRUE(r.has_value());
    EXPECT_FALSE(r->ok);
    EXPECT_NE(r->message.find("calibration in force stays: "), std::string::npos) << r->message;
    EXPECT_NE(r->message.find(why), std::string::npos) << r->message;
  }
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(state_dir()))
    files.push_back(e.path().filename().string());
  EXPECT_EQ(files, std::vector<std::string>{"ann-right.ini"});
  EXPECT_FALSE(std::filesystem::exists(dir_.path() / "etc"));
  expect_still_reads(twice);
}

TEST_F(DaemonSim, SigtermExitsCleanlyWithinOneSecond) {
  ASSERT_TRUE(start_daemon_streaming()) << read_file(err_path());
  const auto t0 = std::chrono::steady_clock::now();
  daemon_->signal(SIGTERM);
  const auto rc = daemon_->wait_exit(3s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << read_file(err_path());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  EXPECT_NE(read_file(err_path()).find("stopped cleanly"), std::string::npos);
}

}  // namespace
}  // namespace hapticd::test
