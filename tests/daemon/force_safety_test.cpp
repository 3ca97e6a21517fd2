// The force safety of the daemon as it is built: the servo tick (servo.cpp) with the force stage
// that build_modules() makes from config/force_control.ini and the device profiles (modules.cpp:
// the real force::ForceController behind its adapter), on fake glove, hand, touch and devices and
// a clock of the test's own. Each check in config/force_control.ini fires from what the tick feeds
// the force stage: a silent glove, a frozen wrist tracker, an overrun streak, a device in error, a
// non-finite input; and the wrist passivity port keeps a delayed (active) wall from giving the
// user energy. Every fault's zero force is bounded from the last good sample
// (docs/FORCE_CONTROL.md, "Faults").
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "dds_bridge.hpp"
#include "glove_feeder.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/force_control/settings.hpp"
#include "modules.hpp"
#include "servo.hpp"
#include "servo_fakes.hpp"
#include "time_scale.hpp"

namespace hapticd::daemon {
namespace {

constexpr std::uint64_t kMs = 1'000'000;
constexpr std::uint64_t kRecordPeriodNs = 10 * kMs;  // the CyberGlove's 100 Hz
constexpr std::uint64_t kBoundSlackNs = 10 * kMs;    // zero within detection time + 10 ms

std::string config_text(const std::string& settings_file) {
  return "[wrist]\nkind = sim\nprofile = devices/cyberforce.ini\n"
         "[fingers]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
         "[force]\nsettings_file = " +
         settings_file + "\n";
}

struct Rig;

struct OkSensor final : SensorStage {
  bool apply(const GloveInput& /*in*/, hand::SensorAngles& out) noexcept override {
    out.fill(0.0);
    return true;
  }
};

// Every fingertip on the wrist, the back of each fingertip facing `dorsal`.
struct TipsOnWrist final : HandStage {
  explicit TipsOnWrist(const Rig& r) : rig(r) {}
  void update(const hand::SensorAngles& /*m*/, const Eigen::Isometry3d& wrist,
              HandOutput& out) noexcept override;
  const Rig& rig;
};

// A floor at z = floor_z of the given stiffness under the index fingertip, which it sees
// `delay_ticks` ticks late (a delay makes the rendered wall active).
struct Floor final : TouchStage {
  explicit Floor(const Rig& r) : rig(r) {}
  void update(const HandOutput& hand, TouchOutput& out) noexcept override;
  const Rig& rig;
  std::array<double, 64> z_history{};
  std::size_t n = 0;
};

struct Wrist final : test::RecordingWrist {
  explicit Wrist(const Rig& r) : rig(r) {}
  DeviceStatus read_pose(WristSample& w) noexcept override;
  const Rig& rig;
  Eigen::Vector3d position_m{0.0, 0.3, 0.2};
  std::uint64_t frozen_time_ns = 0;  ///< 0: each sample is taken at the tick's time
};

using Fingers = test::RecordingFingers;

struct Rig {
  explicit Rig(const std::string& settings_file = "force_control.ini") : wrist(*this) {
    const auto cfg =
        parse_config(config_text(settings_file), "force_safety_test.ini", HAPTICD_CONFIG_DIR);
    settings = force::load_settings(cfg.force.settings_file);
    ModuleSet m = build_modules(cfg);
    ServoStages st;
    st.sensor = std::make_unique<OkSensor>();
    st.hand = std::make_unique<TipsOnWrist>(*this);
    st.touch = std::make_unique<Floor>(*this);
    st.force = std::move(m.force);
    st.wrist = &wrist;
    st.fingers = &fingers;
    ServoParams p;
    p.stale_timeout_ns = std::uint64_t{cfg.loop.stale_timeout_ms} * kMs;
    p.fault_ramp_s = m.fault_ramp_s;
    servo = std::make_unique<Servo>(std::move(st), glove, p, kMs);
  }

