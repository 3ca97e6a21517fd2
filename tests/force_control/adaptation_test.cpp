#include "hapticd/force_control/adaptation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "force_fixtures.hpp"

namespace hapticd::force {
namespace {

using testing::pressed_tip;
using testing::tendons_of;
using testing::test_limits;

using Tips = std::array<FingertipInput, kFingerCount>;

const Eigen::Vector3d kUp(0.0, 0.0, 1.0);

Tips idle_tips() {
  Tips t;
  for (auto& tip : t)
    tip = pressed_tip(0.0, 0.0, kUp);
  return t;
}

/// Runs command + commit for `ticks` ticks with the same input; returns the last command.
ForceCommand run(Adapter& a, const Tips& tips, int ticks, double scale = 1.0) {
  std::array<Eigen::Vector3d, kFingerCount> f;
  std::array<std::uint16_t, kFingerCount> flags{};
  ForceCommand cmd;
  for (int i = 0; i < ticks; ++i) {
    a.fingertip_forces(tips, f, flags);
    a.command(f, tendons_of(tips), scale, flags, cmd);
    a.commit(cmd);
  }
  return cmd;
}

TEST(Adaptation, WristGetsTheSumOfTheFingertipForces) {
  Adapter a(test_limits(), 1000.0, {});
  Tips tips = idle_tips();
  tips[0] = pressed_tip(0.001, 1000.0, kUp);   // 1 N up
  tips[2] = pressed_tip(0.0005, 1000.0, kUp);  // 0.5 N up
  tips[4].in_contact = true;                   // 1 N along +x
  tips[4].stiffness_n_per_m = 500.0;
  tips[4].proxy_m = Eigen::Vector3d(0.002, 0.0, 0.0);
  tips[4].tracked_m = Eigen::Vector3d::Zero();
  const ForceCommand cmd = run(a, tips, 5);
  EXPECT_NEAR(cmd.wrist_force_n.x(), 1.0, 1e-12);
  EXPECT_NEAR(cmd.wrist_force_n.y(), 0.0, 1e-12);
  EXPECT_NEAR(cmd.wrist_force_n.z(), 1.5, 1e-12);
  EXPECT_FALSE(cmd.saturated());
}

TEST(Adaptation, WristPeakClampKeepsDirection) {
  Adapter a(test_limits(), 1000.0, {});
  Tips tips = idle_tips();
  for (auto& t : tips)
    t = pressed_tip(0.004, 2000.0, kUp);  // 5 x 8 N = 40 N
  tips[1].proxy_m.x() = 0.004;            // tilt one force
  const ForceCommand cmd = run(a, tips, 20);
  EXPECT_NEAR(cmd.wrist_force_n.norm(), test_limits().wrist_max_force_n, 1e-9);
  EXPECT_GT(cmd.wrist_force_n.x(), 0.0);
  EXPECT_TRUE(cmd.wrist_flags & kSatPeak);
  EXPECT_TRUE(cmd.saturated());
}

TEST(Adaptation, TensionIsTheForceAlongTheTendon) {
  Adapter a(test_limits(), 1000.0, {});
  Tips tips = idle_tips();
  tips[1] = pressed_tip(0.002, 1000.0, Eigen::Vector3d(0.0, 0.6, 0.8));  // 2 N up
  tips[3] = pressed_tip(0.002, 1000.0, Eigen::Vector3d(0.0, 1.2, 1.6));  // same, not unit
  const ForceCommand cmd = run(a, tips, 5);
  EXPECT_NEAR(cmd.finger_tension_n[1], 1.6, 1e-12);
  EXPECT_NEAR(cmd.finger_tension_n[3], 1.6, 1e-12);
  EXPECT_EQ(cmd.finger_tension_n[0], 0.0);
  EXPECT_EQ(cmd.finger_flags[1], 0);
}

TEST(Adaptation, PushingPartIsDroppedOnTheCyberGrasp) {
  Adapter a(test_limits(), 1000.0, {});
  Tips tips = idle_tips();
  tips[2] = pressed_tip(0.002, 1000.0, -kUp);  // contact on the back of the finger
  const ForceCommand cmd = run(a, tips, 3);
  EXPECT_EQ(cmd.finger_tension_n[2], 0.0);
  EXPECT_TRUE(cmd.finger_flags[2] & kSatPushDropped);
  EXPECT_NEAR(cmd.wrist_force_n.z(), 2.0, 1e-12);  // the wrist still renders it
}

TEST(Adaptation, DegenerateTendonGivesZeroTension) {
  Adapter a(test_limits(), 1000.0, {});
  Tips tips = idle_tips();
  tips[0] = pressed_tip(0.002, 1000.0, Eigen::Vector3d::Zero());
  tips[1] = pressed_tip(0.002, 1000.0, Eigen::Vector3d(std::nan(""), 0.0, 1.0));
  const ForceCommand cmd = run(a, tips, 3);
  EXPECT_EQ(cmd.finger_tension_n[0], 0.0);
  EXPECT_EQ(cmd.finger_tension_n[1], 0.0);
}

TEST(Adaptation, FingerPeakClamp) {
  Adapter a(test_limits(), 1000.0, {});
  Tips tips = idle_tips();
  tips[4] = pressed_tip(0.01, 2000.0, kUp);  // 20 N
  const ForceCommand cmd = run(a, tips, 10);
  EXPECT_DOUBLE_EQ(cmd.finger_tension_n[4], test_limits().finger_max_tension_n);
  EXPECT_TRUE(cmd.finger_flags[4] & kSatPeak);
}

TEST(Adaptation, ObjectStiffnessAboveTheDeviceLimitIsClamped) {
  Adapter a(test_limits(), 1000.0, {});
  Tips tips = idle_tips();
  tips[0] = pressed_tip(0.001, 1.0e6, kUp);  // would be 1000 N
  const ForceCommand cmd = run(a, tips, 5);
  EXPECT_NEAR(cmd.finger_tension_n[0], test_limits().max_stiffness_n_per_m * 0.001, 1e-12);
  EXPECT_TRUE(cmd.finger_flags[0] & kSatStiffness);
  EXPECT_TRUE(cmd.wrist_flags & kSatStiffness);
}

TEST(Adaptation, StiffnessLimitFollowsTheLoopRate) {
  Adapter a(test_limits(), 500.0, {});
  EXPECT_DOUBLE_EQ(a.max_stiffness_n_per_m(), test_limits().max_stiffness_n_per_m / 2.0);
}

TEST(Adaptation, RateLimitBoundsEveryStep) {
  AdaptationSettings s;
  s.wrist_rate_limit_n_per_s = 1000.0;  // tighter than the device's 4000 N/s
  Adapter a(test_limits(), 1000.0, s);
  EXPECT_DOUBLE_EQ(a.wrist_rate_n_per_s(), 1000.0);
  EXPECT_DOUBLE_EQ(a.finger_rate_n_per_s(), test_limits().finger_max_tension_rate_n_per_s);
  Tips tips = idle_tips();
  tips[1] = pressed_tip(0.004, 2000.0, kUp);  // step to 8 N
  std::array<Eigen::Vector3d, kFingerCount> f;
  std::array<std::uint16_t, kFingerCount> flags{};
  ForceCommand cmd;
  ForceCommand prev;
  int ticks_to_target = -1;
  for (int i = 0; i < 20; ++i) {
    a.fingertip_forces(tips, f, flags);
    a.command(f, tendons_of(tips), 1.0, flags, cmd);
    EXPECT_LE((cmd.wrist_force_n - prev.wrist_force_n).norm(), 1.0 + 1e-12);
    EXPECT_LE(std::abs(cmd.finger_tension_n[1] - prev.finger_tension_n[1]), 5.0 + 1e-12);
    if (ticks_to_target < 0 && std::abs(cmd.wrist_force_n.z() - 8.0) < 1e-12) ticks_to_target = i;
    a.commit(cmd);
    prev = cmd;
  }
  EXPECT_EQ(ticks_to_target, 7);  // 8 N at 1 N per tick: ticks 0..7
  // And down again just as slowly.
  tips[1] = pressed_tip(0.0, 0.0, kUp);
  a.fingertip_forces(tips, f, flags);
  a.command(f, tendons_of(tips), 1.0, flags, cmd);
  EXPECT_NEAR(cmd.wrist_force_n.z(), 7.0, 1e-12);
  EXPECT_TRUE(cmd.wrist_flags & kSatRate);
}

TEST(Adaptation, ScaleMultipliesTheTarget) {
  Adapter a(test_limits(), 1000.0, {});
  Tips tips = idle_tips();
  tips[0] = pressed_tip(0.002, 1000.0, kUp);
  const ForceCommand cmd = run(a, tips, 3, 0.25);
  EXPECT_NEAR(cmd.wrist_force_n.z(), 0.5, 1e-12);
  EXPECT_NEAR(cmd.finger_tension_n[0], 0.5, 1e-12);
  EXPECT_TRUE(cmd.wrist_flags & kSatRamp);
}

TEST(Adaptation, ThermalAllowanceShape) {
  EXPECT_DOUBLE_EQ(thermal_allowance(0.0, 3.0, 9.0, 0.8), 9.0);
  EXPECT_DOUBLE_EQ(thermal_allowance(0.8 * 9.0, 3.0, 9.0, 0.8), 9.0);
  EXPECT_NEAR(thermal_allowance(0.9 * 9.0, 3.0, 9.0, 0.8), 6.0, 1e-12);
  EXPECT_DOUBLE_EQ(thermal_allowance(9.0, 3.0, 9.0, 0.8), 3.0);
  EXPECT_NEAR(thermal_allowance(1.5 * 9.0, 3.0, 9.0, 0.8), 1.5, 1e-12);
  EXPECT_DOUBLE_EQ(thermal_allowance(3.0 * 9.0, 3.0, 9.0, 0.8), 0.0);
  EXPECT_DOUBLE_EQ(thermal_allowance(std::nan(""), 3.0, 9.0, 0.8), 0.0);
}

TEST(Adaptation, SustainedForceFoldsBackToTheContinuousRating) {
  const Limits l = test_limits();
  Adapter a(l, 1000.0, {});
  Tips tips = idle_tips();
  tips[0] = pressed_tip(0.02, 2000.0, kUp);  // 40 N demanded: peak-limited on both devices
  // The peak is available until the heat reaches the fold-back start:
  // F^2 (1 - exp(-t / tau)) = 0.8 c^2.
  const double f2 = l.wrist_max_force_n * l.wrist_max_force_n;
  const double c2 = l.wrist_continuous_force_n * l.wrist_continuous_force_n;
  const double t_fold_s = -l.wrist_thermal_time_constant_s * std::log(1.0 - 0.8 * c2 / f2);
  const int fold_tick = static_cast<int>(t_fold_s * 1000.0);
  ForceCommand cmd = run(a, tips, fold_tick - 5);
  EXPECT_NEAR(cmd.wrist_force_n.norm(), l.wrist_max_force_n, 1e-9);
  EXPECT_FALSE(cmd.wrist_flags & kSatContinuous);
  cmd = run(a, tips, 20);
  EXPECT_LT(cmd.wrist_force_n.norm(), l.wrist_max_force_n);
  EXPECT_TRUE(cmd.wrist_flags & kSatContinuous);
  // After five time constants the output sits at the continuous rating, and the heat never
  // went far above its budget.
  double max_heat = 0.0;
  std::array<Eigen::Vector3d, kFingerCount> f;
  std::array<std::uint16_t, kFingerCount> flags{};
  for (int i = 0; i < 10000; ++i) {
    a.fingertip_forces(tips, f, flags);
    a.command(f, tendons_of(tips), 1.0, flags, cmd);
    a.commit(cmd);
    max_heat = std::max(max_heat, a.wrist_heat_fraction());
    max_heat = std::max(max_heat, a.finger_heat_fraction(0));
  }
  EXPECT_LE(max_heat, 1.0 + 1e-6);
  EXPECT_NEAR(cmd.wrist_force_n.norm(), l.wrist_continuous_force_n, 0.01 * 3.5);
  EXPECT_NEAR(cmd.finger_tension_n[0], l.finger_continuous_tension_n, 0.01 * 4.0);
}

TEST(Adaptation, RejectsBadSettings) {
  AdaptationSettings s;
  s.finger_rate_limit_n_per_s = -5.0;
  EXPECT_THROW(Adapter(test_limits(), 1000.0, s), std::invalid_argument);
  s = {};
  s.thermal_foldback_start = 1.0;
  EXPECT_THROW(Adapter(test_limits(), 1000.0, s), std::invalid_argument);
  EXPECT_THROW(Adapter(test_limits(), 0.0, {}), std::invalid_argument);
  Limits bad = test_limits();
  bad.wrist_max_force_n = std::nan("");
  EXPECT_THROW(Adapter(bad, 1000.0, {}), std::invalid_argument);
}

}  // namespace
}  // namespace hapticd::force
