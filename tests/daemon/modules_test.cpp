// The force stage as the daemon builds it (modules.cpp) on the simulated devices: the CyberGrasp
// tendon of each finger pulls along that finger's back-of-fingertip normal from the hand stage,
// and the limits are force_control's own (limits_from_profiles), from the profiles and settings.
#include "modules.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "ball_scene.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/config.hpp"

namespace hapticd::daemon {
namespace {

constexpr const char* kConfig =
    "[wrist]\nkind = sim\nprofile = devices/cyberforce.ini\n"
    "[fingers]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
    "[force]\nsettings_file = force_control.ini\n";

/// The force stage built from `config` (kConfig: the shipped settings), the fingertips in a row
/// with their backs facing `dorsal`, ticked at 1 kHz with a fresh wrist sample every tick and a
/// fresh glove sample while `glove_fresh` (else the glove reads as gone: not streaming).
struct PressingHand {
  explicit PressingHand(const Eigen::Vector3d& dorsal = {0.0, 0.0, 1.0},
                        const std::string& config = kConfig)
      : cfg(parse_config(config, "modules_test.ini", HAPTICD_CONFIG_DIR)), m(build_modules(cfg)) {
    for (std::size_t f = 0; f < kFingerCount; ++f) {
      hand.pose.fingertip_dorsal_world[f] = dorsal;
      auto& c = touch.fingers[f];
      c.tracked_m = {0.01 * static_cast<double>(f), 0.3, 0.2};
      c.proxy_m = c.tracked_m;
      c.stiffness_n_per_m = 500.0;  // below the device profiles' stiffness limits
      c.damping_n_s_per_m = 0.0;
    }
    sig.wrist_tracked = true;
    sig.now_ns = 1'000'000'000;
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) {
      sig.now_ns += 1'000'000;
      sig.wrist_time_ns = sig.now_ns;
      if (glove_fresh) sig.glove_time_ns = sig.now_ns;
      sig.glove_ok = glove_fresh;
      m.force->compute(hand, touch, sig, out);
    }
  }
  /// The index fingertip `depth_m` into a surface below it (its proxy that far above the tracked
  /// point), or touching nothing (0).
  void press(double depth_m) {
    auto& c = touch.fingers[1];
    c.proxy_m = c.tracked_m;
    c.proxy_m[2] += depth_m;  // the surface pushes the index fingertip up
    c.in_contact = depth_m > 0.0;
  }
  /// The springs at zero for 100 ticks (arms), then pressed `depth_m` for `press_ticks` (ramp-in
  /// 0.5 s, rate limits).
  void arm_and_press(double depth_m, int press_ticks) {
    press(0.0);
    ticks(100);
    press(depth_m);
    ticks(press_ticks);
  }
  [[nodiscard]] double index_tension() const { return out.command.finger_tension_n[1]; }
  /// No fault, and the index finger's press felt (over 0.5 N).
  [[nodiscard]] testing::AssertionResult pressing() const {
    if (out.fault) return testing::AssertionFailure() << force::fault_name(out.fault_reason);
    if (index_tension() <= 0.5) return testing::AssertionFailure() << index_tension() << " N";
    return testing::AssertionSuccess();
  }
  /// Forces on, armed, and the index finger pressed 2 mm for 800 ticks: pressing().
  [[nodiscard]] testing::AssertionResult start_pressing() {
    if (!m.force) return testing::AssertionFailure() << "no force stage";
    m.force->set_enabled(true);
    arm_and_press(0.002, 800);
    return pressing();
  }
  /// For `n` more ticks: faulted, with no tension.
  [[nodiscard]] testing::AssertionResult stays_faulted(int n) {
    for (int i = 0; i < n; ++i) {
      ticks(1);
      if (!out.fault || index_tension() != 0.0) {
        return testing::AssertionFailure()
               << "tick " << i << ": fault " << out.fault << ", " << index_tension() << " N";
      }
    }
    return testing::AssertionSuccess();
  }