  void record() {
    GloveInput in;
    in.host_time_ns = t;
    in.seq = ++seq;
    in.sensor_count = 22;
    in.health = glove_health;
    in.records = seq;
    glove.write(in);
    last_record_ns = t;
  }
  /// One tick at t (a glove record first when one is due), then t += 1 ms.
  void tick() {
    if (glove_streams && (seq == 0 || t - last_record_ns >= kRecordPeriodNs)) record();
    servo->tick(t, overrun_streak);
    t += kMs;
  }
  [[nodiscard]] bool zero_out() const {
    for (double v : wrist.force_n) {
      if (v != 0.0) return false;
    }
    for (double v : fingers.tension_n) {
      if (v != 0.0) return false;
    }
    return true;
  }
  [[nodiscard]] std::string fault() {
    ServoStatus s;
    while (servo->status(s)) {
    }
    (void)servo->status(s);
    last_status_ = s.ticks != 0 ? s : last_status_;
    return last_status_.force_fault;
  }
  /// Forces on, the index fingertip away from the floor until they are in force, then pressed
  /// 2 mm into it (500 N/m: 1 N on the index tendon and at the wrist).
  void press_with_forces_on() {
    servo->request_forces(true);
    floor_z = wrist.position_m.z() - 0.01;
    for (int i = 0; i < 700; ++i)
      tick();
    floor_z = wrist.position_m.z() + 0.002;
    for (int i = 0; i < 100; ++i)
      tick();
    ASSERT_NEAR(fingers.tension_n[1], 1.0, 1e-6);
    ASSERT_NEAR(wrist.force_n[2], 1.0, 1e-6);
    ASSERT_EQ(fault(), std::string("none"));
  }
  /// Ticks until the output is all zero (at most `limit_ns`); the time of that tick.
  std::uint64_t ticks_until_zero(std::uint64_t limit_ns) {
    const std::uint64_t end = t + limit_ns;
    while (t < end) {
      const std::uint64_t at = t;
      tick();
      if (zero_out()) return at;
    }
    return std::numeric_limits<std::uint64_t>::max();
  }

  force::Settings settings;
  TripleBuffer<GloveInput> glove;
  Wrist wrist;
  Fingers fingers;
  std::unique_ptr<Servo> servo;
  std::uint64_t t = 1'000 * kMs;
  std::uint64_t seq = 0;
  std::uint64_t last_record_ns = 0;
  bool glove_streams = true;
  DeviceHealth glove_health = DeviceHealth::kOk;
  std::uint32_t overrun_streak = 0;
  double floor_z = -1.0;
  double stiffness_n_per_m = 500.0;
  std::size_t delay_ticks = 0;
  Eigen::Vector3d dorsal{0.0, 0.0, 1.0};

 private:
  ServoStatus last_status_{};
};

void TipsOnWrist::update(const hand::SensorAngles& /*m*/, const Eigen::Isometry3d& wrist,
                         HandOutput& out) noexcept {
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    const Eigen::Vector3d p = wrist.translation();
    out.pose.fingertips_world_m[f] = {p.x() + 0.02 * static_cast<double>(f), p.y(), p.z()};
    out.pose.fingertip_dorsal_world[f] = rig.dorsal;
  }
}

void Floor::update(const HandOutput& hand, TouchOutput& out) noexcept {
  z_history[n % z_history.size()] = hand.pose.fingertips_world_m[1][2];
  const std::size_t back = std::min(rig.delay_ticks, std::min(n, z_history.size() - 1));
  const double z = z_history[(n - back) % z_history.size()];
  ++n;
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    auto& c = out.fingers[f];
    c.tracked_m = hand.pose.fingertips_world_m[f];
    c.proxy_m = c.tracked_m;
    c.in_contact = false;
    c.stiffness_n_per_m = rig.stiffness_n_per_m;
    c.damping_n_s_per_m = 0.0;
  }
  auto& index = out.fingers[1];
  index.tracked_m[2] = z;
  index.proxy_m[2] = std::max(z, rig.floor_z);
  index.in_contact = z < rig.floor_z;
}

DeviceStatus Wrist::read_pose(WristSample& w) noexcept {
  w.pose = Eigen::Isometry3d::Identity();
  w.pose.translation() = position_m;
  w.time_ns = frozen_time_ns != 0 ? frozen_time_ns : rig.t;
  return DeviceStatus::kOk;
}

