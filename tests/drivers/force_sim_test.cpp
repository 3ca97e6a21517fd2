// Simulated CyberForce and CyberGrasp: lifecycle, limits, dynamics, faults.
#include "hapticd/drivers/sim/force_sim.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "alloc_counter.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "test_files.hpp"

using namespace hapticd;
using drivers::Status;

namespace {

std::string dev(const char* n) {
  return std::string(HAPTICD_CONFIG_DIR) + "/devices/" + n;
}

struct ManualClock {
  std::uint64_t t = 1'000'000'000;
  sim::ClockNs fn() {
    return [this] { return t; };
  }
  void advance_ms(double ms) { t += static_cast<std::uint64_t>(ms * 1e6); }
};

sim::WristPath still_at(const Eigen::Vector3d& p) {
  return [p](double) { return p; };
}

/// Allocations the calling thread makes in 1000 ticks at 1 kHz of read then write(`command`) on
/// `unit`, configured and activated first.
template <class State, class Unit, class Command>
std::uint64_t io_allocations(Unit& unit, ManualClock& clk, const Command& command) {
  unit.configure();
  unit.activate();
  State st;
  test::ThreadAllocationScope scope;
  for (int i = 0; i < 1000; ++i) {
    clk.advance_ms(1.0);
    unit.read(st);
    unit.write(command);
  }
  return scope.count();
}

}  // namespace

TEST(SimCyberForce, LifecycleGatesReadAndWrite) {
  ManualClock clk;
  sim::SimCyberForce d(drivers::load_force_device_profile(dev("cyberforce.ini")),
                       still_at({0, 0, 0.1}), clk.fn());
  drivers::WristState st;
  EXPECT_EQ(d.read(st), Status::kNotActive);
  EXPECT_EQ(d.write({1, 0, 0}), Status::kNotActive);
  EXPECT_EQ(d.configure(), Status::kOk);
  EXPECT_EQ(d.read(st), Status::kOk);  // readable when configured
  EXPECT_EQ(d.write({1, 0, 0}), Status::kNotActive);
  EXPECT_EQ(d.activate(), Status::kOk);
  EXPECT_EQ(d.write({1, 0, 0}), Status::kOk);
  EXPECT_EQ(d.deactivate(), Status::kOk);
  EXPECT_EQ(d.commanded_force_n(), Eigen::Vector3d::Zero());
}

TEST(SimCyberForce, FollowsTheScriptedPath) {
  ManualClock clk;
  auto path = sim::waypoint_path({{0.0, {0, 0, 0}}, {2.0, {0.1, 0, 0}}, {4.0, {0, 0, 0}}});
  sim::SimCyberForce d(drivers::load_force_device_profile(dev("cyberforce.ini")), path, clk.fn());
  ASSERT_EQ(d.configure(), Status::kOk);
  drivers::WristState st;
  for (int i = 0; i < 2000; ++i) {  // 2 s at 1 kHz
    clk.advance_ms(1.0);
    ASSERT_EQ(d.read(st), Status::kOk);
  }
  EXPECT_NEAR(st.position_m.x(), 0.1, 0.02);  // lags a little behind the hand's target
  EXPECT_LT(st.position_m.x(), 0.1);
  EXPECT_GT(st.velocity_m_s.x(), 0.0);
}

TEST(SimCyberForce, CommandedForcePushesTheArmAndIsClamped) {
  ManualClock clk;
  const auto prof = drivers::load_force_device_profile(dev("cyberforce.ini"));
  sim::SimCyberForce d(prof, still_at({0, 0, 0.1}), clk.fn());
  ASSERT_EQ(d.configure(), Status::kOk);
  ASSERT_EQ(d.activate(), Status::kOk);
  ASSERT_EQ(d.write({0, 0, 100.0}), Status::kOk);  // far past the peak force
  EXPECT_NEAR(d.commanded_force_n().norm(), prof.max_force_n, 1e-12);
  drivers::WristState st;
  for (int i = 0; i < 3000; ++i) {
    clk.advance_ms(1.0);
    ASSERT_EQ(d.read(st), Status::kOk);
  }
  // Static balance: the hand's spring holds the push: dz = F / k.
  EXPECT_NEAR(st.position_m.z() - 0.1, prof.max_force_n / prof.sim_hand_stiffness_n_per_m, 1e-3);
  EXPECT_EQ(d.write({std::nan(""), 0, 0}), Status::kInvalidArgument);
  EXPECT_EQ(d.commanded_force_n(), Eigen::Vector3d::Zero());
}

