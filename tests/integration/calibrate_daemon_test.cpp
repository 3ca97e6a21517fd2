// hapticd-calibrate --daemon end to end: hapticd runs on the simulated glove (real protocol on a
// pty, the daemon's serial driver reads it); the test plays a compliant user who follows the
// tool's printed prompts ("Pose 3 of 7, ...") by moving the simulated hand into that pose; the
// tool takes its raw records from the daemon over DDS, writes the calibration and hands it to the
// daemon, which must then publish calibrated angles of a known pose. The failure cases: no
// daemon at all, and the daemon killed mid-capture (nothing written, the old file intact).
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "dds_wait.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "status_sample.hpp"
#include "test_domain.hpp"
#include "wall_clock_motion.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
using hand::Sensor;
namespace dds = daemon::dds;
namespace fs = std::filesystem;
using daemon::dds::test::loopback_config;
using daemon::dds::test::test_domain_id;

constexpr std::uint64_t kSeed = 23;
constexpr double kDeg = std::numbers::pi / 180.0;
// The runs that must succeed tolerate a long gap in the daemon's glove records: at load 12 on
// 2 cores the daemon's glove went stale again and again and once sent nothing for over 3 s; the
// failure test keeps the tool's default of 5 s.
constexpr const char* kLoadedMachineTimeout = "15";

using FollowMotion = hapticd::test::WallClockMotion;

double& at(hand::SensorAngles& a, Sensor s) {
  return a[static_cast<std::size_t>(s)];
}

/// A mild, everyday pose (not one of the calibration poses).
hand::SensorAngles known_pose() {
  hand::SensorAngles p{};
  for (Sensor s : {Sensor::kIndexMp, Sensor::kMiddleMp, Sensor::kRingMp, Sensor::kLittleMp})
    at(p, s) = 0.5;
  for (Sensor s : {Sensor::kIndexPip, Sensor::kMiddlePip, Sensor::kRingPip, Sensor::kLittlePip})
    at(p, s) = 0.6;
  for (Sensor s : {Sensor::kIndexDip, Sensor::kMiddleDip, Sensor::kRingDip, Sensor::kLittleDip})
    at(p, s) = 0.4;
  at(p, Sensor::kThumbMp) = 0.3;
  at(p, Sensor::kThumbIp) = 0.3;
  at(p, Sensor::kThumbIndexAbduction) = 0.3;
  at(p, Sensor::kThumbRotation) = 0.2;
  at(p, Sensor::kPalmArch) = 0.1;
  return p;
}

/// Largest |measured - true| over the sensors a calibration covers (not the wrist, which the
/// CyberForce tracks and no profile calibrates).
double max_error(const double* got, const hand::SensorAngles& want, Sensor* worst = nullptr) {
  double e = 0.0;
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    const auto s = static_cast<Sensor>(i);
    if (s == Sensor::kWristPitch || s == Sensor::kWristYaw) continue;
    if (std::abs(got[i] - want[i]) > e) {
      e = std::abs(got[i] - want[i]);
      if (worst != nullptr) *worst = s;
    }
  }
  return e;
}

/// A stand-in for hapticd on the DDS side only, to make it refuse the hand-off or not answer:
/// publishes hapticd/glove_raw (the simulated glove's raw counts for the motion, 100 Hz, host
/// monotonic time) and hapticd/status, and, if asked, serves commands refusing every calibration.
class FakeDaemon final : public dds::CommandHandler {
 public:
  /// `glove_hand`: what its status says the glove answered ?R ("" not said).
  FakeDaemon(std::uint32_t domain, std::shared_ptr<FollowMotion> motion, std::string cal_file,
             bool serve_commands, std::string glove_hand = "")
      : motion_(std::move(motion)),
        model_(sim::GloveSensorModel::random_glove(kSeed, 22, 8)),
        participant_(dds::ParticipantConfig{domain, loopback_config(), "fake-hapticd", {}}),
        glove_topic_(dds::make_topic<dds::GloveRawMsg>(participant_, dds::kGloveRawTopic)),
        status_topic_(dds::make_topic<dds::DaemonStatusMsg>(participant_, dds::kStatusTopic)),
        glove_(participant_, glove_topic_, dds::qos_for_topic(dds::kGloveRawTopic)),
        status_(participant_, status_topic_, dds::qos_for_topic(dds::kStatusTopic)) {
    if (serve_commands) server_ = std::make_unique<dds::CommandServer>(participant_, *this);
    StatusSample sample;
    sample.version = "fake";
    sample.calibration_file = std::move(cal_file);
    sample.glove_hand = std::move(glove_hand);
    dds::DaemonStatusMsg st = sample.msg();
    st.calibrated = true;
    st.glove_sensor_count = 22;
    status_.write(st);
    thread_ = std::thread([this] { run(); });
  }
  ~FakeDaemon() override {
    stop_ = true;
    thread_.join();
  }
  FakeDaemon(const FakeDaemon&) = delete;
  FakeDaemon& operator=(const FakeDaemon&) = delete;