TEST(ForceSafety, ASilentGloveZeroesTheForceWithinItsDetectionTimeOfTheLastRecord) {
  Rig r;
  r.press_with_forces_on();
  r.glove_streams = false;  // the glove falls silent after its last record
  const std::uint64_t last = r.last_record_ns;
  const std::uint64_t zero_at = r.ticks_until_zero(500 * kMs);
  const auto detection_ns = static_cast<std::uint64_t>(r.settings.stale_input_s * 1e9);
  EXPECT_LE(detection_ns, 5 * kRecordPeriodNs);  // the documented default: 5 record periods
  EXPECT_LE(zero_at - last, detection_ns + kBoundSlackNs);
  EXPECT_GT(zero_at - last, detection_ns);  // not before the detection time
  EXPECT_EQ(r.fault(), std::string("stale_input"));
  // Back: forces re-arm by themselves; they wait for the finger to leave the surface (no kick
  // out of it), then ramp in.
  r.glove_streams = true;
  for (int i = 0; i < 100; ++i)
    r.tick();
  EXPECT_EQ(r.fault(), std::string("none"));
  EXPECT_EQ(r.fingers.tension_n[1], 0.0);
  r.press_with_forces_on();
}

// The daemon times each fault episode itself (hapticd/fault): the force stage's last good input
// and the servo's first all-zero command, one episode each, in order, whatever the subscribers.
TEST(ForceSafety, EachFaultEpisodeIsTimedFromItsLastGoodInputToTheFirstZeroCommand) {
  Rig r;
  r.press_with_forces_on();
  FaultEpisode e;
  EXPECT_FALSE(r.servo->take_fault(e));  // no fault yet
  // 1. The glove falls silent: from its last record (the sample time the tick handed on).
  r.glove_streams = false;
  const std::uint64_t last = r.last_record_ns;
  const std::uint64_t zero_at = r.ticks_until_zero(500 * kMs);
  ASSERT_TRUE(r.servo->take_fault(e));
  EXPECT_EQ(e.reason, force::FaultReason::kStaleInput);
  EXPECT_EQ(e.input_ns, last);
  EXPECT_EQ(e.zero_ns, zero_at);
  EXPECT_GT(e.latch_ns, last);
  EXPECT_LE(e.latch_ns, e.zero_ns);
  EXPECT_LT(e.fault_time_ns, e.latch_ns);
  const auto detection_ns = static_cast<std::uint64_t>(r.settings.stale_input_s * 1e9);
  EXPECT_EQ(e.bound_ns, detection_ns + kBoundSlackNs);
  EXPECT_NEAR(e.force_n, 1.0, 0.05);  // the 1 N it ramped down from
  dds::FaultEvent ev = to_fault_event(e, r.servo->faults_dropped());
  EXPECT_EQ(ev.reason, "stale_input");
  EXPECT_EQ(ev.input, "glove");
  EXPECT_EQ(ev.last_input_time_ns, last);
  EXPECT_DOUBLE_EQ(ev.last_record_to_zero_ms, static_cast<double>(zero_at - last) * 1e-6);
  EXPECT_DOUBLE_EQ(ev.latch_to_zero_ms, static_cast<double>(zero_at - e.latch_ns) * 1e-6);
  EXPECT_DOUBLE_EQ(ev.bound_ms, static_cast<double>(detection_ns + kBoundSlackNs) * 1e-6);
  EXPECT_TRUE(ev.within_bound);
  EXPECT_EQ(ev.dropped, 0u);
  for (int i = 0; i < 50; ++i)
    r.tick();
  EXPECT_FALSE(r.servo->take_fault(e));  // one event per episode, not one per zero tick
  const std::uint64_t first_seq = e.seq;

  // 2. Back, forces on again; then the wrist tracker freezes: from its last sample.
  r.glove_streams = true;
  for (int i = 0; i < 100; ++i)
    r.tick();
  r.press_with_forces_on();
  r.wrist.frozen_time_ns = r.t - kMs;
  const std::uint64_t wrist_zero = r.ticks_until_zero(500 * kMs);
  ASSERT_TRUE(r.servo->take_fault(e));
  EXPECT_EQ(e.seq, first_seq + 1);
  EXPECT_EQ(e.reason, force::FaultReason::kStaleWrist);
  EXPECT_EQ(e.input_ns, r.wrist.frozen_time_ns);
  EXPECT_EQ(e.zero_ns, wrist_zero);
  ev = to_fault_event(e, 0);
  EXPECT_EQ(ev.input, "wrist");
  EXPECT_TRUE(ev.within_bound);
  // 3. An episode that never reached zero is over its bound, whatever its times say.
  e.zero_ns = 0;
  ev = to_fault_event(e, 0);
  EXPECT_FALSE(ev.within_bound);
  EXPECT_LT(ev.last_record_to_zero_ms, 0.0);
}

