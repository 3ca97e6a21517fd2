// Per-tick cost of the force stage (docs/BENCHMARKS.md, "Force control").
//   BM_ControllerStep_Baseline        baseline: the five ideal fingertip springs, summed and
//   clamped to the peak
//                       (what a renderer without adaptation, passivity or safety would do)
//   BM_ControllerStep   ForceController::step, all five fingertips in contact, forces on
//   BM_ControllerFaulted ForceController::step with a latched fault (the zero path)
//   BM_ControllerGuidedBaseline/N  BM_ControllerStep's ticks, without guidance (the same-run
//                                  baseline of:)
//   BM_ControllerGuided/N          the same ticks with guidance on along an N-point path (48: the
//                                  demo tour's size; 1000): the nearest point over every segment,
//                                  the wall, the pull, the contact projection
//   BM_ControllerGuidedCoil        the same with a 1000-point coil only 10 cm tall wound about
//                                  the fingertips (every turn about as near: the worst case of a
//                                  search bounded per group of segments)
//   BM_GuideNearest/N/coil         GuidePath::nearest alone (the segment hierarchy) on the
//   BM_GuideNearestExhaustive/N/coil  same queries, and its same-run baseline: every segment
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "force_fixtures.hpp"
#include "hapticd/force_control/controller.hpp"

namespace {

using namespace hapticd::force;

// The same plausible CyberForce + CyberGrasp limits the unit tests use.
Limits bench_limits() {
  return testing::test_limits();
}

/// 1024 plausible ticks: every fingertip in contact, 0..5 mm deep, moving at up to 0.1 m/s.
std::vector<ForceInput> inputs() {
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<ForceInput> v(1024);
  for (ForceInput& in : v) {
    for (FingertipInput& t : in.fingertips) {
      t.tracked_m = Eigen::Vector3d(0.3 + 0.05 * u(rng), 0.1 * u(rng), 0.9 + 0.05 * u(rng));
      t.proxy_m =
          t.tracked_m + Eigen::Vector3d(0.001 * u(rng), 0.001 * u(rng), 0.0025 * (1.0 + u(rng)));
      t.tracked_velocity_m_s = Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
      t.stiffness_n_per_m = 1000.0 + 1000.0 * u(rng);
      t.damping_n_s_per_m = 1.0 + u(rng);
      t.in_contact = true;
      t.tendon_direction = Eigen::Vector3d(0.2 * u(rng), 0.2 * u(rng), 1.0).normalized();
    }
    in.wrist_velocity_m_s = Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
  }
  return v;
}

void BM_ControllerStep_Baseline(benchmark::State& state) {
  const std::vector<ForceInput> in = inputs();
  const double peak = bench_limits().wrist_max_force_n;
  std::size_t i = 0;
  for (auto _ : state) {
    const ForceInput& x = in[i++ & 1023];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const FingertipInput& t : x.fingertips)
      sum += ideal_force(t);
    const double n = sum.norm();
    if (n > peak) sum *= peak / n;
    benchmark::DoNotOptimize(sum);
  }
}
BENCHMARK(BM_ControllerStep_Baseline);

ForceController active_controller(std::uint64_t& now_ns) {
  Settings s;
  s.ramp_in_s = 0.001;
  ForceController c(bench_limits(), s, 1000.0);
  (void)c.enable();
  ForceInput idle;
  for (FingertipInput& t : idle.fingertips)
    t.tendon_direction = Eigen::Vector3d(0, 0, 1);
  ForceCommand out;
  for (int k = 0; k < 20; ++k) {
    now_ns += 1'000'000;
    idle.now_ns = idle.glove_time_ns = idle.wrist_time_ns = now_ns;
    c.step(idle, out);
  }
  return c;
}

/// The timed loop: one step() of `c` per iteration, over the 1024 inputs in turn, 1 ms apart.
void step_per_iteration(benchmark::State& state, ForceController& c, std::uint64_t now_ns) {
  std::vector<ForceInput> in = inputs();
  ForceCommand out;
  std::size_t i = 0;
  for (auto _ : state) {
    ForceInput& x = in[i++ & 1023];
    now_ns += 1'000'000;
    x.now_ns = x.glove_time_ns = x.wrist_time_ns = now_ns;
    benchmark::DoNotOptimize(c.step(x, out));
    benchmark::DoNotOptimize(out);
  }
}

