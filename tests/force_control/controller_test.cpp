#include "hapticd/force_control/controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "force_fixtures.hpp"
#include "wall_sim.hpp"

namespace hapticd::force {
namespace {

using testing::pressed_tip;
using testing::test_limits;

constexpr double kRate = 1000.0;
constexpr std::uint64_t kPeriodNs = 1'000'000;
const Eigen::Vector3d kUp(0.0, 0.0, 1.0);

Settings test_settings() {
  Settings s;
  s.ramp_in_s = 0.5;
  s.near_zero_force_n = 0.2;
  s.near_zero_ticks = 10;
  s.fault_ramp_s = 0.010;
  s.stale_input_s = 0.050;
  s.wrist_stale_input_s = 0.010;
  s.overrun_streak_limit = 3;
  s.max_position_m = 5.0;
  s.max_speed_m_s = 5.0;
  return s;
}

/// A driver that stamps each input with a fresh tick time.
struct Rig {
  explicit Rig(const Settings& s = test_settings(), const Limits& l = test_limits())
      : ctl(l, s, kRate) {
    for (auto& t : in.fingertips)
      t = pressed_tip(0.0, 0.0, kUp);
  }
  StepStatus step() {
    now_ns += kPeriodNs;
    in.now_ns = now_ns;
    in.glove_time_ns = now_ns;
    in.wrist_time_ns = now_ns;
    prev = out;
    return ctl.step(in, out);
  }
  /// Runs `n` ticks, their statuses unchecked.
  void steps(int n) {
    for (int i = 0; i < n; ++i)
      step();
  }
  /// Presses the index fingertip so that its ideal force is `force_n` along +z (k = 1000).
  void press(double force_n) { in.fingertips[1] = pressed_tip(force_n / 1000.0, 1000.0, kUp); }
  /// Enables and runs until active (fingertips idle during arming).
  void make_active() {
    const FingertipInput saved = in.fingertips[1];
    in.fingertips[1] = pressed_tip(0.0, 0.0, kUp);
    ASSERT_EQ(ctl.enable(), EnableResult::kAccepted);
    for (int i = 0; i < 2000 && ctl.state() != State::kActive; ++i)
      step();
    ASSERT_EQ(ctl.state(), State::kActive);
    in.fingertips[1] = saved;
  }
  /// make_active(), then the index pressed for `force_n` for `ticks` ticks.
  void activate_and_press(double force_n, int ticks) {
    make_active();
    press(force_n);
    steps(ticks);
  }
  ForceController ctl;
  ForceInput in;
  ForceCommand out;
  ForceCommand prev;
  std::uint64_t now_ns{1'000'000'000};
};

double magnitude(const ForceCommand& c) {
  double m = c.wrist_force_n.norm();
  for (double t : c.finger_tension_n)
    m = std::max(m, t);
  return m;
}

// State and fault names are in the diagnostics and the fault events: each pinned, in enumerator
// order, then "unknown" past the last.
TEST(Controller, EveryStateAndFaultHasItsName) {
  const std::string states[] = {"disabled", "arming",         "ramping_in", "active",
                                "stopping", "fault_stopping", "faulted",    "unknown"};
  for (std::uint8_t i = 0; i < std::size(states); ++i)
    EXPECT_EQ(state_name(static_cast<State>(i)), states[i]) << int{i};
  const std::string faults[] = {
      "none",           "non_finite_input",   "input_out_of_range",  "stale_input",
      "overrun_streak", "wrist_device_error", "finger_device_error", "output_check_failed",
      "external",       "glove_error",        "stale_wrist",         "unknown"};
  for (std::uint8_t i = 0; i < std::size(faults); ++i)
    EXPECT_EQ(fault_name(static_cast<FaultReason>(i)), faults[i]) << int{i};
}

TEST(Controller, NoForceWithoutEnable) {
  Rig r;
  r.press(3.0);
  for (int i = 0; i < 1000; ++i) {
    EXPECT_EQ(r.step(), StepStatus::kOff);
    ASSERT_EQ(magnitude(r.out), 0.0);
  }
  EXPECT_EQ(r.ctl.state(), State::kDisabled);
}

TEST(Controller, EnableRefusedWhileTheSpringIsLarge) {
  Rig r;
  r.press(5.0);
  EXPECT_EQ(r.ctl.enable(), EnableResult::kAccepted);
  EXPECT_EQ(r.ctl.enable(), EnableResult::kAlreadyEnabled);
  for (int i = 0; i < 3000; ++i) {
    EXPECT_EQ(r.step(), StepStatus::kOff);
    ASSERT_EQ(magnitude(r.out), 0.0);
    ASSERT_EQ(r.ctl.state(), State::kArming);
  }
  EXPECT_EQ(r.ctl.diagnostics().near_zero_count, 0U);
  // Just above the threshold still holds it off.
  r.press(0.21);
  r.steps(100);
  EXPECT_EQ(r.ctl.state(), State::kArming);
  // Below the threshold for near_zero_ticks consecutive ticks: the ramp starts on the 10th.
  r.press(0.19);
  for (int i = 0; i < 9; ++i) {
    r.step();
    ASSERT_EQ(r.ctl.state(), State::kArming) << i;
  }
  r.press(0.5);  // a spike resets the count
  r.step();
  EXPECT_EQ(r.ctl.diagnostics().near_zero_count, 0U);
  r.press(0.19);
  r.steps(9);
  EXPECT_EQ(r.ctl.state(), State::kArming);
  r.step();
  EXPECT_EQ(r.ctl.state(), State::kRampingIn);
  EXPECT_GT(magnitude(r.out), 0.0);
}

TEST(Controller, RampInTakesTheConfiguredTicks) {
  for (double ramp_s : {0.5, 0.1, 0.0005}) {
    Settings s = test_settings();
    s.ramp_in_s = ramp_s;
    Rig r(s);
    const std::uint32_t n = r.ctl.ramp_in_ticks();
    EXPECT_EQ(n, std::max<std::uint32_t>(1, static_cast<std::uint32_t>(std::lround(ramp_s * 1e3))));
    r.press(0.1);  // below the near-zero threshold, so arming completes
    ASSERT_EQ(r.ctl.enable(), EnableResult::kAccepted);
    for (std::uint32_t i = 0; i + 1 < s.near_zero_ticks; ++i)
      r.step();
    EXPECT_EQ(r.ctl.state(), State::kArming);
    // Tick k of the ramp renders k/n of the force (0.1 N: far from the rate limit).
    for (std::uint32_t k = 1; k <= n; ++k) {
      EXPECT_EQ(r.step(), StepStatus::kActive);
      ASSERT_NEAR(r.out.wrist_force_n.z(), 0.1 * k / n, 1e-12) << "ramp " << ramp_s << " k " << k;
      ASSERT_NEAR(r.ctl.diagnostics().ramp_fraction, static_cast<double>(k) / n, 1e-15);
      ASSERT_EQ(r.ctl.state(), k < n ? State::kRampingIn : State::kActive);
    }
    r.step();
    EXPECT_NEAR(r.out.wrist_force_n.z(), 0.1, 1e-12);
    EXPECT_EQ(r.out.wrist_flags & kSatRamp, 0);
  }
}

struct FaultCase {
  const char* name;
  std::function<void(ForceInput&)> inject;
  FaultReason expected;
};

std::vector<FaultCase> fault_cases() {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  return {
      {"nan_tracked", [=](ForceInput& in) { in.fingertips[3].tracked_m.y() = nan; },
       FaultReason::kNonFiniteInput},
      {"inf_stiffness", [=](ForceInput& in) { in.fingertips[0].stiffness_n_per_m = inf; },
       FaultReason::kNonFiniteInput},
      {"nan_wrist_velocity", [=](ForceInput& in) { in.wrist_velocity_m_s.x() = nan; },
       FaultReason::kNonFiniteInput},
      {"nan_tendon", [=](ForceInput& in) { in.fingertips[4].tendon_direction.z() = nan; },
       FaultReason::kNonFiniteInput},
      {"stale", [](ForceInput& in) { in.glove_time_ns = in.now_ns - 51'000'000; },
       FaultReason::kStaleInput},
      {"from_the_future",
       [](ForceInput& in) { in.glove_time_ns = in.now_ns + kSampleTimeSlack_ns + 1; },
       FaultReason::kStaleInput},
      {"stale_wrist", [](ForceInput& in) { in.wrist_time_ns = in.now_ns - 11'000'000; },
       FaultReason::kStaleWrist},
      {"wrist_from_the_future",
       [](ForceInput& in) { in.wrist_time_ns = in.now_ns + kSampleTimeSlack_ns + 1; },
       FaultReason::kStaleWrist},
      {"glove_error", [](ForceInput& in) { in.glove_ok = false; }, FaultReason::kGloveError},
      {"overrun_streak", [](ForceInput& in) { in.overrun_streak = 3; },
       FaultReason::kOverrunStreak},
      {"wrist_device", [](ForceInput& in) { in.wrist_device_ok = false; },
       FaultReason::kWristDeviceError},
      {"finger_device", [](ForceInput& in) { in.finger_device_ok = false; },
       FaultReason::kFingerDeviceError},
      {"huge_position", [](ForceInput& in) { in.fingertips[2].proxy_m.x() = 1e200; },
       FaultReason::kInputOutOfRange},
      {"too_fast", [](ForceInput& in) { in.fingertips[1].tracked_velocity_m_s.z() = -6.0; },
       FaultReason::kInputOutOfRange},
      {"negative_damping", [](ForceInput& in) { in.fingertips[1].damping_n_s_per_m = -1.0; },
       FaultReason::kInputOutOfRange},
      {"zero_tendon", [](ForceInput& in) { in.fingertips[0].tendon_direction.setZero(); },
       FaultReason::kInputOutOfRange},
  };
}

// The bound a wrist device error is judged against is where the device is: in process by
// default, a bridged wrist's (fault_bounds.hpp) once set-up gives it; other reasons keep theirs.
TEST(Controller, AWristDeviceErrorIsJudgedAgainstTheBoundOfWhereTheDeviceIs) {
  for (const std::uint64_t bound : {std::uint64_t{0}, std::uint64_t{20'000'000}}) {
    Rig r;
    if (bound != 0) r.ctl.set_wrist_device_fault_bound_ns(bound);
    r.activate_and_press(6.0, 50);
    r.in.wrist_device_ok = false;
    r.step();
    ASSERT_EQ(r.ctl.diagnostics().fault, FaultReason::kWristDeviceError) << bound;
    EXPECT_EQ(r.ctl.diagnostics().fault_bound_ns, bound != 0 ? bound : kFaultToZero_ns);
    Rig f;
    if (bound != 0) f.ctl.set_wrist_device_fault_bound_ns(bound);
    f.make_active();
    f.in.finger_device_ok = false;
    f.step();
    ASSERT_EQ(f.ctl.diagnostics().fault, FaultReason::kFingerDeviceError) << bound;
    EXPECT_EQ(f.ctl.diagnostics().fault_bound_ns, kFaultToZero_ns) << "the fingers keep theirs";
  }
}

TEST(Controller, EveryFaultReachesZeroWithinTheFaultRampTicks) {
  for (const FaultCase& fc : fault_cases()) {
    Rig r;
    r.activate_and_press(6.0, 50);
    ASSERT_NEAR(r.out.wrist_force_n.z(), 6.0, 1e-9) << fc.name;
    const std::uint32_t n = r.ctl.fault_ramp_ticks();
    ASSERT_EQ(n, 10U);  // 10 ms at 1 kHz
    // The fault appears on one tick only; the fault stays latched.
    bool first = true;
    for (std::uint32_t k = 1; k <= n + 5; ++k) {
      r.now_ns += kPeriodNs;
      r.in.now_ns = r.now_ns;
      r.in.glove_time_ns = r.now_ns;
      r.in.wrist_time_ns = r.now_ns;
      ForceInput bad = r.in;
      if (first) fc.inject(bad);
      first = false;
      r.prev = r.out;
      EXPECT_EQ(r.ctl.step(bad, r.out), StepStatus::kFault) << fc.name;
      ASSERT_LE(magnitude(r.out), magnitude(r.prev)) << fc.name << " k " << k;
      if (k < n) {
        ASSERT_GT(magnitude(r.out), 0.0) << fc.name << " k " << k;  // ramped, not cut
        ASSERT_NEAR(r.out.wrist_force_n.z(), 6.0 * (n - k) / n, 1e-9) << fc.name;
      } else {
        ASSERT_EQ(magnitude(r.out), 0.0) << fc.name << " k " << k;
      }
    }
    EXPECT_EQ(r.ctl.state(), State::kFaulted) << fc.name;
    EXPECT_EQ(r.ctl.diagnostics().fault, fc.expected) << fc.name;
    EXPECT_EQ(r.ctl.diagnostics().fault_count, 1U) << fc.name;
  }
}

// Ramps timed by the clock: after an overrun the next tick sends what the ramp is at its time, and
// zero once the ramp's time is over. A ramp counted in ticks stretches when ticks are skipped.
TEST(Controller, FaultRampIsTimedByTheClockThroughSkippedTicks) {
  Rig r;  // fault ramp 10 ms
  r.activate_and_press(6.0, 50);
  ASSERT_NEAR(r.out.wrist_force_n.z(), 6.0, 1e-9);
  const std::uint64_t t0 = r.now_ns;  // the last full command left at t0
  const auto stale_step = [&r](std::uint64_t at_ns) {
    r.now_ns = at_ns;
    r.in.now_ns = at_ns;
    r.in.wrist_time_ns = at_ns;
    r.in.glove_time_ns = at_ns - 60'000'000;  // stale
    r.prev = r.out;
    return r.ctl.step(r.in, r.out);
  };
  EXPECT_EQ(stale_step(t0 + kPeriodNs), StepStatus::kFault);
  EXPECT_NEAR(r.out.wrist_force_n.z(), 6.0 * 0.9, 1e-9);
  EXPECT_EQ(r.ctl.diagnostics().fault_time_ns, t0);
  // Three periods skipped: the ramp is at 4 ms of 10, not at its third tick.
  (void)stale_step(t0 + 4 * kPeriodNs);
  EXPECT_NEAR(r.out.wrist_force_n.z(), 6.0 * 0.6, 1e-9);
  // The next tick after the ramp's time: zero, however few ticks the ramp had.
  (void)stale_step(t0 + 10 * kPeriodNs + 1);
  EXPECT_EQ(magnitude(r.out), 0.0);
  EXPECT_EQ(r.ctl.state(), State::kFaulted);
}

TEST(Controller, RampInIsTimedByTheClockThroughSkippedTicks) {
  Rig r;  // ramp-in 0.5 s
  ASSERT_EQ(r.ctl.enable(), EnableResult::kAccepted);
  for (int i = 0; i < 20 && r.ctl.state() != State::kRampingIn; ++i)
    r.step();
  ASSERT_EQ(r.ctl.state(), State::kRampingIn);
  EXPECT_NEAR(r.ctl.diagnostics().ramp_fraction, 0.002, 1e-12);  // one period of 500
  r.now_ns += 99 * kPeriodNs - kPeriodNs;  // 98 periods skipped, then one tick
  r.step();
  EXPECT_NEAR(r.ctl.diagnostics().ramp_fraction, 0.2, 1e-12);
  r.now_ns += 400 * kPeriodNs - kPeriodNs;
  r.step();
  EXPECT_EQ(r.ctl.state(), State::kActive);
  EXPECT_EQ(r.ctl.diagnostics().ramp_fraction, 1.0);
}

TEST(Controller, FaultRampTimeIsConfigurable) {
  for (double ramp_s : {0.003, 0.0}) {
    Settings s = test_settings();
    s.fault_ramp_s = ramp_s;
    Rig r(s);
    r.activate_and_press(4.0, 20);
    const std::uint32_t n = r.ctl.fault_ramp_ticks();
    EXPECT_EQ(n, static_cast<std::uint32_t>(std::lround(ramp_s * 1e3)));
    r.in.wrist_device_ok = false;
    for (std::uint32_t k = 1; k <= std::max<std::uint32_t>(n, 1); ++k)
      r.step();
    EXPECT_EQ(magnitude(r.out), 0.0) << ramp_s;
  }
}

TEST(Controller, FaultIsLatchedUntilClearedAndReenabled) {
  Rig r;
  r.activate_and_press(3.0, 20);
  r.in.overrun_streak = 5;
  r.step();
  r.in.overrun_streak = 0;
  EXPECT_EQ(r.ctl.state(), State::kFaultStopping);
  EXPECT_FALSE(r.ctl.clear_fault());  // still ramping down
  EXPECT_EQ(r.ctl.enable(), EnableResult::kRefusedFault);
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(r.step(), StepStatus::kFault);
    ASSERT_LE(magnitude(r.out), magnitude(r.prev));
  }
  EXPECT_EQ(magnitude(r.out), 0.0);
  EXPECT_EQ(r.ctl.state(), State::kFaulted);
  EXPECT_TRUE(r.ctl.clear_fault());
  EXPECT_EQ(r.ctl.state(), State::kDisabled);
  EXPECT_EQ(r.ctl.diagnostics().last_fault, FaultReason::kOverrunStreak);
  EXPECT_EQ(r.ctl.diagnostics().fault, FaultReason::kNone);
  // Re-enabling goes through arming again: the 3 N spring holds it off.
  EXPECT_EQ(r.ctl.enable(), EnableResult::kAccepted);
  r.steps(100);
  EXPECT_EQ(r.ctl.state(), State::kArming);
  EXPECT_EQ(magnitude(r.out), 0.0);
}

TEST(Controller, BadInputWhileOffIsReportedNotLatched) {
  Rig r;
  r.in.fingertips[0].tracked_m.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(r.step(), StepStatus::kBadInput);
  EXPECT_EQ(r.ctl.diagnostics().input_fault, FaultReason::kNonFiniteInput);
  EXPECT_EQ(r.ctl.state(), State::kDisabled);
  EXPECT_EQ(r.ctl.enable(), EnableResult::kAccepted);
  for (int i = 0; i < 50; ++i)
    EXPECT_EQ(r.step(), StepStatus::kBadInput);
  EXPECT_EQ(r.ctl.state(), State::kArming);  // never arms on bad input
  r.in.fingertips[0] = pressed_tip(0.0, 0.0, kUp);
  r.steps(10);
  EXPECT_EQ(r.ctl.state(), State::kRampingIn);
}

TEST(Controller, DisableRampsToZeroWithoutAFault) {
  Rig r;
  r.activate_and_press(5.0, 20);
  r.ctl.disable();
  EXPECT_EQ(r.ctl.state(), State::kStopping);
  for (std::uint32_t k = 1; k <= r.ctl.fault_ramp_ticks(); ++k) {
    EXPECT_EQ(r.step(), StepStatus::kOff);
    ASSERT_LE(magnitude(r.out), magnitude(r.prev));
  }
  EXPECT_EQ(magnitude(r.out), 0.0);
  EXPECT_EQ(r.ctl.state(), State::kDisabled);
  EXPECT_EQ(r.ctl.diagnostics().fault_count, 0U);
}

TEST(Controller, EnableDuringStopRearmsAfterTheRamp) {
  Rig r;
  r.activate_and_press(2.0, 20);
  r.ctl.disable();
  EXPECT_EQ(r.ctl.enable(), EnableResult::kAccepted);
  r.press(0.0);
  for (std::uint32_t k = 1; k <= r.ctl.fault_ramp_ticks(); ++k)
    r.step();
  EXPECT_EQ(r.ctl.state(), State::kArming);
}

TEST(Controller, TripLatchesAndRampsDown) {
  Rig r;
  r.activate_and_press(4.0, 20);
  r.ctl.trip(FaultReason::kNone);
  EXPECT_EQ(r.ctl.diagnostics().fault, FaultReason::kExternal);
  for (std::uint32_t k = 1; k <= r.ctl.fault_ramp_ticks(); ++k)
    r.step();
  EXPECT_EQ(magnitude(r.out), 0.0);
  Rig off;
  off.ctl.trip(FaultReason::kWristDeviceError);
  EXPECT_EQ(off.ctl.state(), State::kFaulted);
  EXPECT_EQ(off.ctl.enable(), EnableResult::kRefusedFault);
}

TEST(Controller, WithinLimitsCheck) {
  const Limits l = test_limits();
  ForceCommand c;
  EXPECT_TRUE(within_limits(c, l));
  c.wrist_force_n = Eigen::Vector3d(0.0, 0.0, l.wrist_max_force_n);
  c.finger_tension_n.fill(l.finger_max_tension_n);
  EXPECT_TRUE(within_limits(c, l));
  ForceCommand bad = c;
  bad.wrist_force_n.x() = 0.01;
  EXPECT_FALSE(within_limits(bad, l));
  bad = c;
  bad.finger_tension_n[2] = -1e-9;
  EXPECT_FALSE(within_limits(bad, l));
  bad = c;
  bad.finger_tension_n[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(within_limits(bad, l));
  bad = c;
  bad.wrist_force_n.y() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(within_limits(bad, l));
}

// ---- properties over many random inputs --------------------------------------------------------

double random_value(std::mt19937_64& rng, double scale) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::uniform_int_distribution<int> pick(0, 999);
  std::normal_distribution<double> n(0.0, scale);
  const int p = pick(rng);
  if (p == 0) return nan;
  if (p == 1) return inf;
  if (p == 2) return -inf;
  if (p == 3) return 1e300;
  if (p == 4) return -1e300;
  if (p == 5) return std::numeric_limits<double>::denorm_min();
  return n(rng);
}

TEST(ControllerProperty, NeverAboveALimitNeverPushingAlwaysFinite) {
  std::mt19937_64 rng(20261214);
  const Limits l = test_limits();
  Settings s = test_settings();
  s.ramp_in_s = 0.02;  // spend most ticks with forces on
  Rig r(s, l);
  std::uniform_int_distribution<int> pick(0, 99);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uint64_t active_ticks = 0;
  std::uint64_t faults = 0;
  std::uint64_t nonzero = 0;
  const double wstep =
      std::min(l.wrist_max_force_rate_n_per_s, s.adaptation.wrist_rate_limit_n_per_s) / kRate;
  const double fstep =
      std::min(l.finger_max_tension_rate_n_per_s, s.adaptation.finger_rate_limit_n_per_s) / kRate;
  for (int tick = 0; tick < 100000; ++tick) {
    // Each fingertip: contact with random depth (up to 2 cm), direction, stiffness (up to 5x the
    // device's), damping, velocity and tendon direction; now and then a non-finite or huge value.
    for (auto& t : r.in.fingertips) {
      t.in_contact = pick(rng) < 70;
      t.tracked_m =
          Eigen::Vector3d(random_value(rng, 0.1), random_value(rng, 0.1), random_value(rng, 0.1));
      t.proxy_m = t.tracked_m + Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * 0.02;
      t.tracked_velocity_m_s =
          Eigen::Vector3d(random_value(rng, 0.3), random_value(rng, 0.3), random_value(rng, 0.3));
      t.stiffness_n_per_m = std::abs(random_value(rng, 3000.0));
      t.damping_n_s_per_m = std::abs(random_value(rng, 3.0));
      t.tendon_direction = Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
      if (t.tendon_direction.norm() < 0.5) t.tendon_direction = kUp;
    }
    r.in.wrist_velocity_m_s =
        Eigen::Vector3d(random_value(rng, 0.3), random_value(rng, 0.3), random_value(rng, 0.3));
    r.in.overrun_streak = pick(rng) == 0 ? 3 : 0;
    r.in.wrist_device_ok = pick(rng) != 1 || pick(rng) > 10;
    const State before = r.ctl.state();
    r.step();
    if (pick(rng) == 2) r.in.glove_time_ns = r.now_ns - 60'000'000;  // stale now and then
    const ForceCommand& c = r.out;
    ASSERT_TRUE(c.wrist_force_n.allFinite()) << tick;
    ASSERT_LE(c.wrist_force_n.norm(), l.wrist_max_force_n * (1 + 1e-12)) << tick;
    for (std::size_t i = 0; i < kFingerCount; ++i) {
      ASSERT_TRUE(std::isfinite(c.finger_tension_n[i])) << tick;
      ASSERT_GE(c.finger_tension_n[i], 0.0) << tick;  // a tendon never pushes
      ASSERT_LE(c.finger_tension_n[i], l.finger_max_tension_n * (1 + 1e-12)) << tick;
    }
    const State after = r.ctl.state();
    const bool flowing = (before == State::kRampingIn || before == State::kActive) &&
                         (after == State::kRampingIn || after == State::kActive);
    if (flowing) {
      ++active_ticks;
      // The rate limit holds for every change except a passivity cut (which only reduces).
      if (!(c.wrist_flags & kSatPassivity)) {
        ASSERT_LE((c.wrist_force_n - r.prev.wrist_force_n).norm(), wstep * (1 + 1e-9)) << tick;
      } else {
        ASSERT_LE(c.wrist_force_n.norm(), r.prev.wrist_force_n.norm() + wstep * (1 + 1e-9));
      }
      for (std::size_t i = 0; i < kFingerCount; ++i) {
        if (!(c.finger_flags[i] & kSatPassivity)) {
          ASSERT_LE(std::abs(c.finger_tension_n[i] - r.prev.finger_tension_n[i]),
                    fstep * (1 + 1e-9))
              << tick;
        }
      }
    } else if (after == State::kFaultStopping || after == State::kFaulted) {
      ASSERT_LE(magnitude(c), magnitude(r.prev) + 1e-12) << tick;
    }
    if (magnitude(c) > 0.0) ++nonzero;
    // Keep exploring: clear latched faults and re-enable.
    if (after == State::kFaulted) {
      ++faults;
      ASSERT_TRUE(r.ctl.clear_fault());
    }
    if (r.ctl.state() == State::kDisabled) {
      (void)r.ctl.enable();
      // Arming needs near-zero springs: release the hand for a few ticks.
      for (int k = 0; k < 12; ++k) {
        for (auto& t : r.in.fingertips)
          t = pressed_tip(0.0, 0.0, kUp);
        r.in.overrun_streak = 0;
        r.in.wrist_device_ok = true;
        r.in.wrist_velocity_m_s.setZero();
        r.step();
        ASSERT_EQ(magnitude(r.out), 0.0);
      }
    }
  }
  // The run exercised what it claims to.
  EXPECT_GT(active_ticks, 25000U);
  EXPECT_GT(nonzero, 25000U);
  EXPECT_GT(faults, 50U);
}

TEST(ControllerProperty, StepAllocatesNothing) {
  Rig r;
  r.make_active();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 0.005);
  hapticd::test::ThreadAllocationScope scope;
  for (int tick = 0; tick < 20000; ++tick) {
    r.in.fingertips[1] = pressed_tip(std::abs(n(rng)), 1500.0, kUp);
    r.in.fingertips[2].tracked_velocity_m_s = Eigen::Vector3d(n(rng), n(rng), n(rng));
    if (tick == 10000) r.in.finger_device_ok = false;  // the fault path too
    r.step();
    if (r.ctl.state() == State::kFaulted) {
      r.in.finger_device_ok = true;
      (void)r.ctl.clear_fault();
      (void)r.ctl.enable();
    }
    r.ctl.disable();
    (void)r.ctl.enable();
  }
  EXPECT_EQ(scope.count(), 0U);
}

// ---- the virtual wall through the whole controller ---------------------------------------------

TEST(ControllerWall, DoesNotGainEnergyAtTheDevicesStiffnessAndRateLimits) {
  for (double rate_limit : {1.0e9, 1000.0}) {
    for (bool passivity : {false, true}) {
      Settings s = test_settings();
      s.ramp_in_s = 0.02;
      s.passivity.enabled = passivity;
      s.adaptation.wrist_rate_limit_n_per_s = rate_limit;
      Limits l = test_limits();
      l.max_stiffness_n_per_m = 5000.0;
      Rig r(s, l);
      ASSERT_EQ(r.ctl.enable(), EnableResult::kAccepted);
      auto render = [&](double z, double v) {
        r.in.fingertips[1].tracked_m = Eigen::Vector3d(0.0, 0.0, z);
        r.in.fingertips[1].proxy_m = Eigen::Vector3d(0.0, 0.0, std::max(z, 0.0));
        r.in.fingertips[1].tracked_velocity_m_s = Eigen::Vector3d(0.0, 0.0, v);
        r.in.fingertips[1].stiffness_n_per_m = 5000.0;
        r.in.fingertips[1].in_contact = z < 0.0;
        r.in.wrist_velocity_m_s = Eigen::Vector3d(0.0, 0.0, v);
        r.step();
        return r.out.wrist_force_n.z();
      };
      const double mass = 0.5;
      const double push = 2.0;
      const auto run = testing::simulate_wall(render, mass, push, 0.01, 20000, 1.0 / kRate);
      EXPECT_EQ(r.ctl.state(), State::kActive);
      EXPECT_GE(run.contacts, 5);
      const double bound = 2.0 * l.wrist_max_force_n * (l.wrist_max_force_n + push) / mass * 1e-6;
      if (passivity) {
        EXPECT_LE(run.max_free_j, run.initial_j + bound)
            << "rate " << rate_limit << ": " << run.max_free_j << " vs " << run.initial_j;
      } else {
        EXPECT_GT(run.max_free_j, 1.5 * run.initial_j) << "rate " << rate_limit;
      }
    }
  }
}

}  // namespace
}  // namespace hapticd::force