/// From this tick on, the force reaches zero within one fault ramp (plus `slack_ns`), and the
/// controller's fault is `fault`.
void expect_zero_within_the_ramp(Rig& r, const std::string& fault, std::uint64_t slack_ns = 0) {
  const std::uint64_t first = r.t;
  const std::uint64_t zero_at = r.ticks_until_zero(500 * kMs);
  EXPECT_LE(zero_at - first, static_cast<std::uint64_t>(r.settings.fault_ramp_s * 1e9) + slack_ns)
      << fault;
  EXPECT_EQ(r.fault(), fault);
}

TEST(ForceSafety, AGloveInErrorZeroesTheForceWithinTheFaultRamp) {
  Rig r;
  r.press_with_forces_on();
  r.glove_health = DeviceHealth::kError;  // the session reconnects
  r.record();
  expect_zero_within_the_ramp(r, "glove_error");
}

TEST(ForceSafety, AFrozenWristTrackerZeroesTheForceWithinItsDetectionTimeOfTheLastSample) {
  Rig r;
  r.press_with_forces_on();
  // The CyberForce keeps answering, with its last sample: its tracking has stopped.
  r.wrist.frozen_time_ns = r.t - kMs;
  const std::uint64_t last = r.wrist.frozen_time_ns;
  const std::uint64_t zero_at = r.ticks_until_zero(500 * kMs);
  const auto detection_ns = static_cast<std::uint64_t>(r.settings.wrist_stale_input_s * 1e9);
  EXPECT_LE(zero_at - last, detection_ns + kBoundSlackNs);
  EXPECT_EQ(r.fault(), std::string("stale_wrist"));
}

TEST(ForceSafety, AnOverrunStreakZeroesTheForceWithinTheFaultRamp) {
  Rig r;
  r.press_with_forces_on();
  r.overrun_streak = r.settings.overrun_streak_limit;
  expect_zero_within_the_ramp(r, "overrun_streak");
}

TEST(ForceSafety, ADeviceInErrorZeroesTheForceWithinTheFaultRamp) {
  for (const bool wrist : {true, false}) {
    Rig r;
    r.press_with_forces_on();
    // In its error state, though its calls still return ok.
    (wrist ? r.wrist.health_state : r.fingers.health_state) = DeviceHealth::kError;
    expect_zero_within_the_ramp(r, wrist ? "wrist_device_error" : "finger_device_error");
  }
  // A failed write is the device's fault too, from the next tick.
  Rig r;
  r.press_with_forces_on();
  r.wrist.write_status = DeviceStatus::kError;
  expect_zero_within_the_ramp(r, "wrist_device_error", kMs);
}

TEST(ForceSafety, ANonFiniteWristPoseIsANonFiniteInput) {
  Rig r;
  r.press_with_forces_on();
  r.wrist.position_m.x() = std::numeric_limits<double>::quiet_NaN();
  expect_zero_within_the_ramp(r, "non_finite_input");
}

// A wrist tracked faster than max_speed_m_s (5 m/s): the wrist velocity the adapter differentiates
// from the tracked positions is an input out of range.
TEST(ForceSafety, AWristTrackedTooFastIsAnInputOutOfRange) {
  Rig r;
  r.press_with_forces_on();
  const std::uint64_t first = r.t;
  std::uint64_t zero_at = std::numeric_limits<std::uint64_t>::max();
  for (int i = 0; i < 500 && zero_at == std::numeric_limits<std::uint64_t>::max(); ++i) {
    r.wrist.position_m.x() += 0.010;  // 10 mm per 1 ms tick: 10 m/s
    const std::uint64_t at = r.t;
    r.tick();
    if (r.zero_out()) zero_at = at;
  }
  EXPECT_LE(zero_at - first, static_cast<std::uint64_t>(r.settings.fault_ramp_s * 1e9));
  EXPECT_EQ(r.fault(), std::string("input_out_of_range"));
}