  DaemonConfig cfg;
  ModuleSet m;
  HandOutput hand{};
  TouchOutput touch{};
  ForceSignals sig;
  ForceOutput out{};
  bool glove_fresh = true;
};

/// Index finger pressed `depth_m` into a surface below it (500 N/m), with the back of every
/// fingertip facing `dorsal`, on the force stage built from `config`; returns the index finger's
/// tension `press_ticks` ticks (1 ms) after the press, the forces armed and ramped in first.
double index_tension(const Eigen::Vector3d& dorsal, double depth_m = 0.002, int press_ticks = 800,
                     const std::string& config = kConfig) {
  PressingHand h(dorsal, config);
  EXPECT_TRUE(h.m.force);
  if (!h.m.force) return -1.0;
  h.m.force->set_enabled(true);
  h.arm_and_press(depth_m, press_ticks);
  EXPECT_FALSE(h.out.fault) << force::fault_name(h.out.fault_reason);
  EXPECT_EQ(h.out.command.finger_tension_n[0], 0.0);
  return h.index_tension();
}

double index_tension_with_dorsal(const Eigen::Vector3d& dorsal) {
  return index_tension(dorsal);
}

// A latched fault whose input is still bad (the glove gone) stays latched when forces are
// switched on again: with two hands and force.fault_zeroes = both, the other hand is held only
// while this one reads as faulted, and the daemon switches a hand off and on again when the
// other hand's own fault (an overrun streak) comes and goes. Cleared then, the glove-less hand
// armed and let the other ramp in (TwoHands.OneGloveUnplugged... saw a right-hand force with the
// left glove unplugged). Once the glove is back the fault clears and the forces come back alone.
TEST(ModulesForce, SwitchedOnAgainWithItsGloveStillGoneALatchedFaultStaysLatched) {
  PressingHand h;
  ASSERT_TRUE(h.start_pressing());
  h.glove_fresh = false;  // the glove goes: its error latches, the ramp takes the force to zero
  h.ticks(200);
  ASSERT_TRUE(h.out.fault);
  EXPECT_EQ(h.out.fault_reason, force::FaultReason::kGloveError);  // not streaming: unplugged
  // Held off and let go again (the other hand's fault came and went), the glove still gone.
  h.m.force->set_enabled(false);
  h.ticks(1);
  h.m.force->set_enabled(true);
  ASSERT_TRUE(h.stays_faulted(300)) << "the fault cleared with the glove still gone";
  // The glove back: the fault clears and, forces still wanted, they arm and ramp in again.
  h.glove_fresh = true;
  h.press(0.0);
  h.ticks(100);
  EXPECT_FALSE(h.out.fault);
  h.press(0.002);
  h.ticks(800);
  EXPECT_TRUE(h.pressing());
}

// The other case: the glove goes while the hand is already held off (Servo::couple_hands:
// set_held, then set_enabled(false)), by the other hand's fault. A disabled controller latches
// nothing on a bad input (no force to stop), so the fault must still latch through set_held:
// else, once the other hand's fault cleared, nothing held it and it ramped in with this glove
// gone (TwoHands.OneGloveUnplugged... on a loaded machine: the right hand's overrun faults held
// the left one when its glove was unplugged; the right hand's force came back).
TEST(ModulesForce, HeldOffByTheOtherHandItsGloveGoingStillLatchesItsFault) {
  PressingHand h;
  ASSERT_TRUE(h.start_pressing());
  h.m.force->set_held(true);
  h.m.force->set_enabled(false);
  h.ticks(1000);  // ramped out: off
  ASSERT_FALSE(h.out.fault);
  ASSERT_EQ(h.index_tension(), 0.0);
  ASSERT_EQ(h.out.ramp, 0.0);
  h.glove_fresh = false;
  h.ticks(200);
  ASSERT_TRUE(h.out.fault) << "held off, its glove went and no fault latched";
  EXPECT_EQ(h.out.fault_reason, force::FaultReason::kGloveError);
  EXPECT_NE(h.out.fault_time_ns, 0u);
  // Let go (the other hand's fault cleared), forces wanted, the glove still gone: still faulted.
  h.m.force->set_held(false);
  h.m.force->set_enabled(true);
  ASSERT_TRUE(h.stays_faulted(300)) << "let go, the fault cleared with the glove still gone";
  // The glove back: the fault clears and the forces arm and ramp in again.
  h.glove_fresh = true;
  h.arm_and_press(0.002, 800);
  EXPECT_TRUE(h.pressing());
}

TEST(ModulesForce, TendonPullsAlongTheBackOfTheFingertip) {
  // Back of the fingertip facing up: the tendon can render the upward push, 1 N.
  EXPECT_NEAR(index_tension_with_dorsal({0.0, 0.0, 1.0}), 1.0, 1e-6);
  // Facing down (the hand turned over): the same push would need the tendon to push: nothing.
  EXPECT_EQ(index_tension_with_dorsal({0.0, 0.0, -1.0}), 0.0);
  // Facing sideways: perpendicular to the push: nothing to render.
  EXPECT_NEAR(index_tension_with_dorsal({1.0, 0.0, 0.0}), 0.0, 1e-9);
}

}  // namespace
}  // namespace hapticd::daemon

