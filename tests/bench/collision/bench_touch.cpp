// Touch stage benchmark: the whole hand (5 fingertip proxies + 15 phalanx capsules) against the
// demo scene's 100k-triangle sculpture, and the same contact queries done with FCL (baseline) and
// with Bullet's own btCollisionWorld::convexSweepTest (reference narrow phase).
//
// Per-tick latencies are collected inside each benchmark and reported as counters median_us and
// p99_us (Google Benchmark's own time column is the mean). Run:
//   build/release/bin/bench_touch --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/continuous_collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "hapticd/collision/scene.hpp"
#include "hapticd/collision/touch_world.hpp"

namespace hc = hapticd::collision;
using Eigen::Vector3d;

namespace {

constexpr int kTicks = 2000;  // one cycle of the scripted hand motion
constexpr double kTipRadius_m = 0.008;

/// The sculpture alone, from the generated demo scene.
const hc::Scene& sculpture_scene() {
  static const hc::Scene scene = [] {
    hc::Scene demo = hc::load_scene(HAPTICD_DEMO_SCENE);
    std::vector<hc::SceneObject> objects;
    objects.push_back(std::move(demo.objects.at(static_cast<std::size_t>(demo.find("sculpture")))));
    return hc::make_scene("sculpture", std::move(objects));
  }();
  return scene;
}

/// A hand pressed against the front of the sculpture: each fingertip 3 mm into the surface, the
/// fingers leaning onto it, sliding +-2 mm tangentially over the cycle.
struct Script {
  std::vector<hc::HandInput> ticks;
  std::vector<std::array<Vector3d, hc::kFingers>> sweep_from;  // 2 cm out along the normal
};

const Script& script() {
  static const Script s = [] {
    const hc::Scene& scene = sculpture_scene();
    const hc::TouchWorld probe(scene);
    const Vector3d centre = scene.objects[0].world_bounds_m.center();
    std::array<Vector3d, hc::kFingers> surface{}, normal{}, tangent{};
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      const double az = -std::numbers::pi / 2 - 0.45 + 0.22 * static_cast<double>(f);
      const double el = 0.15 + 0.05 * static_cast<double>(f % 2);
      const Vector3d dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const hc::SweepHit hit = probe.sweep(centre + 0.5 * dir, centre, 1e-5);
      if (!hit.hit) std::abort();
      surface[f] = hit.point_m;
      normal[f] = hit.normal;
      tangent[f] = normal[f].cross(Vector3d::UnitZ()).normalized();
    }
    Script out;
    for (int t = 0; t < kTicks; ++t) {
      hc::HandInput in;
      const double slide = 0.002 * std::sin(2.0 * std::numbers::pi * t / kTicks * 4.0);
      std::array<Vector3d, hc::kFingers> from{};
      for (std::size_t f = 0; f < hc::kFingers; ++f) {
        const Vector3d tip = surface[f] + normal[f] * (kTipRadius_m - 0.003) + tangent[f] * slide;
        in.fingertips_m[f] = tip;
        in.fingertip_radius_m[f] = kTipRadius_m;
        from[f] = tip + 0.02 * normal[f];
        // Finger axis leaning 40 degrees onto the surface, distal -> proximal.
        const Vector3d axis = (normal[f] + 0.84 * Vector3d::UnitZ().cross(tangent[f])).normalized();
        const double len[3] = {0.045, 0.028, 0.022};  // proximal, middle, distal
        const double rad[3] = {0.010, 0.009, 0.008};
        Vector3d b = tip;
        for (int k = 2; k >= 0; --k) {
          const Vector3d a = b + axis * len[k];
          in.phalanges[f * 3 + static_cast<std::size_t>(k)] = {a, b, rad[k]};
          b = a;
        }
      }
      out.ticks.push_back(in);
      out.sweep_from.push_back(from);
    }
    return out;
  }();
  return s;
}

