#include "hapticd/force_control/passivity.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "force_fixtures.hpp"
#include "hapticd/force_control/adaptation.hpp"
#include "wall_sim.hpp"

namespace hapticd::force {
namespace {

using testing::pressed_tip;
using testing::simulate_wall;
using testing::test_limits;
using testing::WallRun;

constexpr double kT = 0.001;

TEST(PassivityPort, PassiveFlowIsUntouched) {
  PassivityPort port(1.0);
  bool reduced = true;
  // Force opposing the motion: the user pushes energy in.
  const Eigen::Vector3d f(0.0, 0.0, 2.0);
  const Eigen::Vector3d v(0.0, 0.0, -0.1);
  EXPECT_EQ(port.apply(f, v, kT, reduced), f);
  EXPECT_FALSE(reduced);
  // Next tick: the observer books the held force's work, 2 N * 0.1 mm.
  EXPECT_EQ(port.apply(f, v, kT, reduced), f);
  EXPECT_NEAR(port.energy_j(), 2.0 * 0.1 * kT, 1e-15);
}

TEST(PassivityPort, ActiveFlowIsCutToTheStoredEnergy) {
  PassivityPort port(1.0);
  bool reduced = false;
  const Eigen::Vector3d v_in(0.0, 0.0, -0.1);
  (void)port.apply(Eigen::Vector3d(0.0, 0.0, 2.0), v_in, kT, reduced);
  (void)port.apply(Eigen::Vector3d(0.0, 0.0, 2.0), v_in, kT, reduced);
  const double stored = port.energy_j();  // 0.2 mJ
  // Now the finger leaves at 1 m/s with 2 N: 2 mJ predicted, only 0.2 mJ (minus the first
  // period's 2 N * 1 mm... paid by the observer) available.
  const Eigen::Vector3d f(0.5, 0.0, 2.0);
  const Eigen::Vector3d v_out(0.0, 0.0, 1.0);
  const Eigen::Vector3d g = port.apply(f, v_out, kT, reduced);
  EXPECT_TRUE(reduced);
  const double available = std::max(stored - kT * 2.0 * 1.0, 0.0);
  EXPECT_NEAR(kT * g.dot(v_out), available, 1e-15);
  EXPECT_LE(g.norm(), f.norm());
  EXPECT_DOUBLE_EQ(g.x(), 0.5);  // only the component along v is cut
}

TEST(PassivityPort, NeverGrowsTheForceAndNeverPushesAScalarPort) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n(0.0, 1.0);
  PassivityPort port3(0.01);
  PassivityPort port1(0.01);
  for (int i = 0; i < 100000; ++i) {
    const Eigen::Vector3d f(n(rng) * 5, n(rng) * 5, n(rng) * 5);
    const Eigen::Vector3d v(n(rng) * 0.2, n(rng) * 0.2, n(rng) * 0.2);
    bool reduced = false;
    const Eigen::Vector3d g = port3.apply(f, v, kT, reduced);
    ASSERT_LE(g.norm(), f.norm() * (1 + 1e-12));
    ASSERT_LE(port3.energy_j(), 0.01);
    const double t = std::abs(n(rng)) * 5;
    const double s = port1.apply(t, n(rng) * 0.2, kT, reduced);
    ASSERT_GE(s, 0.0);
    ASSERT_LE(s, t);
  }
}

TEST(PassivityPort, NonFiniteGivesZero) {
  PassivityPort port;
  bool reduced = false;
  const Eigen::Vector3d f =
      port.apply(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(std::nan(""), 0, 0), kT, reduced);
  EXPECT_TRUE(reduced);
  EXPECT_EQ(f, Eigen::Vector3d::Zero());
}

// ---- the sampled virtual wall, with the adaptation stage and the passivity ports --------------

constexpr double kMass = 0.5;    // kg: hand plus the arm's moving mass
constexpr double kPush = 2.0;    // N: the user leans on the wall
constexpr double kStart = 0.01;  // m above the wall
constexpr int kTicks = 20000;    // 20 s at 1 kHz

enum class Port { kWrist, kFinger };

WallRun run_wall(Port which, bool passivity, double stiffness) {
  Limits limits = test_limits();
  limits.max_stiffness_n_per_m = stiffness;
  Adapter adapter(limits, 1000.0, {});
  PassivityPort port(0.05);
  const Eigen::Vector3d up(0.0, 0.0, 1.0);
  auto render = [&](double z, double v) {
    std::array<FingertipInput, kFingerCount> tips;
    for (auto& t : tips)
      t = pressed_tip(0.0, 0.0, up);
    tips[1].tracked_m = Eigen::Vector3d(0.0, 0.0, z);
    tips[1].proxy_m = Eigen::Vector3d(0.0, 0.0, std::max(z, 0.0));
    tips[1].tracked_velocity_m_s = Eigen::Vector3d(0.0, 0.0, v);
    tips[1].stiffness_n_per_m = stiffness;
    tips[1].in_contact = z < 0.0;
    std::array<Eigen::Vector3d, kFingerCount> f;
    std::array<std::uint16_t, kFingerCount> flags{};
    ForceCommand cmd;
    adapter.fingertip_forces(tips, f, flags);
    adapter.command(f, testing::tendons_of(tips), 1.0, flags, cmd);
    bool reduced = false;
    if (which == Port::kWrist) {
      if (passivity) cmd.wrist_force_n = port.apply(cmd.wrist_force_n, up * v, kT, reduced);
      cmd.finger_tension_n.fill(0.0);
    } else {
      if (passivity) cmd.finger_tension_n[1] = port.apply(cmd.finger_tension_n[1], v, kT, reduced);
      cmd.wrist_force_n.setZero();
    }
    adapter.commit(cmd);
    return which == Port::kWrist ? cmd.wrist_force_n.z() : cmd.finger_tension_n[1];
  };
  return simulate_wall(render, kMass, kPush, kStart, kTicks, kT);
}

// The bound on what the one-period prediction can miss: |f| |a| T^2 per tick, twice over.
double prediction_bound_j(double max_force_n) {
  return 2.0 * max_force_n * (max_force_n + kPush) / kMass * kT * kT;
}

TEST(VirtualWall, WithoutPassivityTheSampledWallGainsEnergy) {
  // The check the passivity test relies on: the plain sampled spring is active.
  const WallRun r = run_wall(Port::kWrist, false, 2000.0);
  EXPECT_GE(r.contacts, 5);
  EXPECT_GT(r.max_free_j, 1.5 * r.initial_j) << r.max_free_j << " vs " << r.initial_j;
}

TEST(VirtualWall, WristPortWithPassivityDoesNotGainEnergy) {
  for (double k : {500.0, 2000.0, 10000.0}) {
    const WallRun r = run_wall(Port::kWrist, true, k);
    EXPECT_GE(r.contacts, 5) << k;
    EXPECT_LE(r.max_free_j, r.initial_j + prediction_bound_j(test_limits().wrist_max_force_n))
        << "k = " << k << ": " << r.max_free_j << " vs " << r.initial_j;
    EXPECT_LT(r.max_depth_m, 0.02) << k;  // the wall still holds
  }
}

TEST(VirtualWall, TendonPortWithPassivityDoesNotGainEnergy) {
  const WallRun plain = run_wall(Port::kFinger, false, 2000.0);
  EXPECT_GT(plain.max_free_j, 1.5 * plain.initial_j);
  for (double k : {500.0, 2000.0, 10000.0}) {
    const WallRun r = run_wall(Port::kFinger, true, k);
    EXPECT_GE(r.contacts, 5) << k;
    EXPECT_LE(r.max_free_j, r.initial_j + prediction_bound_j(test_limits().finger_max_tension_n))
        << "k = " << k << ": " << r.max_free_j << " vs " << r.initial_j;
  }
}

}  // namespace
}  // namespace hapticd::force