// The delayed stiff wall: the user (0.5 kg at the wrist, pushing down with 2 N) falls onto a floor
// 1 cm below and bounces on it. The touch stage sees the fingertip 10 ms late, so the wall the
// force stage renders is active: a spring that pushes back from where the hand was. Over the run,
// the work the wrist port does on the user (sum of f . dx over the held periods) is what the wall
// gave: a passive wall gives none. Returns it (J), and the largest upward speed seen (m/s).
std::pair<double, double> wrist_work_on_a_delayed_wall(Rig& r) {
  r.dorsal = {1.0, 0.0, 0.0};   // tendons across the push: only the wrist port renders the wall
  r.stiffness_n_per_m = 1.0e4;  // clamped to the device's limit (800 N/m)
  r.servo->request_forces(true);
  r.floor_z = r.wrist.position_m.z() - 0.01;
  for (int i = 0; i < 700; ++i)
    r.tick();
  r.delay_ticks = 10;
  constexpr double kMass_kg = 0.5;
  constexpr double kUserForce_n = -2.0;
  constexpr double kDt_s = 1e-3;
  double v = 0.0;
  double work_j = 0.0;
  double max_up_m_s = 0.0;
  for (int i = 0; i < 4000; ++i) {
    r.tick();  // writes the force held over the next period
    const double f = r.wrist.force_n[2];
    v += (f + kUserForce_n) / kMass_kg * kDt_s;
    const double dz = v * kDt_s;
    work_j += f * dz;
    r.wrist.position_m.z() += dz;
    max_up_m_s = std::max(max_up_m_s, v);
  }
  EXPECT_EQ(r.fault(), std::string("none"));
  return {work_j, max_up_m_s};
}

/// config/force_control.ini with each `from` replaced by its `to`, loaded into a Rig.
std::unique_ptr<Rig> rig_with_settings(
    const std::vector<std::pair<std::string, std::string>>& edits) {
  std::ifstream in(HAPTICD_CONFIG_DIR "/force_control.ini");
  std::stringstream text;
  text << in.rdbuf();
  std::string ini = text.str();
  for (const auto& [from, to] : edits) {
    const auto at = ini.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) ini.replace(at, from.size(), to);
  }
  const auto dir = std::filesystem::temp_directory_path() /
                   ("hapticd-force-safety-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = (dir / "force_control.ini").string();
  std::ofstream(path) << ini;
  auto rig = std::make_unique<Rig>(path);
  std::filesystem::remove_all(dir);
  return rig;
}

TEST(ForceSafety, WristPassivityKeepsADelayedStiffWallFromGivingEnergy) {
  // The wall's bounces heat the CyberForce: with [thermal]'s 2 s its fold-back to the continuous
  // rating would cap them and hide what the wall does. A 60 s time constant leaves the passivity
  // controller alone between the wall and the user.
  const std::pair<std::string, std::string> cool{"wrist_time_constant_s = 2.0",
                                                 "wrist_time_constant_s = 60.0"};
  const auto on = rig_with_settings({cool});
  Rig& r = *on;
  ASSERT_TRUE(r.settings.passivity.enabled);
  ASSERT_EQ(r.settings.thermal.wrist_time_constant_s, 60.0);
  const auto [work_j, max_up] = wrist_work_on_a_delayed_wall(r);
  // Passive: the wall gives back no more than it took, up to the observer's one-period
  // prediction error (well under a millijoule here).
  EXPECT_LE(work_j, 1e-3) << "max upward speed " << max_up;

  // The test's own control: the same wall without the passivity controller gives energy.
  const auto off_rig = rig_with_settings({cool, {"enabled = true", "enabled = false"}});
  Rig& off = *off_rig;
  ASSERT_FALSE(off.settings.passivity.enabled);
  const auto [active_work_j, active_max_up] = wrist_work_on_a_delayed_wall(off);
  EXPECT_GT(active_work_j, 0.02) << "max upward speed " << active_max_up;
  std::printf("delayed wall: the wrist port gave %.4f J with passivity, %.4f J without\n", work_j,
              active_work_j);
}