  dds::CommandResult status() override { return dds::CommandResult::success("{}"); }
  dds::CommandResult reload_calibration() override {
    return dds::CommandResult::failure("calibration in force stays: refused by the test");
  }
  dds::CommandResult set_calibration_file(const std::string&, const std::string&) override {
    return dds::CommandResult::failure("calibration in force stays: refused by the test");
  }
  dds::CommandResult set_calibration(const std::string&, const std::string&) override {
    return dds::CommandResult::failure("calibration in force stays: refused by the test");
  }
  dds::CommandResult load_scene(const std::string&) override {
    return dds::CommandResult::failure("no");
  }
  dds::CommandResult set_forces_enabled(bool) override { return dds::CommandResult::failure("no"); }

 private:
  void run() {
    std::mt19937_64 rng(1);
    std::uint64_t seq = 0;
    auto next = std::chrono::steady_clock::now();
    while (!stop_) {
      if (server_) (void)server_->poll(0ms);
      hand::SensorAngles a{};
      motion_->angles_at(0.0, a);
      hand::RawCounts raw{};
      model_.sample(a, rng, raw);
      dds::GloveRawMsg m{};
      m.seq = ++seq;
      m.sample_time_ns =
          static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                         std::chrono::steady_clock::now().time_since_epoch())
                                         .count());
      m.sensor_count = 22;
      for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
        m.raw[i] = raw[i];
      glove_.write(m);
      next += 10ms;
      std::this_thread::sleep_until(next);
    }
  }

  std::shared_ptr<FollowMotion> motion_;
  sim::GloveSensorModel model_;
  dds::Participant participant_;
  dds::Topic glove_topic_, status_topic_;
  dds::Writer<dds::GloveRawMsg> glove_;
  dds::Writer<dds::DaemonStatusMsg> status_;
  std::unique_ptr<dds::CommandServer> server_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

bool fresh(const dds::HandStateMsg& m) {
  return !m.stale && m.calibrated;
}

class CalibrateDaemon : public ::testing::Test {
 protected:
  void SetUp() override {
    domain_ = test_domain_id();
    motion_ = std::make_shared<FollowMotion>(0.8);
    sim::GloveSimConfig gc;
    gc.realtime_priority = 60;  // streams like hardware on a loaded machine
    gc.sensor_count = 22;
    gc.seed = kSeed;
    glove_ = std::make_unique<sim::SimGloveServer>(gc, motion_);
    link_ = (dir_.path() / "glove").string();
    glove_->serve_pty(link_);
    // Before: the factory defaults of the glove profile (a user who never calibrated).
    const auto profile =
        calib::load_glove_profile(HAPTICD_CONFIG_DIR "/calibration/cyberglove.ini");
    calib::Calibration factory = profile.factory(22, 8);
    factory.meta = {"nobody", "right", "hapticd-sim", "factory", "factory", "2026-12-15T00:00:00Z"};
    cal_path_ = (dir_.path() / "calibration.ini").string();
    calib::save_calibration(cal_path_, factory);
    old_text_ = read_file(cal_path_);
    use_profile("default-seven");

    dds::ParticipantConfig pc;
    pc.domain_id = domain_;
    pc.config = loopback_config();
    participant_ = std::make_unique<dds::Participant>(pc);
    hand_topic_.emplace(dds::make_topic<dds::HandStateMsg>(*participant_, dds::kHandStateTopic));
    status_topic_.emplace(dds::make_topic<dds::DaemonStatusMsg>(*participant_, dds::kStatusTopic));
    hand_reader_.emplace(*participant_, *hand_topic_, dds::qos_for_topic(dds::kHandStateTopic));
    status_reader_.emplace(*participant_, *status_topic_, dds::qos_for_topic(dds::kStatusTopic));
  }