namespace hapticd::daemon {
namespace {

/// A force_control.ini of the test's own: the shipped one with `from` replaced by `to`.
class EditedSettings {
 public:
  EditedSettings(const std::string& from, const std::string& to)
      : dir_(std::filesystem::temp_directory_path() /
             ("hapticd-modules-test-" + std::to_string(::getpid()))) {
    std::ifstream in(HAPTICD_CONFIG_DIR "/force_control.ini");
    std::stringstream text;
    text << in.rdbuf();
    std::string ini = text.str();
    const auto at = ini.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) ini.replace(at, from.size(), to);
    std::filesystem::create_directories(dir_);
    std::ofstream(path()) << ini;
  }
  ~EditedSettings() { std::filesystem::remove_all(dir_); }
  EditedSettings(const EditedSettings&) = delete;
  EditedSettings& operator=(const EditedSettings&) = delete;
  [[nodiscard]] std::string path() const { return (dir_ / "force_control.ini").string(); }
  /// kConfig on this settings file.
  [[nodiscard]] std::string config() const {
    return "[wrist]\nkind = sim\nprofile = devices/cyberforce.ini\n"
           "[fingers]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
           "[force]\nsettings_file = " +
           path() + "\n";
  }

 private:
  std::filesystem::path dir_;
};

// The force stage's limits are force_control's (limits_from_profiles): the thermal time constants
// come from [thermal] of force_control.ini, not from a figure of the daemon's own. A 10 N press on
// the index tendon (CyberGrasp: 12 N peak, 5 N continuous) held 3 s folds back toward the
// continuous rating with the shipped 2 s, and stays at 10 N with 60 s.
TEST(ModulesForce, TheThermalSettingsReachTheForceStage) {
  const Eigen::Vector3d up(0.0, 0.0, 1.0);
  const double shipped = index_tension(up, 0.020, 3000);
  EXPECT_LT(shipped, 7.0);
  EXPECT_GE(shipped, 5.0 - 1e-6);  // never below the continuous rating
  const EditedSettings slow("finger_time_constant_s = 2.0", "finger_time_constant_s = 60.0");
  EXPECT_NEAR(index_tension(up, 0.020, 3000, slow.config()), 10.0, 1e-6);
}

// The same limits with one device: the absent one is rated as the present one, and the force stage
// is built.
TEST(ModulesForce, OneForceDeviceBuildsTheForceStage) {
  for (const char* config : {"[fingers]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
                             "[force]\nsettings_file = force_control.ini\n",
                             "[wrist]\nkind = sim\nprofile = devices/cyberforce.ini\n"
                             "[force]\nsettings_file = force_control.ini\n"}) {
    const auto cfg = parse_config(config, "modules_test.ini", HAPTICD_CONFIG_DIR);
    EXPECT_NO_THROW(check_modules(cfg)) << config;
    const ModuleSet m = build_modules(cfg);
    EXPECT_TRUE(m.force) << config;
  }
}

// hapticd --check (check_modules) refuses a profile of the wrong kind as the force stage does,
// naming the file: a finger profile as the wrist device passed it before (the daemon's own limits
// did not look at the kind) and failed only at start.
TEST(ModulesForce, CheckRefusesAProfileOfTheWrongKind) {
  const auto cfg = parse_config(
      "[wrist]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
      "[fingers]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
      "[force]\nsettings_file = force_control.ini\n",
      "modules_test.ini", HAPTICD_CONFIG_DIR);
  try {
    check_modules(cfg);
    ADD_FAILURE() << "check_modules accepted a finger profile as the wrist";
  } catch (const std::exception& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("cybergrasp.ini"), std::string::npos) << msg;
    EXPECT_NE(msg.find("not a wrist device profile"), std::string::npos) << msg;
  }
}

