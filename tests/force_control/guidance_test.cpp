// Guidance: the guide path (CSV, geometry), the fixture's force, and the controller with it.
#include "hapticd/force_control/guidance.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "force_fixtures.hpp"
#include "hapticd/force_control/controller.hpp"
#include "test_files.hpp"

namespace hapticd::force {
namespace {

// A still point (an Eigen vector from {} is uninitialised, not zero).
const Eigen::Vector3d kStill = Eigen::Vector3d::Zero();

using testing::pressed_tip;
using testing::test_limits;

const double kNaN = std::numeric_limits<double>::quiet_NaN();

/// An L along +x then +y, 2 cm corridor.
GuidePath ell() {
  return GuidePath({{0, 0, 0}, {0.1, 0, 0}, {0.1, 0.1, 0}}, 0.02, "ell");
}

/// Fixture settings: wall stiffness, damping, pull, cap.
GuideSettings fixture(double k, double b, double pull = 0.0, double cap = 3.0) {
  GuideSettings s;
  s.stiffness_n_per_m = k;
  s.damping_n_s_per_m = b;
  s.pull_n = pull;
  s.max_force_n = cap;
  return s;
}

std::string parse_error(const std::string& text) {
  return hapticd::test::error_of([&] { (void)parse_guide_path(text, "p.csv"); });
}

// ---- path file -------------------------------------------------------------------------------

TEST(GuidePathFile, ParsesCommentsRadiusHeaderAndPoints) {
  const GuidePath p = parse_guide_path(
      "# a tour\n\ncorridor_radius_m, 0.015\r\nx_m,y_m,z_m\n0,0,0\n 0.1 ,0,0\n# end\n", "t.csv");
  ASSERT_EQ(p.points_m().size(), 2U);
  EXPECT_DOUBLE_EQ(p.corridor_radius_m(), 0.015);
  EXPECT_NEAR(p.length_m(), 0.1, 1e-12);
  EXPECT_EQ(p.source(), "t.csv");
}

TEST(GuidePathFile, HostileFilesNameFileLineAndColumn) {
  const std::string head = "corridor_radius_m,0.02\nx_m,y_m,z_m\n";
  // A trailing comment after a number is not a number: the column is that field's.
  EXPECT_EQ(parse_error(head + "0,0,0\n0.1,0,0 # no\n").substr(0, 12), "p.csv:4:7: z");
  EXPECT_EQ(parse_error(head + "0,0,0\n0,nan,0\n").substr(0, 12), "p.csv:4:3: y");
  EXPECT_EQ(parse_error(head + "0,0,0\n0,0,1e9\n").substr(0, 12), "p.csv:4:5: z");
  EXPECT_EQ(parse_error(head + "0,0,0\n0,0\n").substr(0, 10), "p.csv:4:3:");
  EXPECT_NE(parse_error(head + "0,0,0\n0,0,0.1,4\n").find("p.csv:4:"), std::string::npos);
  EXPECT_EQ(parse_error(head + "0,0,0\n0,0,0\n").substr(0, 10), "p.csv:4:1:");
  EXPECT_EQ(parse_error(head + "0,0,0\n").substr(0, 10), "p.csv:4:1:");
  EXPECT_EQ(parse_error("corridor_radius_m,5\nx_m,y_m,z_m\n").substr(0, 11), "p.csv:1:19:");
  EXPECT_EQ(parse_error("corridor_radius_m,-0.01\n").substr(0, 11), "p.csv:1:19:");
  EXPECT_EQ(parse_error("x_m,y_m,z_m\n0,0,0\n").substr(0, 10), "p.csv:1:1:");
  EXPECT_EQ(parse_error("corridor_radius_m,0.02\nx,y,z\n").substr(0, 10), "p.csv:2:1:");
  EXPECT_EQ(parse_error(head + "0,0,0\n0,\x01,0\n").substr(0, 10), "p.csv:4:3:");
  EXPECT_EQ(parse_error("").substr(0, 10), "p.csv:1:1:");
  EXPECT_EQ(parse_error(head + "0,0,0\n0,0,0.1\n"), "");
  // Every message says what was wrong and the value.
  EXPECT_NE(parse_error(head + "0,0,0\n0,abc,0\n").find("'abc'"), std::string::npos);
}

TEST(GuidePathFile, MissingAndHugeFilesAreErrors) {
  EXPECT_THROW((void)load_guide_path("/nonexistent/path.csv"), std::runtime_error);
  std::string big = "corridor_radius_m,0.02\nx_m,y_m,z_m\n";
  for (std::size_t i = 0; i <= kMaxGuidePoints; ++i)
    big += std::to_string(static_cast<double>(i) * 2e-4) + ",0,0\n";
  EXPECT_NE(parse_error(big).find("more than 10000 points"), std::string::npos);
}

TEST(GuidePathFile, ConstructorChecksItsArguments) {
  EXPECT_THROW(GuidePath({{0, 0, 0}}, 0.02, "x"), std::invalid_argument);
  EXPECT_THROW(GuidePath({{0, 0, 0}, {0, 0, kNaN}}, 0.02, "x"), std::invalid_argument);
  EXPECT_THROW(GuidePath({{0, 0, 0}, {0, 0, 1}}, 0.0, "x"), std::invalid_argument);
  EXPECT_THROW(GuidePath({{0, 0, 0}, {0, 0, 1e-6}}, 0.02, "x"), std::invalid_argument);
}

// ---- geometry --------------------------------------------------------------------------------

TEST(GuidePathGeometry, NearestPointOnSegmentsAndCorners) {
  const GuidePath p = ell();
  PathPoint n = p.nearest({0.05, 0.03, 0.0});
  EXPECT_NEAR(n.distance_m, 0.03, 1e-12);
  EXPECT_TRUE(n.point_m.isApprox(Eigen::Vector3d(0.05, 0, 0)));
  EXPECT_TRUE(n.tangent.isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_NEAR(n.arc_m, 0.05, 1e-12);
  n = p.nearest({0.13, 0.06, 0.04});
  EXPECT_EQ(n.segment, 1U);
  EXPECT_NEAR(n.distance_m, 0.05, 1e-12);
  EXPECT_NEAR(n.arc_m, 0.16, 1e-12);
  // Before the start and past the corner: the end points.
  n = p.nearest({-0.03, -0.04, 0.0});
  EXPECT_NEAR(n.distance_m, 0.05, 1e-12);
  n = p.nearest({0.13, -0.04, 0.0});
  EXPECT_NEAR(n.distance_m, 0.05, 1e-12);
  EXPECT_TRUE(std::isnan(p.nearest({kNaN, 0, 0}).distance_m));
}

TEST(GuidePathGeometry, NearestAgreesWithDenseSampling) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 12; ++i)
    pts.emplace_back(u(rng), u(rng), u(rng));
  const GuidePath p(pts, 0.02, "random");
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    double best = 1e9;
    for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
      for (int k = 0; k <= 2000; ++k) {
        const Eigen::Vector3d s = pts[i] + (pts[i + 1] - pts[i]) * (k / 2000.0);
        best = std::min(best, (x - s).norm());
      }
    }
    const PathPoint n = p.nearest(x);
    EXPECT_LE(n.distance_m, best + 1e-12);
    EXPECT_GE(n.distance_m, best - 2e-4);  // the sampling's own error
    EXPECT_NEAR((x - n.point_m).norm(), n.distance_m, 1e-12);
  }
}

