// Hand model benchmarks: exact projection vs naive sequential clamping, forward kinematics.
//   build/release/bin/bench_hand_model   (figures in docs/BENCHMARKS.md, section "Hand model")
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "hapticd/hand_model/constraints.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "hapticd/hand_model/side.hpp"

namespace {

using namespace hapticd::hand;

constexpr double kDeg = std::numbers::pi / 180.0;

const ConstraintSet& constraint_set() {
  static const ConstraintSet set =
      ConstraintSet::load(std::string(HAPTICD_CONFIG_DIR) + "/hand/constraints.ini");
  return set;
}

const Projector& projector() {
  static const Projector p(constraint_set());
  return p;
}

/// Inputs like a glove's, noisy and often out of range: each angle uniform in -30..120 deg.
const std::vector<SensorAngles>& inputs() {
  static const std::vector<SensorAngles> v = [] {
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(-30.0 * kDeg, 120.0 * kDeg);
    std::vector<SensorAngles> out(4096);
    for (auto& s : out)
      for (double& x : s)
        x = u(rng);
    return out;
  }();
  return v;
}

/// The baseline a quick implementation would use: each sensor in turn (in the order the file
/// first mentions it) clamped to the bounds its rows give with the other sensors held at their
/// current values. One pass. Not a projection: order dependent, may stay infeasible.
class NaiveClamp {
 public:
  explicit NaiveClamp(const ConstraintSet& set) : rows_(set.rows()) {
    std::vector<bool> seen(kMaxSensors, false);
    for (const ConstraintRow& r : rows_)
      for (std::size_t i = 0; i < kMaxSensors; ++i)
        if (r.a[i] != 0.0 && !seen[i]) {
          seen[i] = true;
          order_.push_back(i);
        }
    per_sensor_.resize(kMaxSensors);
    for (std::size_t k = 0; k < rows_.size(); ++k)
      for (std::size_t i = 0; i < kMaxSensors; ++i)
        if (rows_[k].a[i] != 0.0) per_sensor_[i].push_back(k);
  }

  void clamp(SensorAngles& x) const noexcept {
    for (std::size_t i : order_) {
      double lo = -std::numeric_limits<double>::infinity();
      double hi = std::numeric_limits<double>::infinity();
      for (std::size_t k : per_sensor_[i]) {
        const ConstraintRow& r = rows_[k];
        double rest = r.b_rad;
        for (std::size_t j = 0; j < kMaxSensors; ++j)
          if (j != i) rest -= r.a[j] * x[j];
        const double bound = rest / r.a[i];
        if (r.a[i] > 0)
          hi = std::min(hi, bound);
        else
          lo = std::max(lo, bound);
      }
      x[i] = std::min(std::max(x[i], lo), hi);
    }
  }

 private:
  std::vector<ConstraintRow> rows_;
  std::vector<std::size_t> order_;
  std::vector<std::vector<std::size_t>> per_sensor_;
};

void BM_Projection(benchmark::State& state) {
  const Projector& p = projector();
  const auto& in = inputs();
  std::size_t i = 0;
  SensorAngles out;
  ProjectionReport rep;
  for (auto _ : state) {
    p.project(in[i], out, rep);
    benchmark::DoNotOptimize(out);
    benchmark::DoNotOptimize(rep);
    i = (i + 1) % in.size();
  }
}

// Baseline of BM_Projection (tools/bench pairs them by name): naive sequential clamping.
void BM_Projection_Baseline(benchmark::State& state) {
  const NaiveClamp naive(constraint_set());
  const Projector& p = projector();
  const auto& in = inputs();
  // Quality over the whole input set (outside the timed loop).
  int infeasible = 0;
  int not_nearest = 0;
  int moved = 0;
  for (const SensorAngles& s : in) {
    SensorAngles n = s;
    naive.clamp(n);
    SensorAngles e;
    ProjectionReport rep;
    p.project(s, e, rep);
    double diff = 0.0;
    for (std::size_t k = 0; k < kMaxSensors; ++k)
      diff = std::max(diff, std::abs(n[k] - e[k]));
    moved += rep.distance_rad > 0 ? 1 : 0;
    if (p.max_violation_rad(n) > 1e-9)
      ++infeasible;
    else if (diff > 1e-9)
      ++not_nearest;
  }
  std::size_t i = 0;
  for (auto _ : state) {
    SensorAngles x = in[i];
    naive.clamp(x);
    benchmark::DoNotOptimize(x);
    i = (i + 1) % in.size();
  }
  const double n = static_cast<double>(in.size());
  state.counters["infeasible_frac"] = infeasible / n;
  state.counters["feasible_not_nearest_frac"] = not_nearest / n;
  state.counters["inputs_needing_projection_frac"] = moved / n;
}

/// Forward kinematics of one side's model over the projected inputs (range(0): 0 right, 1 left;
/// the left wrist pose is the right's mirrored, so both pose mirror-image hands).
void BM_ForwardKinematics(benchmark::State& state) {
  const Side side = state.range(0) == 0 ? Side::kRight : Side::kLeft;
  const HandGeometry g = HandGeometry::from_hand_size(0.19, 0.085, side);
  const Projector& p = projector();
  std::vector<JointAngles> joints;
  for (const SensorAngles& s : inputs()) {
    SensorAngles out;
    ProjectionReport rep;
    p.project(s, out, rep);
    JointAngles q;
    joints_from_sensor_angles(out, q);
    joints.push_back(q);
  }
  const double mirror = side == Side::kLeft ? -1.0 : 1.0;
  const Eigen::Isometry3d wrist(Eigen::Translation3d(mirror * 0.1, -0.2, 0.3) *
                                Eigen::AngleAxisd(mirror * 0.3, Eigen::Vector3d::UnitZ()));
  HandPose pose;
  std::size_t i = 0;
  for (auto _ : state) {
    forward_kinematics(g, joints[i], wrist, pose);
    benchmark::DoNotOptimize(pose);
    i = (i + 1) % joints.size();
  }
  state.SetLabel(std::string(side_name(side)));
}

BENCHMARK(BM_Projection)->Repetitions(10)->ReportAggregatesOnly(true);
BENCHMARK(BM_Projection_Baseline)->Repetitions(10)->ReportAggregatesOnly(true);
BENCHMARK(BM_ForwardKinematics)->Arg(0)->Arg(1)->Repetitions(10)->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