/// Runs `tick(i)` once per iteration and reports per-tick median and p99 (microseconds).
template <typename F>
void timed_ticks(benchmark::State& state, F&& tick) {
  std::vector<double> us;
  us.reserve(200000);
  std::size_t i = 0;
  double contacts = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    contacts += tick(i % kTicks);
    const auto t1 = std::chrono::steady_clock::now();
    if (us.size() < us.capacity())
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    ++i;
  }
  std::sort(us.begin(), us.end());
  if (!us.empty()) {
    state.counters["median_us"] = us[us.size() / 2];
    state.counters["p99_us"] = us[std::min(us.size() - 1, us.size() * 99 / 100)];
    state.counters["max_us"] = us.back();
  }
  state.counters["contacts_per_tick"] = contacts / static_cast<double>(std::max<std::size_t>(i, 1));
}

// ---- the touch stage as the servo loop runs it -------------------------------------------------

void BM_TouchStage_WholeHand(benchmark::State& state) {
  const Script& s = script();
  hc::TouchWorld world(sculpture_scene());
  hc::HandInput start = s.ticks[0];
  for (std::size_t f = 0; f < hc::kFingers; ++f)
    start.fingertips_m[f] = s.sweep_from[0][f];
  world.reset(start);
  for (int i = 0; i < 50; ++i)
    (void)world.update(s.ticks[0]);
  hc::ProxyCacheStats before[hc::kFingers];
  for (std::size_t f = 0; f < hc::kFingers; ++f)
    before[f] = world.cache_stats(f);
  double candidates = 0.0;
  timed_ticks(state, [&](std::size_t i) {
    const hc::TouchStatus st = world.update(s.ticks[i]);
    benchmark::DoNotOptimize(st);
    return static_cast<double>(world.contacts().count);
  });
  double refills = 0.0;
  double cached = 0.0;
  double sweeps = 0.0;
  for (std::size_t f = 0; f < hc::kFingers; ++f) {
    const hc::ProxyCacheStats c = world.cache_stats(f);
    refills += static_cast<double>(c.refills - before[f].refills);
    cached += static_cast<double>(c.cached_sweeps - before[f].cached_sweeps);
    sweeps += static_cast<double>(c.cached_sweeps + c.uncached_sweeps - before[f].cached_sweeps -
                                  before[f].uncached_sweeps);
    candidates += c.candidates;
  }
  const double ticks =
      static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1));
  state.counters["sweeps_per_tick"] = sweeps / ticks;
  state.counters["refills_per_tick"] = refills / ticks;
  state.counters["cached_share"] = sweeps > 0.0 ? cached / sweeps : 0.0;
  state.counters["candidates_per_proxy"] = candidates / hc::kFingers;
}
BENCHMARK(BM_TouchStage_WholeHand)->Iterations(20000)->Unit(benchmark::kMicrosecond);

// ---- the same contact queries: 5 fingertip sphere sweeps (2 cm approach to 3 mm inside) with
// ---- the contact normal, and 15 phalanx capsule contacts (deepest point) -----------------------

void BM_Queries_Bullet(benchmark::State& state) {
  const Script& s = script();
  hc::TouchWorld world(sculpture_scene());
  timed_ticks(state, [&](std::size_t i) {
    double n = 0.0;
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      const hc::SweepHit h =
          world.sweep(s.sweep_from[i][f], s.ticks[i].fingertips_m[f], kTipRadius_m);
      benchmark::DoNotOptimize(h);
      n += h.hit ? 1.0 : 0.0;
    }
    hc::HandInput phalanges_only = s.ticks[i];
    phalanges_only.fingertip_radius_m.fill(0.0);
    (void)world.update(phalanges_only);
    return n + world.contacts().count;
  });
}
BENCHMARK(BM_Queries_Bullet)->Iterations(10000)->Unit(benchmark::kMicrosecond);