// ---- scripted wrist motion files ----------------------------------------------------------

namespace {

std::string motion_error(const std::string& text) {
  const auto prof = drivers::load_force_device_profile(dev("cyberforce.ini"));
  const auto path = test::write_tmp("hapticd-force-sim-test", "m.ini", text);
  return test::error_of([&] { (void)sim::load_wrist_motion(path, prof); });
}

const std::string kGoodMotion =
    "[waypoint.a]\nt_s = 0\nposition_m = 0 0 0.1\n"
    "[waypoint.b]\nt_s = 1\nposition_m = 0.1 0 0.1\n"
    "[waypoint.c]\nt_s = 2\nposition_m = 0 0 0.1\n";

}  // namespace

TEST(WristMotion, ShippedDemoMotionLoadsAndLoops) {
  const auto prof = drivers::load_force_device_profile(dev("cyberforce.ini"));
  const auto motion = sim::load_wrist_motion(
      std::string(HAPTICD_CONFIG_DIR) + "/motions/wrist-explore-demo.ini", prof);
  const auto& wp = motion.waypoints;
  // Palm down: the palmar +z of the wrist frame points down.
  EXPECT_NEAR((motion.orientation * Eigen::Vector3d::UnitZ()).z(), -1.0, 1e-12);
  EXPECT_NEAR((motion.orientation * Eigen::Vector3d::UnitY()).y(), 1.0, 1e-12);
  ASSERT_GE(wp.size(), 4u);
  EXPECT_EQ(wp.front().name, "rest");
  EXPECT_EQ(wp.front().t_s, 0.0);
  const auto path = sim::wrist_motion_path(wp);
  EXPECT_TRUE(path(0.0).isApprox(wp.front().position_m));
  EXPECT_TRUE(path(wp[2].t_s).isApprox(wp[2].position_m));
  // Loops: one period later it is where it was.
  const double period = wp.back().t_s;
  EXPECT_TRUE(path(5.5).isApprox(path(5.5 + period), 1e-9));
}

TEST(WristMotion, TheTourDemosUserLetsTheArmLead) {
  const auto prof = drivers::load_force_device_profile(dev("cyberforce.ini"));
  const auto tour = sim::load_wrist_motion(
      std::string(HAPTICD_CONFIG_DIR) + "/motions/wrist-tour-demo.ini", prof);
  ASSERT_TRUE(tour.hand_stiffness_n_per_m.has_value());
  EXPECT_LT(*tour.hand_stiffness_n_per_m, prof.sim_hand_stiffness_n_per_m);
  const auto explore = sim::load_wrist_motion(
      std::string(HAPTICD_CONFIG_DIR) + "/motions/wrist-explore-demo.ini", prof);
  EXPECT_FALSE(explore.hand_stiffness_n_per_m.has_value()) << "the profile's grip";
}

TEST(WristMotion, InterpolatesLinearlyBetweenWaypoints) {
  const auto prof = drivers::load_force_device_profile(dev("cyberforce.ini"));
  const auto p = test::write_tmp("hapticd-force-sim-test", "good.ini", kGoodMotion);
  const auto m = sim::load_wrist_motion(p, prof);
  EXPECT_TRUE(m.orientation.isApprox(Eigen::Quaterniond::Identity()));
  const auto path = sim::wrist_motion_path(m.waypoints);
  EXPECT_NEAR(path(0.5).x(), 0.05, 1e-12);
  EXPECT_NEAR(path(1.5).x(), 0.05, 1e-12);
  EXPECT_NEAR(path(2.25).x(), 0.025, 1e-12);  // second loop
}