/// The hierarchy's answer is the exhaustive search's, bit for bit (point, segment, arc), with
/// any hint.
void expect_same_as_exhaustive(const GuidePath& p, const Eigen::Vector3d& x, std::size_t hint) {
  const PathPoint want = p.nearest_exhaustive(x);
  const PathPoint got = p.nearest(x, hint);
  ASSERT_EQ(got.segment, want.segment) << x.transpose() << " hint " << hint;
  ASSERT_EQ(got.distance_m, want.distance_m) << x.transpose() << " hint " << hint;
  ASSERT_EQ(got.point_m, want.point_m) << x.transpose() << " hint " << hint;
  ASSERT_EQ(got.arc_m, want.arc_m);
  ASSERT_EQ(got.tangent, want.tangent);
}

/// The benchmark's coil (tests/bench/force_control): 0.1 mm of rise per point.
GuidePath coil(std::size_t n, double rise_m) {
  return testing::helix_path(n, rise_m, "coil");
}

TEST(GuidePathGeometry, TheHierarchyGivesTheExhaustiveNearestOnRandomQueries) {
  // A long random walk (crossing itself), queries all around it, hints good and bad.
  std::mt19937 rng(11);
  std::normal_distribution<double> step(0.0, 0.01);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::vector<Eigen::Vector3d> pts{Eigen::Vector3d::Zero()};
  for (int i = 0; i < 999; ++i)
    pts.push_back(pts.back() + Eigen::Vector3d(step(rng), step(rng), step(rng)) +
                  Eigen::Vector3d(1e-3, 0, 0));
  const GuidePath p(pts, 0.02, "walk");
  ASSERT_EQ(p.segments().size(), 999U);
  for (int q = 0; q < 2000; ++q) {
    const Eigen::Vector3d x(u(rng) + 0.5, u(rng), u(rng));
    for (std::size_t hint : {std::size_t{0}, static_cast<std::size_t>(q) % 999, std::size_t{5000}})
      expect_same_as_exhaustive(p, x, hint);
  }
  // Points on the path and at its vertices (ties between two segments at a corner).
  for (std::size_t i = 0; i < pts.size(); i += 7) {
    expect_same_as_exhaustive(p, pts[i], 0);
    expect_same_as_exhaustive(p, pts[i], i);
  }
}