void BM_Queries_FCL(benchmark::State& state) {
  const Script& s = script();
  const hc::SceneObject& o = sculpture_scene().objects[0];
  auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> vertices(o.mesh.vertices_m.begin(), o.mesh.vertices_m.end());
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(o.mesh.triangles.size());
  for (const auto& t : o.mesh.triangles)
    triangles.emplace_back(t[0], t[1], t[2]);
  model->beginModel();
  model->addSubModel(vertices, triangles);
  model->endModel();
  const fcl::Transform3d mesh_tf(o.spec.pose_in_world.matrix());
  const fcl::Sphered sphere(kTipRadius_m);

  fcl::ContinuousCollisionRequestd ccd;
  ccd.ccd_motion_type = fcl::CCDM_TRANS;
  ccd.ccd_solver_type = fcl::CCDC_CONSERVATIVE_ADVANCEMENT;
  ccd.gjk_solver_type = fcl::GST_LIBCCD;
  ccd.num_max_iterations = 20;
  ccd.toc_err = 1e-6;
  fcl::DistanceRequestd dist_req(true);
  fcl::CollisionRequestd col_req(64, true);

  timed_ticks(state, [&](std::size_t i) {
    double n = 0.0;
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      fcl::Transform3d from = fcl::Transform3d::Identity();
      fcl::Transform3d to = fcl::Transform3d::Identity();
      from.translation() = s.sweep_from[i][f];
      to.translation() = s.ticks[i].fingertips_m[f];
      fcl::ContinuousCollisionResultd res;
      fcl::continuousCollide(model.get(), mesh_tf, mesh_tf, &sphere, from, to, ccd, res);
      if (res.is_collide) {
        // The contact normal: nearest points at the time of contact.
        fcl::Transform3d at = fcl::Transform3d::Identity();
        at.translation() =
            from.translation() + res.time_of_contact * (to.translation() - from.translation());
        fcl::DistanceResultd d;
        fcl::distance(model.get(), mesh_tf, &sphere, at, dist_req, d);
        const Vector3d normal = (at.translation() - d.nearest_points[0]).normalized();
        benchmark::DoNotOptimize(normal);
        n += 1.0;
      }
    }
    for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
      const hc::SegmentCapsule& c = s.ticks[i].phalanges[k];
      const Vector3d axis = c.b_m - c.a_m;
      const fcl::Capsuled capsule(c.radius_m, axis.norm());
      fcl::Transform3d tf = fcl::Transform3d::Identity();
      tf.linear() = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), axis).toRotationMatrix();
      tf.translation() = 0.5 * (c.a_m + c.b_m);
      fcl::CollisionResultd res;
      fcl::collide(model.get(), mesh_tf, &capsule, tf, col_req, res);
      double deepest = 0.0;
      for (std::size_t j = 0; j < res.numContacts(); ++j) {
        deepest = std::max(deepest, res.getContact(j).penetration_depth);
      }
      benchmark::DoNotOptimize(deepest);
      n += res.isCollision() ? 1.0 : 0.0;
    }
    return n;
  });
}
BENCHMARK(BM_Queries_FCL)->Iterations(300)->Unit(benchmark::kMicrosecond);

// ---- the fingertip sweeps alone, exact narrow phase vs Bullet's convexSweepTest ----------------

void BM_Sweeps_Exact(benchmark::State& state) {
  const Script& s = script();
  hc::TouchWorld world(sculpture_scene());
  timed_ticks(state, [&](std::size_t i) {
    double n = 0.0;
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      n += world.sweep(s.sweep_from[i][f], s.ticks[i].fingertips_m[f], kTipRadius_m).hit ? 1 : 0;
    }
    return n;
  });
}
BENCHMARK(BM_Sweeps_Exact)->Iterations(10000)->Unit(benchmark::kMicrosecond);

void BM_Sweeps_BulletConvexSweepTest(benchmark::State& state) {
  const Script& s = script();
  hc::TouchWorld world(sculpture_scene());
  timed_ticks(state, [&](std::size_t i) {
    double n = 0.0;
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      n += world.reference_sweep(s.sweep_from[i][f], s.ticks[i].fingertips_m[f], kTipRadius_m).hit
               ? 1
               : 0;
    }
    return n;
  });
}
BENCHMARK(BM_Sweeps_BulletConvexSweepTest)->Iterations(300)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