  /// The poses the simulated user holds for "Pose i of n": those of a shipped profile, in order.
  void use_profile(const std::string& name) {
    poses_.clear();
    for (const auto& k :
         sim::load_pose_keyframes(HAPTICD_CONFIG_DIR "/poses/" + name + ".ini", 0.8, 3.0))
      poses_.push_back(k.angles_rad);
  }

  void start_daemon() {
    daemon_ = std::make_unique<ChildProcess>(
        HAPTICD_BIN_DIR "/hapticd",
        std::vector<std::string>{"--config", std::string(HAPTICD_CONFIG_DIR) + "/hapticd-sim.ini",
                                 "--set", "glove.device=" + link_, "--set",
                                 "glove.calibration_file=" + cal_path_, "--set",
                                 "glove.calibration_dir=" + state_dir(), "--set",
                                 "dds.domain_id=" + std::to_string(domain_)},
        std::vector<std::string>{}, daemon_err());
  }

  std::vector<std::string> tool_args(std::vector<std::string> extra) const {
    std::vector<std::string> a{
        "--user", "e2e", "--daemon", "--domain", std::to_string(domain_), "--dds-config",
        loopback_config(),
        // This user does the poses only (the "Pose i of n" lines), not the opposition touches.
        "--no-opposition"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }

  /// The daemon's state folder for calibrations handed over (glove.calibration_dir).
  std::string state_dir() const { return (dir_.path() / "state").string(); }
  /// The tool's per-user default folder ($XDG_CONFIG_HOME), never the real home's.
  std::string xdg_dir() const { return (dir_.path() / "xdg").string(); }

  void start_tool(const std::vector<std::string>& extra) {
    tool_ = std::make_unique<ChildProcess>(HAPTICD_BIN_DIR "/hapticd-calibrate", tool_args(extra),
                                           std::vector<std::string>{"XDG_CONFIG_HOME=" + xdg_dir()},
                                           tool_out());
  }

  /// Plays the compliant user until the tool exits (or `on_pose(i)` returns false): every
  /// "Pose i of n" prompt moves the hand into pose i. Returns the exit status, if any.
  template <typename OnPose>
  std::optional<int> follow_prompts(std::chrono::seconds timeout, OnPose on_pose) {
    const std::regex prompt(R"(^Pose ([0-9]+) of ([0-9]+), )");
    std::size_t seen = 0;  // lines handled
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      const auto rc = tool_->wait_exit(20ms);
      std::vector<std::string> lines;
      {
        std::istringstream in(read_file(tool_out()));
        std::string line;
        while (std::getline(in, line))
          lines.push_back(line);
      }
      // Only whole lines: the last one may still be being written when the tool runs.
      const std::size_t whole = rc ? lines.size() : (lines.empty() ? 0 : lines.size() - 1);
      for (; seen < whole; ++seen) {
        std::smatch m;
        if (!std::regex_search(lines[seen], m, prompt)) continue;
        const auto i = static_cast<std::size_t>(std::stoi(m[1].str()));
        if (i >= 1 && i <= poses_.size()) motion_->go_to(poses_[i - 1]);
        if (!on_pose(static_cast<int>(i))) return std::nullopt;
      }
      if (rc) return rc;
    }
    return std::nullopt;
  }

  template <typename Pred>
  std::optional<dds::HandStateMsg> hand_state(Pred pred, std::chrono::milliseconds timeout) {
    return hapticd::test::newest_matching(*hand_reader_, pred, timeout);
  }