void BM_ControllerStep(benchmark::State& state) {
  std::uint64_t now_ns = 1'000'000'000;
  ForceController c = active_controller(now_ns);
  step_per_iteration(state, c, now_ns);
  if (c.state() != State::kActive) state.SkipWithError("controller left the active state");
}
BENCHMARK(BM_ControllerStep);

void BM_ControllerFaulted(benchmark::State& state) {
  std::uint64_t now_ns = 1'000'000'000;
  ForceController c = active_controller(now_ns);
  c.trip(FaultReason::kExternal);
  step_per_iteration(state, c, now_ns);
}
BENCHMARK(BM_ControllerFaulted);

/// A helix of `n` points 1 cm apart, 5 cm in radius, `rise_m` per point (1 mm: the 48-point one
/// lies wholly within the fingertips' reach, of the 1000-point one, 1 m tall, a tenth; 0.1 mm:
/// the coil, 10 cm tall, 32 turns all about as near), centred on the inputs' fingertips (z 0.9
/// +/- 5 cm).
GuidePath helix(std::size_t n, double rise_m = 0.001) {
  return testing::helix_path(n, rise_m, "helix");
}

void guided(benchmark::State& state, bool on, double rise_m = 0.001) {
  std::uint64_t now_ns = 1'000'000'000;
  ForceController c = active_controller(now_ns);
  GuideSettings s;
  s.pull_n = 0.3;
  const Guidance g{helix(static_cast<std::size_t>(state.range(0)), rise_m), s, true, false};
  if (on) c.set_guidance(&g);
  step_per_iteration(state, c, now_ns);
  if (c.state() != State::kActive) state.SkipWithError("controller left the active state");
  if (on && c.diagnostics().guide_fraction <= 0.0) state.SkipWithError("guidance not in force");
}

void BM_ControllerGuidedBaseline(benchmark::State& state) {
  guided(state, false);
}
BENCHMARK(BM_ControllerGuidedBaseline)->Arg(48)->Arg(1000);

void BM_ControllerGuided(benchmark::State& state) {
  guided(state, true);
}
BENCHMARK(BM_ControllerGuided)->Arg(48)->Arg(1000);

void BM_ControllerGuidedCoil(benchmark::State& state) {
  guided(state, true, 0.0001);
}
BENCHMARK(BM_ControllerGuidedCoil)->Arg(1000);

/// The index fingertips of the inputs: the queries of the nearest-point benchmarks.
std::vector<Eigen::Vector3d> queries() {
  std::vector<Eigen::Vector3d> q;
  for (const ForceInput& in : inputs())
    q.push_back(in.fingertips[kGuidedFinger].tracked_m);
  return q;
}

void nearest(benchmark::State& state, bool exhaustive) {
  const GuidePath path =
      helix(static_cast<std::size_t>(state.range(0)), state.range(1) != 0 ? 0.0001 : 0.001);
  const std::vector<Eigen::Vector3d> q = queries();
  std::size_t i = 0;
  std::size_t hint = 0;
  for (auto _ : state) {
    const PathPoint p =
        exhaustive ? path.nearest_exhaustive(q[i++ & 1023]) : path.nearest(q[i++ & 1023], hint);
    hint = p.segment;
    benchmark::DoNotOptimize(p);
  }
}

/// The paths both nearest-point benchmarks run on: a helix of n points, 1 mm of rise a point or
/// (coil = 1) 0.1 mm, the coil.
void nearest_paths(benchmark::internal::Benchmark* b) {
  b->ArgNames({"n", "coil"})->Args({48, 0})->Args({1000, 0})->Args({1000, 1});
}

void BM_GuideNearest(benchmark::State& state) {
  nearest(state, false);
}
BENCHMARK(BM_GuideNearest)->Apply(nearest_paths);

void BM_GuideNearestExhaustive(benchmark::State& state) {
  nearest(state, true);
}
BENCHMARK(BM_GuideNearestExhaustive)->Apply(nearest_paths);

}  // namespace

BENCHMARK_MAIN();