TEST(GuidePathGeometry, TheHierarchyGivesTheExhaustiveNearestOnTheCoil) {
  // The worst case of the old search: 1000 points winding 32 times about the queries, every
  // segment about as near; and a flat circle (every segment exactly as near to its centre).
  const GuidePath c = coil(1000, 1e-4);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int q = 0; q < 2000; ++q) {
    const Eigen::Vector3d x(0.3 + 0.05 * u(rng), 0.1 * u(rng), 0.9 + 0.05 * u(rng));
    expect_same_as_exhaustive(c, x, static_cast<std::size_t>(q) % 999);
  }
  std::vector<Eigen::Vector3d> ring;
  for (int k = 0; k < 64; ++k) {
    const double a = 2.0 * M_PI * k / 64.0;
    ring.emplace_back(0.05 * std::cos(a), 0.05 * std::sin(a), 0.0);
  }
  ring.push_back(ring.front());
  const GuidePath r(ring, 0.02, "ring");
  for (std::size_t hint : {0, 10, 63})
    expect_same_as_exhaustive(r, Eigen::Vector3d::Zero(), hint);
  // A single segment (the hierarchy is one leaf).
  const GuidePath one({{0, 0, 0}, {0.1, 0, 0}}, 0.02, "one");
  expect_same_as_exhaustive(one, {0.05, 0.2, 0}, 0);
}