  /// The calibrated angles averaged over `span` of fresh hand states (about span x 100 glove
  /// records): the +/-2 counts of simulated noise average out, what is left is the calibration's
  /// error (and the deadband's hold of at most 1 count).
  std::optional<std::array<double, hand::kMaxSensors>> mean_angles(std::chrono::milliseconds span) {
    std::array<double, hand::kMaxSensors> sum{};
    int n = 0;
    const auto end = std::chrono::steady_clock::now() + span;
    while (std::chrono::steady_clock::now() < end) {
      if (!hand_reader_->wait(20ms)) continue;
      hand_reader_->take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
        if (!fresh(m)) return;
        for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
          sum[i] += m.sensor_angles_rad[i];
        ++n;
      });
    }
    if (n < 10) return std::nullopt;
    for (double& v : sum)
      v /= n;
    return sum;
  }

  /// The newest daemon status satisfying pred (calibration file, calibrated flag).
  template <typename Pred>
  std::optional<std::pair<std::string, bool>> status(Pred pred, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    std::optional<std::pair<std::string, bool>> last;
    while (std::chrono::steady_clock::now() < end) {
      if (status_reader_->wait(50ms)) {
        status_reader_->take([&](const dds::DaemonStatusMsg& m, const dds_sample_info_t&) {
          last = std::make_pair(std::string(m.calibration_file ? m.calibration_file : ""),
                                static_cast<bool>(m.calibrated));
        });
      }
      if (last && pred(*last)) return last;
    }
    return std::nullopt;
  }

  std::string daemon_err() const { return (dir_.path() / "hapticd.err").string(); }
  std::string tool_out() const { return (dir_.path() / "calibrate.out").string(); }
  std::string logs() const {
    return "--- hapticd-calibrate:\n" + read_file(tool_out()) + "--- hapticd:\n" +
           read_file(daemon_err());
  }

  /// The tool's output `out` gives `reason` and says nothing was saved; the file in force before
  /// is untouched.
  void expect_nothing_saved(const std::string& out, const std::string& reason) const {
    EXPECT_NE(out.find(reason), std::string::npos) << out;
    EXPECT_NE(out.find("Nothing was saved."), std::string::npos) << out;
    EXPECT_EQ(read_file(cal_path_), old_text_);
  }

  /// A two-pose calibration saved to `new_path` and handed to a FakeDaemon (which answers the
  /// commands or not), which never takes it: the tool must end within 60 s with 4 (saved, not in
  /// force), the file saved this user's. `out`: the tool's output.
  void hand_off_to_fake(bool serve_commands, const std::string& new_path, std::string& out) {
    use_profile("vendor-two-pose");
    FakeDaemon fake(domain_, motion_, cal_path_, serve_commands);
    start_tool({"--profile", "vendor-two-pose", "--out", new_path, "--no-data-timeout",
                kLoadedMachineTimeout});
    const auto rc = follow_prompts(60s, [](int) { return true; });
    ASSERT_TRUE(rc.has_value()) << logs();
    EXPECT_EQ(*rc, 4) << logs();
    out = read_file(tool_out());
    EXPECT_EQ(calib::load_calibration(new_path).meta.user, "e2e");
  }

  TempDir dir_;
  std::uint32_t domain_ = 0;
  std::shared_ptr<FollowMotion> motion_;
  std::unique_ptr<sim::SimGloveServer> glove_;
  std::string link_, cal_path_, old_text_;
  std::vector<hand::SensorAngles> poses_;
  std::unique_ptr<dds::Participant> participant_;
  std::optional<dds::Topic> hand_topic_, status_topic_;
  std::optional<dds::Reader<dds::HandStateMsg>> hand_reader_;
  std::optional<dds::Reader<dds::DaemonStatusMsg>> status_reader_;
  std::unique_ptr<ChildProcess> daemon_;
  std::unique_ptr<ChildProcess> tool_;
};