TEST(WristMotion, BadFilesNameFileLineKeyAndValue) {
  const std::string f =
      (std::filesystem::temp_directory_path() / "hapticd-force-sim-test" / "m.ini").string();
  EXPECT_EQ(motion_error(kGoodMotion), "");
  EXPECT_EQ(motion_error("[waypoint.a]\nt_s = 0\nposition_m = 0 0.5 0.1\n"
                         "[waypoint.b]\nt_s = 1\nposition_m = 0 0.5 0.1\n"),
            f + ":3: key 'waypoint.a.position_m' = '0 0.5 0.1': outside the workspace of " +
                dev("cyberforce.ini") + " (axis y)");
  EXPECT_EQ(motion_error("[waypoint.a]\nt_s = 1\nposition_m = 0 0 0\n"
                         "[waypoint.b]\nt_s = 2\nposition_m = 0 0 0\n"),
            f + ":2: key 'waypoint.a.t_s' = '1': the first waypoint must be at t_s = 0");
  EXPECT_EQ(motion_error("[waypoint.a]\nt_s = 0\nposition_m = 0 0 0\n"
                         "[waypoint.b]\nt_s = 0\nposition_m = 0 0 0\n"),
            f + ":5: key 'waypoint.b.t_s' = '0': not after the previous waypoint 'a'");
  EXPECT_EQ(
      motion_error("[waypoint.a]\nt_s = 0\nposition_m = 0 0 0\n"
                   "[waypoint.b]\nt_s = 0.1\nposition_m = 0.2 0 0\n"
                   "[waypoint.c]\nt_s = 10\nposition_m = 0 0 0\n"),
      f + ":6: key 'waypoint.b.position_m' = '0.2 0 0': reached from 'a' at 2.000000 m/s, faster "
          "than 1.000000");
  EXPECT_EQ(
      motion_error("[waypoint.a]\nt_s = 0\nposition_m = 0 0 0\n"
                   "[waypoint.b]\nt_s = 1\nposition_m = 0.1 0 0\n"),
      f + ":6: key 'waypoint.b.position_m' = '0.1 0 0': the last waypoint must be at the first "
          "one's position (the motion loops)");
  EXPECT_EQ(motion_error("[waypoint.a]\nt_s = 0\nposition_m = 0 0 0\n"),
            f + ": at least two [waypoint.NAME] sections");
  EXPECT_EQ(motion_error("[waypoint.a]\nt_s = 0\nposition_m = 0 0\n"
                         "[waypoint.b]\nt_s = 1\nposition_m = 0 0 0\n"),
            f + ":3: key 'waypoint.a.position_m' = '0 0': expected 3 numbers, got 2");
  EXPECT_EQ(motion_error(kGoodMotion + "[path]\nloop = true\n"),
            f + ":11: key 'path.loop' = 'true': unknown section [path] (expected [motion] or "
                "[waypoint.NAME])");
  EXPECT_EQ(motion_error("[motion]\norientation_rpy_deg = 0 400 0\n" + kGoodMotion),
            f + ":2: key 'motion.orientation_rpy_deg' = '0 400 0': angles must be in [-360, 360]");
  EXPECT_EQ(motion_error("[motion]\norientation_rpy_deg = 0 180\n" + kGoodMotion),
            f + ":2: key 'motion.orientation_rpy_deg' = '0 180': expected 3 numbers, got 2");
  EXPECT_EQ(motion_error("[motion]\nhand_stiffness_n_per_m = 0.5\n" + kGoodMotion),
            f + ":2: key 'motion.hand_stiffness_n_per_m' = '0.5': out of range [1, 100000]");
  EXPECT_EQ(motion_error("[motion]\nhand_stiffness_n_per_m = nan\n" + kGoodMotion),
            f + ":2: key 'motion.hand_stiffness_n_per_m' = 'nan': not a finite number");
  EXPECT_EQ(motion_error("[motion]\nspin = 1\n" + kGoodMotion),
            f + ":2: key 'motion.spin' = '1': unknown key in [motion]");
  EXPECT_EQ(motion_error(kGoodMotion + "speed = 2\n"),
            f + ":10: key 'waypoint.c.speed' = '2': unknown key in [waypoint.c]");
  EXPECT_EQ(motion_error("[waypoint.a]\nt_s = x\nposition_m = 0 0 0\n"),
            f + ":2: key 'waypoint.a.t_s' = 'x': not a finite number");
}

