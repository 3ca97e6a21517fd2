#include "hapticd/force_control/profiles.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "hapticd/force_control/controller.hpp"

namespace hapticd::force {
namespace {

const std::filesystem::path kConfig(HAPTICD_CONFIG_DIR);

drivers::ForceDeviceProfile shipped(const char* name) {
  return drivers::load_force_device_profile((kConfig / "devices" / name).string());
}

std::string error_of(const drivers::ForceDeviceProfile& w, const drivers::ForceDeviceProfile& f,
                     const Settings& s = Settings{}) {
  try {
    (void)limits_from_profiles(w, f, s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return {};
}

TEST(Profiles, ShippedProfilesMapToValidLimits) {
  const auto wrist = shipped("cyberforce.ini");
  const auto finger = shipped("cybergrasp.ini");
  const Settings s = load_settings(kConfig / "force_control.ini");
  const Limits l = limits_from_profiles(wrist, finger, s);
  EXPECT_DOUBLE_EQ(l.wrist_max_force_n, wrist.max_force_n);
  EXPECT_DOUBLE_EQ(l.wrist_continuous_force_n, wrist.continuous_force_n);
  EXPECT_DOUBLE_EQ(l.finger_max_tension_n, finger.max_force_n);
  EXPECT_DOUBLE_EQ(l.finger_continuous_tension_n, finger.continuous_force_n);
  EXPECT_DOUBLE_EQ(l.loop_rate_hz, std::min(wrist.loop_rate_hz, finger.loop_rate_hz));
  EXPECT_DOUBLE_EQ(l.max_stiffness_n_per_m,
                   std::min(wrist.max_stiffness_n_per_m, finger.max_stiffness_n_per_m));
  EXPECT_DOUBLE_EQ(l.wrist_thermal_time_constant_s, s.thermal.wrist_time_constant_s);
  EXPECT_DOUBLE_EQ(l.finger_max_tension_rate_n_per_s, s.adaptation.finger_rate_limit_n_per_s);
  // And the daemon's whole set-up path works on the shipped data.
  ForceController ctl(l, s, 1000.0);
  EXPECT_EQ(ctl.state(), State::kDisabled);
}

// One device configured: the absent one is rated as the present one, as a channel of its kind.
TEST(Profiles, AnAbsentDeviceIsRatedAsThePresentOne) {
  const auto wrist = shipped("cyberforce.ini");
  const auto finger = shipped("cybergrasp.ini");
  const Settings s = load_settings(kConfig / "force_control.ini");
  // Both: the same as the reference overload.
  const Limits both = limits_from_profiles(&wrist, &finger, s);
  EXPECT_DOUBLE_EQ(both.max_damping_n_s_per_m,
                   limits_from_profiles(wrist, finger, s).max_damping_n_s_per_m);
  EXPECT_DOUBLE_EQ(both.max_damping_n_s_per_m, 5.0);  // the lower of 10 and 5
  const Limits wrist_only = limits_from_profiles(&wrist, nullptr, s);
  EXPECT_DOUBLE_EQ(wrist_only.wrist_max_force_n, wrist.max_force_n);
  EXPECT_DOUBLE_EQ(wrist_only.finger_max_tension_n, wrist.max_force_n);
  EXPECT_DOUBLE_EQ(wrist_only.max_stiffness_n_per_m, wrist.max_stiffness_n_per_m);
  EXPECT_DOUBLE_EQ(wrist_only.finger_thermal_time_constant_s, s.thermal.finger_time_constant_s);
  const Limits finger_only = limits_from_profiles(nullptr, &finger, s);
  EXPECT_DOUBLE_EQ(finger_only.wrist_max_force_n, finger.max_force_n);
  EXPECT_DOUBLE_EQ(finger_only.finger_continuous_tension_n, finger.continuous_force_n);
  EXPECT_DOUBLE_EQ(finger_only.max_damping_n_s_per_m, finger.max_damping_n_s_per_m);
  EXPECT_NO_THROW(ForceController(finger_only, s, 1000.0));
  // The present one is still checked for its kind; neither is an error.
  EXPECT_THROW((void)limits_from_profiles(&finger, nullptr, s), std::invalid_argument);
  EXPECT_THROW((void)limits_from_profiles(nullptr, &wrist, s), std::invalid_argument);
  EXPECT_THROW((void)limits_from_profiles(nullptr, nullptr, s), std::invalid_argument);
}

TEST(Profiles, StiffnessIsScaledToTheSlowerRate) {
  auto wrist = shipped("cyberforce.ini");
  auto finger = shipped("cybergrasp.ini");
  wrist.loop_rate_hz = 1000.0;
  wrist.max_stiffness_n_per_m = 1000.0;
  finger.loop_rate_hz = 500.0;
  finger.max_stiffness_n_per_m = 800.0;
  const Limits l = limits_from_profiles(wrist, finger, Settings{});
  EXPECT_DOUBLE_EQ(l.loop_rate_hz, 500.0);
  EXPECT_DOUBLE_EQ(l.max_stiffness_n_per_m, 500.0);  // the wrist's 1000 N/m at half its rate
}

TEST(Profiles, ZeroDampingMeansNotLimited) {
  auto wrist = shipped("cyberforce.ini");
  auto finger = shipped("cybergrasp.ini");
  wrist.max_damping_n_s_per_m = 0.0;
  finger.max_damping_n_s_per_m = 3.0;
  EXPECT_DOUBLE_EQ(limits_from_profiles(wrist, finger, Settings{}).max_damping_n_s_per_m, 3.0);
  finger.max_damping_n_s_per_m = 0.0;
  EXPECT_DOUBLE_EQ(limits_from_profiles(wrist, finger, Settings{}).max_damping_n_s_per_m, 1.0e4);
}

TEST(Profiles, WrongProfilesAreRefusedNamingTheFile) {
  const auto wrist = shipped("cyberforce.ini");
  const auto finger = shipped("cybergrasp.ini");
  std::string msg = error_of(finger, wrist);
  EXPECT_NE(msg.find("cybergrasp.ini: not a wrist device profile"), std::string::npos) << msg;
  auto pushy = finger;
  pushy.pull_only = false;
  msg = error_of(wrist, pushy);
  EXPECT_NE(msg.find("cybergrasp.ini: the force stage renders pull-only"), std::string::npos)
      << msg;
  auto three = finger;
  three.channels = 3;
  msg = error_of(wrist, three);
  EXPECT_NE(msg.find("channels = 3"), std::string::npos) << msg;
  auto bad = wrist;
  bad.max_force_n = -2.0;
  msg = error_of(bad, finger);
  EXPECT_NE(msg.find("cyberforce.ini + "), std::string::npos) << msg;
  EXPECT_NE(msg.find("'wrist_max_force_n' = -2"), std::string::npos) << msg;
  Settings s;
  s.thermal.finger_time_constant_s = 0.0001;  // shorter than a servo period
  msg = error_of(wrist, finger, s);
  EXPECT_NE(msg.find("finger_thermal_time_constant_s"), std::string::npos) << msg;
}

}  // namespace
}  // namespace hapticd::force