TEST_F(CalibrateDaemon, CompliantUserCalibratesTheRunningDaemonWithoutARestart) {
  const hand::SensorAngles known = known_pose();
  motion_->go_to(known);
  start_daemon();
  // Before: factory defaults, so the known pose reads far off.
  ASSERT_TRUE(hand_state(fresh, 10s).has_value()) << logs();
  std::this_thread::sleep_for(1s);  // the hand has arrived in the known pose
  const auto before_held = mean_angles(1s);
  ASSERT_TRUE(before_held.has_value()) << logs();
  const double err_before = max_error(before_held->data(), known);

  const std::string new_path = (dir_.path() / "e2e-right.ini").string();
  start_tool({"--out", new_path, "--no-data-timeout", kLoadedMachineTimeout});
  const auto rc = follow_prompts(150s, [](int) { return true; });
  ASSERT_TRUE(rc.has_value()) << "hapticd-calibrate did not finish\n" << logs();
  ASSERT_EQ(*rc, 0) << logs();
  const std::string out = read_file(tool_out());
  EXPECT_NE(out.find("Pose 7 of 7"), std::string::npos) << out;
  const auto done = out.find("Calibration done in ");
  ASSERT_NE(done, std::string::npos) << out;
  std::printf("%s\n", out.substr(done, out.find('\n', done) - done).c_str());
  EXPECT_NE(out.find("Saved to " + new_path), std::string::npos) << out;
  // Handed over by content: the daemon wrote its own copy under its state folder, for this user
  // and hand, and switched to that.
  const std::string daemon_path = state_dir() + "/e2e-right.ini";
  EXPECT_NE(
      out.find("hapticd switched to the new calibration: calibration in force: " + daemon_path),
      std::string::npos)
      << out;
  EXPECT_EQ(read_file(daemon_path), read_file(new_path));
  // The new file: this user's, solved from the daemon's glove; the old one untouched.
  const calib::Calibration cal = calib::load_calibration(new_path);
  EXPECT_EQ(cal.meta.user, "e2e");
  EXPECT_EQ(cal.meta.profile, "default-seven");
  EXPECT_EQ(cal.meta.glove, "hapticd-sim");  // taken from the daemon's calibration in force
  EXPECT_EQ(cal.sensor_count, 22);
  EXPECT_EQ(read_file(cal_path_), old_text_);

  // The daemon switched without a restart: status names the new file, the known pose reads true.
  const auto st = status(
      [&](const std::pair<std::string, bool>& s) { return s.first == daemon_path && s.second; },
      5s);
  EXPECT_TRUE(st.has_value()) << logs();
  motion_->go_to(known);
  std::this_thread::sleep_for(1500ms);
  const auto after = mean_angles(1s);
  ASSERT_TRUE(after.has_value()) << logs();
  Sensor worst = Sensor::kThumbRotation;
  const double err_after = max_error(after->data(), known, &worst);
  std::printf(
      "known pose, largest sensor error: factory %.1f deg, after calibration %.1f deg (%s)\n",
      err_before / kDeg, err_after / kDeg, std::string(hand::sensor_name(worst)).c_str());
  EXPECT_GT(err_before, 10.0 * kDeg) << "the factory calibration should be visibly wrong";
  EXPECT_LT(err_after, 3.0 * kDeg) << hand::sensor_name(worst) << "\n" << logs();
  EXPECT_FALSE(daemon_->wait_exit(0ms).has_value()) << "the daemon must not have restarted";

  // A refused file keeps the new calibration in force.
  const std::string bad = dir_.write("truncated.ini", "[calibration]\nformat = 1\n");
  dds::CommandClient client(*participant_);
  const auto reply = client.call(dds::kCmdSetCalibrationFile, bad, 5s);
  ASSERT_TRUE(reply.has_value()) << logs();
  EXPECT_FALSE(reply->ok);
  EXPECT_NE(reply->message.find("calibration in force stays"), std::string::npos) << reply->message;
  std::this_thread::sleep_for(300ms);
  const auto kept = mean_angles(1s);
  ASSERT_TRUE(kept.has_value());
  EXPECT_LT(max_error(kept->data(), known), 3.0 * kDeg);
  const auto st2 = client.call(dds::kCmdStatus, "", 5s);
  ASSERT_TRUE(st2.has_value());
  const auto status = nlohmann::json::parse(st2->message, nullptr, false);
  ASSERT_TRUE(status.is_object()) << st2->message;
  EXPECT_EQ(status.value("calibration_file", ""), daemon_path) << st2->message;
}