TEST(SimCyberForce, StaysInsideTheWorkspace) {
  ManualClock clk;
  const auto prof = drivers::load_force_device_profile(dev("cyberforce.ini"));
  sim::SimCyberForce d(prof, still_at({5.0, 0, 0}), clk.fn());  // the hand aims far outside
  ASSERT_EQ(d.configure(), Status::kOk);
  drivers::WristState st;
  for (int i = 0; i < 3000; ++i) {
    clk.advance_ms(1.0);
    d.read(st);
  }
  EXPECT_LE(st.position_m.x(), prof.workspace_max_m[0]);
  EXPECT_NEAR(st.position_m.x(), prof.workspace_max_m[0], 1e-9);
}

TEST(SimCyberForce, FaultZeroesForceUntilReset) {
  ManualClock clk;
  sim::SimCyberForce d(drivers::load_force_device_profile(dev("cyberforce.ini")),
                       still_at({0, 0, 0}), clk.fn());
  d.configure();
  d.activate();
  d.write({2, 0, 0});
  d.inject_fault();
  drivers::WristState st;
  EXPECT_EQ(d.state(), drivers::DeviceState::kError);
  EXPECT_EQ(d.read(st), Status::kFault);
  EXPECT_EQ(d.write({1, 0, 0}), Status::kFault);
  EXPECT_EQ(d.commanded_force_n(), Eigen::Vector3d::Zero());
  EXPECT_EQ(d.activate(), Status::kNotActive);
  EXPECT_EQ(d.reset(), Status::kOk);
  EXPECT_EQ(d.configure(), Status::kOk);
  EXPECT_EQ(d.activate(), Status::kOk);
}

TEST(SimCyberForce, RequestedFaultLastsItsDurationAndTheArmStaysWhereItWas) {
  ManualClock clk;
  sim::SimCyberForce d(drivers::load_force_device_profile(dev("cyberforce.ini")),
                       still_at({0.1, 0, 0.1}), clk.fn());
  ASSERT_EQ(d.configure(), Status::kOk);
  ASSERT_EQ(d.activate(), Status::kOk);
  drivers::WristState st;
  for (int i = 0; i < 2000; ++i) {  // settle on the path
    clk.advance_ms(1.0);
    ASSERT_EQ(d.read(st), Status::kOk);
  }
  ASSERT_EQ(d.write({2, 0, 0}), Status::kOk);
  std::thread other([&] { d.request_fault(200'000'000); });  // from another thread
  other.join();
  clk.advance_ms(1.0);
  EXPECT_EQ(d.read(st), Status::kFault);  // taken at the next call
  EXPECT_EQ(d.commanded_force_n(), Eigen::Vector3d::Zero());
  EXPECT_EQ(d.write({1, 0, 0}), Status::kFault);
  clk.advance_ms(100.0);
  EXPECT_EQ(d.reset(), Status::kFault);  // the fault condition is still there
  clk.advance_ms(101.0);
  EXPECT_EQ(d.reset(), Status::kOk);
  ASSERT_EQ(d.configure(), Status::kOk);
  ASSERT_EQ(d.activate(), Status::kOk);
  ASSERT_EQ(d.read(st), Status::kOk);
  EXPECT_NEAR(st.position_m.x(), 0.1, 0.01);  // not thrown back to the start of the script
}

TEST(SimCyberGrasp, RequestedFaultLastsItsDuration) {
  ManualClock clk;
  sim::SimCyberGrasp g(drivers::load_force_device_profile(dev("cybergrasp.ini")), clk.fn());
  ASSERT_EQ(g.configure(), Status::kOk);
  ASSERT_EQ(g.activate(), Status::kOk);
  ASSERT_EQ(g.write({1, 1, 1, 1, 1}), Status::kOk);
  g.request_fault(50'000'000);
  drivers::FingerState fs;
  EXPECT_EQ(g.write({1, 1, 1, 1, 1}), Status::kFault);
  EXPECT_EQ(g.read(fs), Status::kFault);
  clk.advance_ms(20.0);
  EXPECT_EQ(g.reset(), Status::kFault);
  clk.advance_ms(31.0);
  EXPECT_EQ(g.reset(), Status::kOk);
  ASSERT_EQ(g.configure(), Status::kOk);
  ASSERT_EQ(g.activate(), Status::kOk);
  ASSERT_EQ(g.read(fs), Status::kOk);
  EXPECT_EQ(fs.tension_n, (std::array<double, 5>{}));
}