// A slow tick in the real loop (run()) is an overrun; a streak of them is the controller's fault.
// Until `press`, nothing touched (so the forces arm), then the index fingertip pressed 2 mm into a
// surface (a force to see), then `slow`: every tick takes 2.5 periods.
struct SlowTouch final : TouchStage {
  void update(const HandOutput& /*hand*/, TouchOutput& out) noexcept override {
    out = TouchOutput{};
    for (auto& c : out.fingers)
      c.stiffness_n_per_m = 500.0;
    if (press.load()) {
      out.fingers[1].proxy_m[2] = 0.002;
      out.fingers[1].in_contact = true;
    }
    if (slow.load()) std::this_thread::sleep_for(std::chrono::microseconds(2500));
  }
  std::atomic<bool> press{false};
  std::atomic<bool> slow{false};
};

struct DorsalUp final : HandStage {
  void update(const hand::SensorAngles& /*m*/, const Eigen::Isometry3d& /*wrist*/,
              HandOutput& out) noexcept override {
    for (auto& d : out.pose.fingertip_dorsal_world)
      d = {0.0, 0.0, 1.0};
  }
};

struct RealTimeWrist final : WristLink {
  DeviceStatus read_pose(WristSample& w) noexcept override {
    w.pose = Eigen::Isometry3d::Identity();
    w.time_ns = monotonic_ns();
    return DeviceStatus::kOk;
  }
  DeviceStatus write_force(const Eigen::Vector3d& /*f*/) noexcept override {
    return DeviceStatus::kOk;
  }
  [[nodiscard]] DeviceHealth health() const noexcept override { return DeviceHealth::kOk; }
  void close() noexcept override {}
};

TEST(ForceSafety, TheLoopCountsItsOverrunStreakForTheForceStage) {
  const auto cfg =
      parse_config(config_text("force_control.ini"), "force_safety_test.ini", HAPTICD_CONFIG_DIR);
  ModuleSet m = build_modules(cfg);
  TripleBuffer<GloveInput> glove;
  RealTimeWrist wrist;
  Fingers fingers;
  auto touch = std::make_unique<SlowTouch>();
  SlowTouch* slow = touch.get();
  ServoStages st;
  st.sensor = std::make_unique<OkSensor>();
  st.hand = std::make_unique<DorsalUp>();
  st.touch = std::move(touch);
  st.force = std::move(m.force);
  st.wrist = &wrist;
  st.fingers = &fingers;
  ServoParams p;
  p.fault_ramp_s = m.fault_ramp_s;
  Servo servo(std::move(st), glove, p, kMs);
  std::atomic<bool> stop{false};
  test::GloveFeeder acquisition(glove, std::chrono::milliseconds(5), false);
  std::thread loop([&] { servo.run(stop); });
  servo.request_forces(true);
  // Armed (10 quiet ticks; a loaded machine's own overruns may hold it off a while), then a force
  // rendered: forces flow, so a fault latches.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  slow->press.store(true);
  ServoStatus s;
  bool forced = false;
  for (int i = 0; i < 100 * test::kTimeScale && !forced; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    while (servo.status(s))
      forced = forced || s.finger_tension_n[1] > 0.0;
  }
  EXPECT_TRUE(forced) << "no force within 5 s";
  slow->slow.store(true);  // every tick from now on overruns
  std::string fault = "none";
  for (int i = 0; i < 100 && fault != "overrun_streak"; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    while (servo.status(s))
      fault = s.force_fault;
  }
  stop.store(true);
  loop.join();
  acquisition.stop();
  EXPECT_EQ(fault, std::string("overrun_streak"));
  EXPECT_GE(servo.stats().overruns.load(), 3u);
}

}  // namespace
}  // namespace hapticd::daemon