TEST_F(CalibrateDaemon, WithoutOutTheDaemonKeepsItUnderItsStateFolderAndTheUserGetsACopy) {
  // The short vendor-style profile: flat, then the OK sign (the index finger's two-point fit).
  use_profile("vendor-two-pose");
  // In force before: somebody else's calibration (every gain 1.5 x this glove's factory gain).
  {
    calib::Calibration other = calib::load_calibration(cal_path_);
    for (double& g : other.gain_rad_per_count)
      g *= 1.5;
    other.meta.user = "somebody";
    calib::save_calibration(cal_path_, other);
    old_text_ = read_file(cal_path_);
  }
  const hand::SensorAngles known = known_pose();
  motion_->go_to(known);
  start_daemon();
  ASSERT_TRUE(hand_state(fresh, 10s).has_value()) << logs();
  std::this_thread::sleep_for(1s);
  const auto before = mean_angles(1s);
  ASSERT_TRUE(before.has_value()) << logs();

  start_tool({"--profile", "vendor-two-pose", "--no-data-timeout", kLoadedMachineTimeout});
  const auto rc = follow_prompts(60s, [](int) { return true; });
  ASSERT_TRUE(rc.has_value()) << "hapticd-calibrate did not finish\n" << logs();
  ASSERT_EQ(*rc, 0) << logs();
  const std::string out = read_file(tool_out());
  // The user's own copy where calibrations go without --daemon; the daemon's under its state
  // folder; the file the daemon started with untouched (the tool never writes the daemon's files).
  EXPECT_NE(out.find("Saved to " + xdg_dir() + "/hapticd/calibration/e2e-right-"),
            std::string::npos)
      << out;
  const std::string daemon_path = state_dir() + "/e2e-right.ini";
  EXPECT_NE(
      out.find("hapticd switched to the new calibration: calibration in force: " + daemon_path),
      std::string::npos)
      << out;
  const calib::Calibration cal = calib::load_calibration(daemon_path);
  EXPECT_EQ(cal.meta.user, "e2e");
  EXPECT_EQ(cal.meta.profile, "vendor-two-pose");
  EXPECT_EQ(read_file(cal_path_), old_text_);

  motion_->go_to(known);
  std::this_thread::sleep_for(1500ms);
  const auto after = mean_angles(1s);
  ASSERT_TRUE(after.has_value()) << logs();
  for (Sensor s : {Sensor::kIndexMp, Sensor::kIndexPip, Sensor::kIndexDip}) {
    const auto i = static_cast<std::size_t>(s);
    std::printf("%s: before %.1f deg off, after the two-pose calibration %.1f deg off\n",
                std::string(hand::sensor_name(s)).c_str(), ((*before)[i] - known[i]) / kDeg,
                ((*after)[i] - known[i]) / kDeg);
    EXPECT_GT(std::abs((*before)[i] - known[i]), 5.0 * kDeg) << hand::sensor_name(s);
    EXPECT_NEAR((*after)[i], known[i], 3.0 * kDeg) << hand::sensor_name(s);
  }
  EXPECT_FALSE(daemon_->wait_exit(0ms).has_value()) << "the daemon must not have restarted";
}

TEST_F(CalibrateDaemon, DaemonKilledMidCaptureFailsAndLeavesTheOldFile) {
  motion_->go_to(poses_[0]);
  start_daemon();
  ASSERT_TRUE(hand_state(fresh, 10s).has_value()) << logs();
  // No --out: the tool would save its copy under XDG_CONFIG_HOME and hand it to the daemon.
  start_tool({});
  std::optional<std::chrono::steady_clock::time_point> killed;
  const auto rc0 = follow_prompts(60s, [&](int pose) {
    if (pose < 2) return true;
    daemon_->signal(SIGKILL);
    killed = std::chrono::steady_clock::now();
    return false;
  });
  ASSERT_FALSE(rc0.has_value()) << "the tool ended before pose 2\n" << logs();
  ASSERT_TRUE(killed.has_value()) << logs();
  ASSERT_TRUE(daemon_->wait_exit(2s).has_value());
  // The tool notices within its no-data timeout (5 s, the default).
  const auto rc = tool_->wait_exit(15s);
  ASSERT_TRUE(rc.has_value()) << "hapticd-calibrate hangs after the daemon died\n" << logs();
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - *killed).count();
  EXPECT_EQ(*rc, 3) << logs();
  EXPECT_LT(took, 12.0);
  const std::string out = read_file(tool_out());
  // Nothing saved, the old file intact (expect_nothing_saved), and no temporary left beside it.
  expect_nothing_saved(
      out, "hapticd stopped sending glove data (no glove record from hapticd for 5.0 s");
  EXPECT_EQ(out.find("Saved to"), std::string::npos) << out;
  for (const auto& e : fs::directory_iterator(dir_.path())) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(name == "glove" || name == "calibration.ini" || name == "hapticd.err" ||
                name == "calibrate.out")
        << "unexpected file " << name;
  }
}