TEST(SimCyberForce, ReadWriteDoNotAllocate) {
  ManualClock clk;
  sim::SimCyberForce d(drivers::load_force_device_profile(dev("cyberforce.ini")),
                       sim::waypoint_path({{0.0, {0, 0, 0}}, {1.0, {0.1, 0, 0}}}), clk.fn());
  EXPECT_EQ(io_allocations<drivers::WristState>(d, clk, Eigen::Vector3d(0.1, 0, 0)), 0u);
}

TEST(SimCyberGrasp, FirstOrderLagAndSaturation) {
  ManualClock clk;
  const auto prof = drivers::load_force_device_profile(dev("cybergrasp.ini"));
  sim::SimCyberGrasp g(prof, clk.fn());
  ASSERT_EQ(g.configure(), Status::kOk);
  ASSERT_EQ(g.activate(), Status::kOk);
  ASSERT_EQ(g.write({5.0, 0.0, 100.0, -3.0, 1.0}), Status::kOk);
  drivers::FingerState st;
  clk.advance_ms(prof.sim_time_constant_s * 1000.0);  // one time constant
  ASSERT_EQ(g.read(st), Status::kOk);
  EXPECT_NEAR(st.tension_n[0], 5.0 * (1.0 - std::exp(-1.0)), 1e-9);
  EXPECT_EQ(st.tension_n[3], 0.0);  // pull-only
  clk.advance_ms(1000.0);
  g.read(st);
  EXPECT_NEAR(st.tension_n[0], 5.0, 1e-6);
  EXPECT_NEAR(st.tension_n[2], prof.max_force_n, 1e-6);  // saturated
  for (double t : st.tension_n)
    EXPECT_GE(t, 0.0);
  // deactivate() zeroes the command, not the tension: it lags toward zero (a fault drops it).
  const auto before = st.tension_n;
  ASSERT_EQ(g.deactivate(), Status::kOk);
  EXPECT_EQ(g.write({1, 1, 1, 1, 1}), Status::kNotActive);
  clk.advance_ms(prof.sim_time_constant_s * 1000.0);
  ASSERT_EQ(g.read(st), Status::kOk);  // readable while inactive
  for (std::size_t i = 0; i < 5; ++i)
    EXPECT_NEAR(st.tension_n[i], before[i] * std::exp(-1.0), 1e-9);
  EXPECT_GT(st.tension_n[0], 1.0);
}

TEST(SimCyberGrasp, BadInputAndFaultGoToZero) {
  ManualClock clk;
  sim::SimCyberGrasp g(drivers::load_force_device_profile(dev("cybergrasp.ini")), clk.fn());
  g.configure();
  g.activate();
  g.write({3, 3, 3, 3, 3});
  clk.advance_ms(200);
  EXPECT_EQ(g.write({3, std::numeric_limits<double>::infinity(), 3, 3, 3}),
            Status::kInvalidArgument);
  clk.advance_ms(500);
  drivers::FingerState st;
  g.read(st);
  for (double t : st.tension_n)
    EXPECT_NEAR(t, 0.0, 1e-9);
  g.write({3, 3, 3, 3, 3});
  clk.advance_ms(200);
  g.inject_fault();
  EXPECT_EQ(g.read(st), Status::kFault);
  EXPECT_EQ(g.reset(), Status::kOk);
  EXPECT_EQ(g.configure(), Status::kOk);
  g.read(st);
  for (double t : st.tension_n)
    EXPECT_EQ(t, 0.0);
}

TEST(SimCyberGrasp, ReadWriteDoNotAllocate) {
  ManualClock clk;
  sim::SimCyberGrasp g(drivers::load_force_device_profile(dev("cybergrasp.ini")), clk.fn());
  EXPECT_EQ(io_allocations<drivers::FingerState>(g, clk, std::array<double, 5>{1, 1, 1, 1, 1}), 0u);
}

TEST(SimForceDevices, RefuseTheWrongProfileKind) {
  EXPECT_THROW(sim::SimCyberGrasp(drivers::load_force_device_profile(dev("cyberforce.ini"))),
               std::invalid_argument);
  EXPECT_THROW(sim::SimCyberForce(drivers::load_force_device_profile(dev("cybergrasp.ini")),
                                  still_at({0, 0, 0})),
               std::invalid_argument);
}