// A two-hand configuration: hapticd --check loads each hand's parts as a one-hand start would,
// naming the hand's section in an error, and build_modules builds both hands (each its glove,
// model and devices; the second in `other`), an error there naming the hand's section too.
TEST(ModulesTwoHands, CheckAndStartLoadEachHand) {
  const std::string hand =
      "glove.transport = tcp\nglove.profile = devices/cyberglove2-22.ini\n"
      "constraints_file = hand/constraints.ini\n";
  const std::string text = "[force]\nsettings_file = force_control.ini\n[hand.right]\n" + hand +
                           "glove.port = 7000\nglove.calibration_file = r.ini\n[hand.left]\n" +
                           hand + "glove.port = 7001\nglove.calibration_file = l.ini\n";
  const auto refused = [](const DaemonConfig& cfg, bool check) {
    try {
      if (check) {
        check_modules(cfg);
      } else {
        (void)build_modules(cfg);
      }
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const auto cfg = parse_config(text, "modules_test.ini", HAPTICD_CONFIG_DIR);
  EXPECT_EQ(refused(cfg, true), "accepted");
  const ModuleSet m = build_modules(cfg);
  ASSERT_NE(m.other, nullptr);
  EXPECT_NE(m.glove, nullptr);
  EXPECT_NE(m.hand, nullptr);
  EXPECT_NE(m.other->glove, nullptr);
  EXPECT_NE(m.other->hand, nullptr);
  EXPECT_EQ(m.other->other, nullptr);
  EXPECT_EQ(m.other->glove_sensor_count, 22);
  // A one-hand configuration builds one hand.
  const auto one = parse_config(
      "[glove]\ntransport = tcp\nport = 7000\nprofile = "
      "devices/cyberglove2-22.ini\ncalibration_file = r.ini\n"
      "[hand]\nconstraints_file = hand/constraints.ini\n",
      "modules_test.ini", HAPTICD_CONFIG_DIR);
  EXPECT_EQ(build_modules(one).other, nullptr);
  // The left hand's glove profile is missing: named with its hand, at --check and at the start.
  const std::string missing = text.substr(0, text.rfind("devices/cyberglove2-22.ini")) +
                              "devices/no-such-glove.ini" +
                              text.substr(text.rfind("devices/cyberglove2-22.ini") + 26);
  const auto bad = parse_config(missing, "modules_test.ini", HAPTICD_CONFIG_DIR);
  for (const bool check : {true, false}) {
    const std::string msg = refused(bad, check);
    EXPECT_EQ(msg.rfind("[hand.left]: ", 0), 0u) << msg;
    EXPECT_NE(msg.find("no-such-glove.ini"), std::string::npos) << msg;
  }
}

// Both hands' touch stages show one scene (one collision::TouchScene built once), each a world
// of its own.
TEST(ModulesTwoHands, TouchStagesShareTheSceneWithAWorldEach) {
  const SharedScene scene = std::make_shared<const collision::Scene>(
      test::ball_scene(Eigen::Vector3d(0.0, 0.4, 0.1), 0.05, 12, 16, {}));
  auto stages = build_touch_stages_two_hands(scene, {});
  ASSERT_NE(stages[0], nullptr);
  ASSERT_NE(stages[1], nullptr);
  EXPECT_NE(stages[0].get(), stages[1].get());
  EXPECT_EQ(stages[0]->scene(), scene.get());
  EXPECT_EQ(stages[1]->scene(), scene.get());
  // A stage that has never ticked has no proxies to continue: the other starts afresh.
  EXPECT_FALSE(stages[1]->continue_from(*stages[0]));
  EXPECT_THROW((void)build_touch_stages_two_hands(nullptr, {}), std::runtime_error);
}

// glove.side and the calibration's hand: the sensor stage (start, reload, set_calibration_file)
// takes only a calibration of the glove's side, and the refusal names the file, its hand and
// where glove.side was set.
TEST(ModulesCalibration, OnlyACalibrationOfTheGlovesSideIsTaken) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("hapticd_modules_side_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  calib::Calibration cal;
  cal.sensor_count = 22;
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    cal.gain_rad_per_count[i] = 0.01;
    cal.offset_counts[i] = 50.0;
  }
  cal.meta = {"alice", "left", "sim", "default-seven", "weighted", "2026-12-23T00:00:00Z"};
  const std::string left = (dir / "alice-left.ini").string();
  calib::save_calibration(left, cal);
  cal.meta.hand = "right";
  const std::string right = (dir / "alice-right.ini").string();
  calib::save_calibration(right, cal);

  auto cfg = parse_config("[glove]\ntransport = none\nside = left\n", "m.ini", "/x");
  cfg.glove.calibration_file = left;
  EXPECT_NE(build_sensor_stage(cfg.glove, 22), nullptr);
  cfg.glove.calibration_file = right;
  try {
    (void)build_sensor_stage(cfg.glove, 22);
    ADD_FAILURE() << "a right hand's calibration taken for a left glove";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              right +
                  ": key 'calibration.hand' = 'right': a calibration of the right hand, but "
                  "the glove is bound as left (m.ini:3: key 'glove.side' = 'left')");
  }
  // Today's one-hand configs (no glove.side) are right-handed and keep taking right-hand files.
  auto dflt = parse_config("[glove]\ntransport = none\n", "d.ini", "/x");
  dflt.glove.calibration_file = right;
  EXPECT_NE(build_sensor_stage(dflt.glove, 22), nullptr);
  dflt.glove.calibration_file = left;
  EXPECT_THROW((void)build_sensor_stage(dflt.glove, 22), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace hapticd::daemon