TEST_F(CalibrateDaemon, DaemonWithoutItsGloveIsToldApartFromNoDaemon) {
  glove_->unplug();  // the daemon runs, its serial driver finds no glove
  start_daemon();
  ASSERT_TRUE(status([](const std::pair<std::string, bool>&) { return true; }, 10s).has_value())
      << logs();
  start_tool({"--connect-timeout", "2"});
  const auto rc = tool_->wait_exit(15s);
  ASSERT_TRUE(rc.has_value()) << "hapticd-calibrate hangs without a glove\n" << logs();
  EXPECT_EQ(*rc, 3);
  expect_nothing_saved(read_file(tool_out()), "hapticd is running on DDS domain " +
                                                  std::to_string(domain_) +
                                                  " but sent no glove record within 2.0 s");
}

TEST_F(CalibrateDaemon, ARefusedHandOffIsReportedAndTheFileKept) {
  const std::string new_path = (dir_.path() / "e2e-right.ini").string();
  std::string out;
  ASSERT_NO_FATAL_FAILURE(hand_off_to_fake(/*serve_commands=*/true, new_path, out));
  EXPECT_NE(out.find("Saved to " + new_path), std::string::npos) << out;
  EXPECT_NE(out.find("hapticd refused the new calibration: calibration in force stays: refused by "
                     "the test"),
            std::string::npos)
      << out;
  EXPECT_EQ(read_file(cal_path_), old_text_);
}

TEST_F(CalibrateDaemon, AnUnansweredHandOffIsReportedWithTheWayToLoadTheFile) {
  const std::string new_path = (dir_.path() / "e2e-right.ini").string();
  std::string out;
  ASSERT_NO_FATAL_FAILURE(hand_off_to_fake(/*serve_commands=*/false, new_path, out));
  EXPECT_NE(out.find("hapticd did not answer set_calibration within 5 seconds; the file is "
                     "saved: " +
                     new_path),
            std::string::npos)
      << out;
}

// --hand against the daemon's glove: a daemon whose glove said left (hapticd/status glove_hand)
// is refused when --hand says right (the default), naming both, before anything is saved (at
// connect, or at the first sample when the status comes later).
TEST_F(CalibrateDaemon, ADaemonWhoseGloveIsTheOtherHandIsRefusedBeforeThePoses) {
  FakeDaemon fake(domain_, motion_, cal_path_, /*serve_commands=*/true, "left");
  start_tool({"--connect-timeout", "5"});
  const auto rc = tool_->wait_exit(scaled(20s));
  ASSERT_TRUE(rc.has_value()) << logs();
  EXPECT_EQ(*rc, 3) << logs();
  expect_nothing_saved(read_file(tool_out()),
                       "hapticd's glove is a left glove (its ?R answer, in hapticd/status), but "
                       "--hand right calibrates the right hand: give --hand left");
}

TEST_F(CalibrateDaemon, NoDaemonIsReportedWithinTheConnectTimeout) {
  const auto t0 = std::chrono::steady_clock::now();
  start_tool({"--connect-timeout", "1.5"});
  const auto rc = tool_->wait_exit(10s);
  ASSERT_TRUE(rc.has_value()) << "hapticd-calibrate hangs without a daemon\n" << logs();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 6s);
  EXPECT_EQ(*rc, 3);
  expect_nothing_saved(read_file(tool_out()), "no hapticd found on DDS domain " +
                                                  std::to_string(domain_) + " within 1.5 s");
}

}  // namespace
}  // namespace hapticd::test