TEST(GuidePathGeometry, TheSearchIsNotLinearInThePathsLength) {
  // A hand near a long tour visits a few leaves of it, not every segment: on a 10000-point
  // wandering tour, queries near it cost a few dozen segments (the exhaustive search: 9999).
  std::mt19937 rng(3);
  std::normal_distribution<double> step(0.0, 0.002);
  std::vector<Eigen::Vector3d> pts{Eigen::Vector3d(-1.5, 0, 0)};
  for (int i = 0; i < 9999; ++i)
    pts.push_back(pts.back() + Eigen::Vector3d(3e-4, step(rng), step(rng)));
  const GuidePath p(pts, 0.02, "long");
  std::uniform_int_distribution<std::size_t> at(0, pts.size() - 1);
  std::normal_distribution<double> off(0.0, 0.02);
  std::size_t worst = 0;
  std::size_t total = 0;
  for (int q = 0; q < 1000; ++q) {
    const Eigen::Vector3d x = pts[at(rng)] + Eigen::Vector3d(off(rng), off(rng), off(rng));
    std::size_t visited = 0;
    (void)p.nearest(x, 0, &visited);
    worst = std::max(worst, visited);
    total += visited;
  }
  const std::size_t tour_mean = total / 1000;
  EXPECT_LT(tour_mean, 50U) << "mean segments visited";
  EXPECT_LT(worst, 300U);
  // The coil: the hand inside it sees many turns about as near; still a fraction of them.
  const GuidePath c = coil(1000, 1e-4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  total = 0;
  for (int q = 0; q < 1000; ++q) {
    const Eigen::Vector3d x(0.3 + 0.05 * u(rng), 0.1 * u(rng), 0.9 + 0.05 * u(rng));
    std::size_t visited = 0;
    (void)c.nearest(x, 0, &visited);
    total += visited;
  }
  const std::size_t coil_mean = total / 1000;
  EXPECT_LT(coil_mean, 100U) << "mean segments visited on the coil";
  std::printf("visited per query: long tour mean %zu worst %zu of 9999; coil mean %zu of 999\n",
              tour_mean, worst, coil_mean);
}

TEST(GuidePathGeometry, NearestAllocatesNothing) {
  const GuidePath p = ell();
  const GuideSettings s;
  hapticd::test::ThreadAllocationScope counter;
  double sum = 0.0;
  for (int i = 0; i < 100; ++i) {
    sum += p.nearest({0.01 * i, 0.03, 0}).distance_m;
    sum += guide_force(p, s, {0.01 * i, 0.03, 0}, {0.1, 0, 0}).force_n.norm();
  }
  EXPECT_EQ(counter.count(), 0U);
  EXPECT_GT(sum, 0.0);
}

// ---- the fixture's force ---------------------------------------------------------------------

TEST(GuideForce, ZeroInTheFreeHalfSpringFromThereTowardThePath) {
  const GuidePath p = ell();
  const GuideSettings s = fixture(100.0, 0.0);
  ASSERT_EQ(kGuideFreeFraction, 0.5);  // the wall starts at 1 cm of the 2 cm corridor
  GuideForce g = guide_force(p, s, {0.05, 0.009, 0}, Eigen::Vector3d::Zero());
  EXPECT_TRUE(g.inside);
  EXPECT_EQ(g.force_n.norm(), 0.0);
  g = guide_force(p, s, {0.05, 0.015, 0}, Eigen::Vector3d::Zero());
  EXPECT_TRUE(g.inside);
  EXPECT_NEAR(g.force_n.y(), -100.0 * 0.005, 1e-12);
  g = guide_force(p, s, {0.05, 0.03, 0}, Eigen::Vector3d::Zero());
  EXPECT_FALSE(g.inside);
  EXPECT_NEAR(g.force_n.y(), -100.0 * 0.02, 1e-12);  // 2 cm past the free half, toward -y
  EXPECT_NEAR(g.force_n.x(), 0.0, 1e-12);
  g = guide_force(p, s, {0.05, 0.0, -0.03}, Eigen::Vector3d::Zero());
  EXPECT_NEAR(g.force_n.z(), 100.0 * 0.02, 1e-12);
}

TEST(GuideForce, DampingActsOnTheRadialSpeedAndNeverPushesOut) {
  const GuidePath p = ell();
  const GuideSettings s = fixture(200.0, 5.0, 0.0, 8.0);
  const Eigen::Vector3d at(0.05, 0.03, 0);
  const double rest = guide_force(p, s, at, Eigen::Vector3d::Zero()).force_n.y();
  const double leaving = guide_force(p, s, at, {0, 0.1, 0}).force_n.y();
  const double tangential = guide_force(p, s, at, {0.1, 0, 0}).force_n.y();
  EXPECT_NEAR(leaving, rest - 0.5, 1e-12);
  EXPECT_NEAR(tangential, rest, 1e-12);
  // Coming back fast: damping exceeds the spring, but the wall only pulls toward the path.
  const GuideForce back = guide_force(p, s, at, {0, -1.0, 0});
  EXPECT_EQ(back.force_n.norm(), 0.0);
}

TEST(GuideForce, PullAlongTheTangentFadesAtTheEndAndFarOff) {
  const GuidePath p = ell();
  const GuideSettings s = fixture(0.0, 0.0, 0.5);
  EXPECT_TRUE(
      guide_force(p, s, {0.05, 0.01, 0}, kStill).force_n.isApprox(Eigen::Vector3d(0.5, 0, 0)));
  EXPECT_TRUE(
      guide_force(p, s, {0.11, 0.05, 0}, kStill).force_n.isApprox(Eigen::Vector3d(0, 0.5, 0)));
  // Half a radius before the end: half the pull; at the end: none.
  EXPECT_NEAR(guide_force(p, s, {0.1, 0.09, 0}, kStill).force_n.norm(), 0.25, 1e-9);
  EXPECT_NEAR(guide_force(p, s, {0.1, 0.12, 0}, kStill).force_n.norm(), 0.0, 1e-12);
  // 1.5 radii off: half; 2 radii off: none.
  EXPECT_NEAR(guide_force(p, s, {0.05, 0.03, 0}, kStill).force_n.norm(), 0.25, 1e-9);
  EXPECT_NEAR(guide_force(p, s, {0.05, 0.05, 0}, kStill).force_n.norm(), 0.0, 1e-12);
}

TEST(GuideForce, CappedAndNonFiniteInputGivesZero) {
  const GuidePath p = ell();
  GuideSettings s;
  s.stiffness_n_per_m = 2000.0;
  s.max_force_n = 1.5;
  EXPECT_NEAR(guide_force(p, s, {0.05, 0.5, 0}, kStill).force_n.norm(), 1.5, 1e-12);
  for (const Eigen::Vector3d& bad :
       {Eigen::Vector3d(kNaN, 0, 0),
        Eigen::Vector3d(0, std::numeric_limits<double>::infinity(), 0)}) {
    EXPECT_EQ(guide_force(p, s, bad, kStill).force_n.norm(), 0.0);
    EXPECT_EQ(guide_force(p, s, {0.05, 0.5, 0}, bad).force_n.norm(), 0.0);
  }
}

TEST(GuideForce, SettingsOutOfRangeAreRefusedByName) {
  GuideSettings s;
  EXPECT_NO_THROW(validate_guide_settings(s));
  s.stiffness_n_per_m = 5000.0;
  try {
    validate_guide_settings(s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stiffness_n_per_m' = 5000"), std::string::npos);
  }
  s = {};
  s.pull_n = kNaN;
  EXPECT_THROW(validate_guide_settings(s), std::invalid_argument);
  s = {};
  s.max_force_n = 0.0;
  EXPECT_THROW(validate_guide_settings(s), std::invalid_argument);
}

TEST(GuideForce, ContactWinsNoComponentIntoASurface) {
  const Eigen::Vector3d up(0, 0, 1);
  const Eigen::Vector3d f = without_push_into({1.0, 0.0, -2.0}, &up, 1);
  EXPECT_TRUE(f.isApprox(Eigen::Vector3d(1.0, 0.0, 0.0)));
  // Lifting off is kept.
  EXPECT_TRUE(without_push_into({0, 0, 2.0}, &up, 1).isApprox(Eigen::Vector3d(0, 0, 2.0)));
  // Into a corner of two surfaces (floor and a wall facing -x): only the free direction remains.
  const Eigen::Vector3d two[2] = {up, {-1, 0, 0}};
  const Eigen::Vector3d c = without_push_into({1.0, 1.0, -1.0}, two, 2);
  EXPECT_GE(c.dot(two[0]), -1e-12);
  EXPECT_GE(c.dot(two[1]), -1e-12);
  EXPECT_NEAR(c.y(), 1.0, 1e-12);
  // Random normals and forces: never a component into any of them.
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int t = 0; t < 2000; ++t) {
    Eigen::Vector3d normals[5];
    for (auto& v : normals)
      v = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    const auto count = static_cast<std::size_t>(t % 6);
    const Eigen::Vector3d g = without_push_into({n(rng), n(rng), n(rng)}, normals, count);
    for (std::size_t i = 0; i < count; ++i)
      EXPECT_GE(g.dot(normals[i]), -1e-9);
  }
}

// ---- in the controller ------------------------------------------------------------------------

struct GuidedRig {
  explicit GuidedRig(const Limits& l = test_limits()) : ctl(l, settings(), 1000.0) {
    for (auto& t : in.fingertips)
      t = pressed_tip(0.0, 0.0, Eigen::Vector3d::UnitZ());
  }
  static Settings settings() {
    Settings s;
    s.ramp_in_s = 0.1;
    return s;
  }
  void step(int n = 1) {
    for (int i = 0; i < n; ++i) {
      now_ns += 1'000'000;
      in.now_ns = in.glove_time_ns = in.wrist_time_ns = now_ns;
      (void)ctl.step(in, out);
    }
  }
  void active() {
    (void)ctl.enable();
    step(200);
    ASSERT_EQ(ctl.state(), State::kActive);
  }
  /// A copy of `g` held by the rig and given to the controller, then `n` ticks.
  void guide(const Guidance& g, int n) {
    ctl.set_guidance(&held.emplace(g));
    step(n);
  }
  /// The index fingertip (the guided one) at `p`.
  void index_at(const Eigen::Vector3d& p) {
    in.fingertips[kGuidedFinger].tracked_m = p;
    in.fingertips[kGuidedFinger].proxy_m = p;
  }
  std::optional<Guidance> held;  // before ctl: it outlives the controller that points at it
  ForceController ctl;
  ForceInput in{};
  ForceCommand out{};
  std::uint64_t now_ns = 1'000'000'000;
};

Guidance guidance(double k, double pull = 0.0) {
  return Guidance{ell(), fixture(k, 0.0, pull), true, false};
}

TEST(GuidedController, MeasuresWhereAlongThePathOnlyWhileForcesFlow) {
  GuidedRig r;
  r.active();
  r.index_at({0.05, 0.02, 0});
  r.guide(guidance(200.0), 10);
  EXPECT_NEAR(r.ctl.diagnostics().guide_distance_m, 0.02, 1e-12);
  EXPECT_NEAR(r.ctl.diagnostics().guide_arc_m, 0.05, 1e-12);
  EXPECT_NEAR(r.ctl.diagnostics().guide_length_m, 0.2, 1e-12);
  // Forces faulted: guidance is not computed, and nothing of the last guided tick is kept.
  r.ctl.trip(FaultReason::kExternal);
  r.step(20);
  EXPECT_EQ(r.ctl.diagnostics().guide_distance_m, 0.0);
  EXPECT_EQ(r.ctl.diagnostics().guide_arc_m, 0.0);
  EXPECT_EQ(r.ctl.diagnostics().guide_length_m, 0.0);
  EXPECT_FALSE(r.ctl.diagnostics().guide_inside);
  EXPECT_EQ(r.ctl.diagnostics().guide_force_n, 0.0);
}

TEST(GuidedController, RampsInAndOutOverTheRampTimeAndAddsToTheWrist) {
  GuidedRig r;
  r.active();
  r.index_at({0.05, 0.02, 0});  // 1 cm past the free half
  const Guidance on = guidance(200.0);
  r.ctl.set_guidance(&on);
  r.step(50);
  EXPECT_NEAR(r.ctl.diagnostics().guide_fraction, 0.5, 0.02);
  EXPECT_NEAR(r.out.wrist_force_n.y(), -1.0, 0.05);
  r.step(60);
  EXPECT_DOUBLE_EQ(r.ctl.diagnostics().guide_fraction, 1.0);
  EXPECT_NEAR(r.out.wrist_force_n.y(), -2.0, 1e-9);
  EXPECT_NEAR(r.ctl.diagnostics().guide_distance_m, 0.02, 1e-12);
  EXPECT_TRUE(r.ctl.diagnostics().guide_inside);
  Guidance off = on;
  off.on = false;
  r.ctl.set_guidance(&off);
  r.step(50);
  EXPECT_NEAR(r.out.wrist_force_n.y(), -1.0, 0.05);
  r.step(60);
  EXPECT_EQ(r.out.wrist_force_n.norm(), 0.0);
  EXPECT_EQ(r.ctl.state(), State::kActive);
}

TEST(GuidedController, WithinTheDeviceLimitsAndRateLimited) {
  GuidedRig r;
  r.active();
  r.index_at({0.05, 1.0, 0});  // far off: the fixture's cap, then the device's
  GuideSettings s;
  s.stiffness_n_per_m = 2000.0;
  s.max_force_n = 8.0;
  const Guidance g{ell(), s, true, false};
  r.ctl.set_guidance(&g);
  double prev = 0.0;
  const double step_max = test_limits().wrist_max_force_rate_n_per_s * 1e-3;
  for (int i = 0; i < 300; ++i) {
    r.step();
    const double f = r.out.wrist_force_n.norm();
    EXPECT_LE(f, test_limits().wrist_max_force_n + 1e-9);
    EXPECT_LE(std::abs(f - prev), step_max + 1e-9);
    prev = f;
  }
  EXPECT_NEAR(prev, 8.0, 1e-9);
  // A stiffness above the device's is limited to it (and flagged).
  Limits soft = test_limits();
  soft.max_stiffness_n_per_m = 500.0;
  GuidedRig r2(soft);
  r2.active();
  r2.index_at({0.05, 0.011, 0});  // 1 mm past the free half
  const Guidance g2{ell(), fixture(2000.0, 0.0), true, false};
  r2.ctl.set_guidance(&g2);
  r2.step(200);
  EXPECT_NEAR(r2.out.wrist_force_n.norm(), 0.5, 1e-9);
  EXPECT_NE(r2.out.wrist_flags & kSatStiffness, 0);
}

TEST(GuidedController, NeverPushesIntoATouchedSurface) {
  GuidedRig r;
  r.active();
  // The index is on a floor (contact force +z) and 3 cm below the path: guidance pulls up and
  // sideways; a path below the floor would pull down, which is removed.
  r.in.fingertips[kGuidedFinger] = pressed_tip(0.001, 1000.0, Eigen::Vector3d::UnitZ());
  r.in.fingertips[kGuidedFinger].tracked_m += Eigen::Vector3d(0.05, 0.0, 0.0);
  r.in.fingertips[kGuidedFinger].proxy_m += Eigen::Vector3d(0.05, 0.0, 0.0);
  const Guidance below{GuidePath({{0, 0, -0.1}, {0.1, 0, -0.1}}, 0.02, "below"),
                       fixture(500.0, 0.0), true, false};
  r.ctl.set_guidance(&below);
  r.step(300);
  // The contact's 1 N up stays; the guidance's pull down into the floor is gone.
  EXPECT_NEAR(r.out.wrist_force_n.z(), 1.0, 1e-6);
  EXPECT_GE(r.ctl.diagnostics().guide_distance_m, 0.09);
  EXPECT_NEAR(r.ctl.diagnostics().guide_force_n, 0.0, 1e-9);
}

TEST(GuidedController, NonFiniteInputFaultsToZeroWithGuidanceOn) {
  GuidedRig r;
  r.active();
  r.index_at({0.05, 0.05, 0});
  r.guide(guidance(300.0), 200);
  ASSERT_GT(r.out.wrist_force_n.norm(), 1.0);
  r.in.fingertips[kGuidedFinger].tracked_m.x() = kNaN;
  r.step();
  EXPECT_EQ(r.ctl.diagnostics().fault, FaultReason::kNonFiniteInput);
  r.step(20);  // fault_ramp_s = 5 ms
  EXPECT_EQ(r.out.wrist_force_n.norm(), 0.0);
  EXPECT_EQ(r.ctl.state(), State::kFaulted);
}

TEST(GuidedController, StepWithGuidanceAllocatesNothing) {
  GuidedRig r;
  r.active();
  const Guidance g = guidance(300.0, 0.3);
  r.ctl.set_guidance(&g);
  hapticd::test::ThreadAllocationScope counter;
  for (int i = 0; i < 500; ++i) {
    r.index_at({0.0002 * i, 0.03, 0.0});
    r.step();
  }
  EXPECT_EQ(counter.count(), 0U);
}

}  // namespace
}  // namespace hapticd::force
