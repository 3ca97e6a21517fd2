// Touch stage benchmark: the whole hand (5 fingertip proxies + 15 phalanx capsules) against the
// demo scene's 100k-triangle sculpture, and both hands over one shared scene
// (BM_TouchStage_TwoHands); the same contact queries done with hapticd's BVH walk and with FCL
// (baseline, BM_Queries_Baseline); FCL's and Bullet's own sphere casts for reference.
// What each measures: docs/BENCHMARKS.md, Touch.
//
// Per-tick latencies are collected inside each benchmark and reported as counters median_us and
// p99_us (Google Benchmark's own time column is the mean). Run:
//   build/ci/bin/bench_touch --benchmark_counters_tabular=true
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
#include <utility>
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
  /// Where each fingertip proxy was before the tick, in a run of the touch stage over the
  /// script: the start of that tick's first proxy sweep (to the tracked fingertip).
  std::vector<std::array<Vector3d, hc::kFingers>> proxy_before;
};

/// The touch world of the script, pressed on: proxies on the surface at tick 0.
void press_on(hc::TouchWorld& world, const Script& s) {
  hc::HandInput start = s.ticks[0];
  for (std::size_t f = 0; f < hc::kFingers; ++f)
    start.fingertips_m[f] = s.sweep_from[0][f];
  world.reset(start);
  for (int i = 0; i < 50; ++i)
    (void)world.update(s.ticks[0]);
}

/// The script building: `slide_m` is the amplitude of the tangential slide (4 cycles in 2 s);
/// `elevation_rad` moves the hand's five contact points up or down the front (the second hand of
/// the two-hand benchmarks presses 0.4 rad below the first).
Script make_script(double slide_m, double elevation_rad = 0.0) {
  const hc::Scene& scene = sculpture_scene();
  const hc::TouchWorld probe(scene);
  const Vector3d centre = scene.objects[0].world_bounds_m.center();
  std::array<Vector3d, hc::kFingers> surface{}, normal{}, tangent{};
  for (std::size_t f = 0; f < hc::kFingers; ++f) {
    const double az = -std::numbers::pi / 2 - 0.45 + 0.22 * static_cast<double>(f);
    const double el = elevation_rad + 0.15 + 0.05 * static_cast<double>(f % 2);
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
    const double slide = slide_m * std::sin(2.0 * std::numbers::pi * t / kTicks * 4.0);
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
  hc::TouchWorld world(scene);
  press_on(world, out);
  for (int cycle = 0; cycle < 2; ++cycle) {  // the second cycle is the one recorded
    out.proxy_before.clear();
    for (const hc::HandInput& in : out.ticks) {
      std::array<Vector3d, hc::kFingers> before{};
      for (std::size_t f = 0; f < hc::kFingers; ++f)
        before[f] = world.proxies()[f].proxy_m;
      out.proxy_before.push_back(before);
      (void)world.update(in);
    }
  }
  return out;
}

/// Pressed and sliding +-2 mm (up to 25 mm/s): the candidate caches are rarely refilled.
const Script& script() {
  static const Script s = make_script(0.002);
  return s;
}

/// Pressed and sliding +-20 mm (up to 250 mm/s, a brisk exploring stroke): refills every few
/// ticks.
const Script& fast_script() {
  static const Script s = make_script(0.020);
  return s;
}

/// The second hand of the two-hand benchmarks: the same press and slide 0.4 rad lower on the front.
const Script& second_hand_script() {
  static const Script s = make_script(0.002, -0.4);
  return s;
}
const Script& second_hand_fast_script() {
  static const Script s = make_script(0.020, -0.4);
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

/// Hands pressed on and ticked in turn each iteration (world, script), with the cache counters
/// over the timed ticks (per tick: all hands together; per proxy: averaged over the hands).
void touch_stage(benchmark::State& state,
                 const std::vector<std::pair<hc::TouchWorld*, const Script*>>& hands) {
  struct Before {
    hc::ProxyCacheStats tips[hc::kFingers];
    hc::ProxyCacheStats phalanges[hc::kPhalanges];
  };
  std::vector<Before> before(hands.size());
  for (std::size_t h = 0; h < hands.size(); ++h) {
    press_on(*hands[h].first, *hands[h].second);
    for (std::size_t f = 0; f < hc::kFingers; ++f)
      before[h].tips[f] = hands[h].first->cache_stats(f);
    for (std::size_t k = 0; k < hc::kPhalanges; ++k)
      before[h].phalanges[k] = hands[h].first->phalanx_cache_stats(k);
  }
  timed_ticks(state, [&](std::size_t i) {
    double contacts = 0.0;
    for (const auto& [world, s] : hands) {
      const hc::TouchStatus st = world->update(s->ticks[i]);
      benchmark::DoNotOptimize(st);
      contacts += world->contacts().count;
    }
    return contacts;
  });
  double refills = 0.0;
  double cached = 0.0;
  double sweeps = 0.0;
  double candidates = 0.0;
  double phalanx_refills = 0.0;
  double phalanx_walks = 0.0;
  for (std::size_t h = 0; h < hands.size(); ++h) {
    const hc::TouchWorld& world = *hands[h].first;
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      const hc::ProxyCacheStats c = world.cache_stats(f);
      const hc::ProxyCacheStats& b = before[h].tips[f];
      refills += static_cast<double>(c.refills - b.refills);
      cached += static_cast<double>(c.cached_sweeps - b.cached_sweeps);
      sweeps += static_cast<double>(c.cached_sweeps + c.uncached_sweeps - b.cached_sweeps -
                                    b.uncached_sweeps);
      candidates += c.candidates;
    }
    for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
      const hc::ProxyCacheStats c = world.phalanx_cache_stats(k);
      const hc::ProxyCacheStats& b = before[h].phalanges[k];
      phalanx_refills += static_cast<double>(c.refills - b.refills);
      phalanx_walks += static_cast<double>(c.uncached_sweeps - b.uncached_sweeps);
    }
  }
  const double ticks =
      static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1));
  state.counters["sweeps_per_tick"] = sweeps / ticks;
  state.counters["refills_per_tick"] = refills / ticks;
  state.counters["cached_share"] = sweeps > 0.0 ? cached / sweeps : 0.0;
  state.counters["candidates_per_proxy"] =
      candidates / static_cast<double>(hc::kFingers * hands.size());
  state.counters["phalanx_refills_per_tick"] = phalanx_refills / ticks;
  state.counters["phalanx_walks_per_tick"] = phalanx_walks / ticks;
}

void touch_stage(benchmark::State& state, bool cache, const Script& s = script()) {
  hc::TouchConfig config;
  config.candidate_cache = cache;
  hc::TouchWorld world(sculpture_scene(), config);
  touch_stage(state, {{&world, &s}});
}

/// The touch stage as the servo loop runs it: 5 proxies (each tick ~2 sweeps, up to 3 planes,
/// from the candidate cache) + 15 phalanx capsule contacts.
void BM_TouchStage_WholeHand(benchmark::State& state) {
  touch_stage(state, true);
}
BENCHMARK(BM_TouchStage_WholeHand)->Iterations(20000)->Unit(benchmark::kMicrosecond);

/// The same hand sliding ten times farther and faster.
void BM_TouchStage_WholeHand_FastSlide(benchmark::State& state) {
  touch_stage(state, true, fast_script());
}
BENCHMARK(BM_TouchStage_WholeHand_FastSlide)->Iterations(20000)->Unit(benchmark::kMicrosecond);

/// The same without the candidate cache: every sweep walks the BVH.
void BM_TouchStage_WholeHand_NoCache(benchmark::State& state) {
  touch_stage(state, false);
}
BENCHMARK(BM_TouchStage_WholeHand_NoCache)->Iterations(20000)->Unit(benchmark::kMicrosecond);

// ---- both hands in one scene: one TouchScene, a TouchWorld per hand (docs/TOUCH.md) ----------

/// Both hands each tick, the right on `right`'s script and the left on `left`'s, over one shared
/// TouchScene (`shared`) or each over a scene of its own (two one-hand worlds side by side).
/// Counters: the memory the configuration holds (scenes and hand states), in MB.
void two_hands(benchmark::State& state, bool shared, const Script& right, const Script& left) {
  std::unique_ptr<hc::TouchWorld> r;
  std::unique_ptr<hc::TouchWorld> l;
  if (shared) {
    const std::shared_ptr<const hc::TouchScene> scene = hc::TouchScene::build(sculpture_scene());
    r = std::make_unique<hc::TouchWorld>(scene);
    l = std::make_unique<hc::TouchWorld>(scene);
  } else {
    r = std::make_unique<hc::TouchWorld>(sculpture_scene());
    l = std::make_unique<hc::TouchWorld>(sculpture_scene());
  }
  touch_stage(state, {{r.get(), &right}, {l.get(), &left}});
  const double scenes = static_cast<double>(r->scene()->memory_bytes()) +
                        (shared ? 0.0 : static_cast<double>(l->scene()->memory_bytes()));
  state.counters["scene_MB"] = scenes / 1e6;
  state.counters["hands_MB"] = 2.0 * static_cast<double>(hc::TouchWorld::hand_state_bytes()) / 1e6;
}

/// Both hands pressed on the sculpture (10 fingertip proxies, 30 phalanx capsules) each tick,
/// one shared scene: the figure of issue 17 (median under 50 us, p99 under 150 us per tick).
void BM_TouchStage_TwoHands(benchmark::State& state) {
  two_hands(state, true, script(), second_hand_script());
}
/// Its baseline in the same run: the first hand alone (as BM_TouchStage_WholeHand).
void BM_TouchStage_TwoHands_Baseline(benchmark::State& state) {
  hc::TouchWorld world(hc::TouchScene::build(sculpture_scene()));
  touch_stage(state, {{&world, &script()}});
  state.counters["scene_MB"] = static_cast<double>(world.scene()->memory_bytes()) / 1e6;
  state.counters["hands_MB"] = static_cast<double>(hc::TouchWorld::hand_state_bytes()) / 1e6;
}
/// Both hands, each world with a scene of its own (what two independent one-hand worlds cost).
void BM_TouchStage_TwoHands_SeparateScenes(benchmark::State& state) {
  two_hands(state, false, script(), second_hand_script());
}
/// Both hands sliding +-20 mm (the brisk stroke), one shared scene.
void BM_TouchStage_TwoHands_FastSlide(benchmark::State& state) {
  two_hands(state, true, fast_script(), second_hand_fast_script());
}
BENCHMARK(BM_TouchStage_TwoHands)->Iterations(20000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TouchStage_TwoHands_Baseline)->Iterations(20000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TouchStage_TwoHands_SeparateScenes)->Iterations(20000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TouchStage_TwoHands_FastSlide)->Iterations(20000)->Unit(benchmark::kMicrosecond);

/// What a view switch builds for the second hand: a hand's world over the scene already built for
/// the first (one allocation) vs (baseline) a one-hand world that builds a scene of its own
/// (Bullet's BVH, the query BVH and per-triangle data of the 100k triangles).
void BM_BuildHandWorld(benchmark::State& state) {
  const std::shared_ptr<const hc::TouchScene> scene = hc::TouchScene::build(sculpture_scene());
  for (auto _ : state) {
    hc::TouchWorld world(scene);
    benchmark::DoNotOptimize(world.proxies());
  }
}
void BM_BuildHandWorld_Baseline(benchmark::State& state) {
  for (auto _ : state) {
    hc::TouchWorld world(sculpture_scene());
    benchmark::DoNotOptimize(world.proxies());
  }
}
BENCHMARK(BM_BuildHandWorld)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BuildHandWorld_Baseline)->Iterations(3)->Unit(benchmark::kMillisecond);

// ---- the same contact queries in both libraries. Per tick: for each of the 5 fingertips, the
// ---- proxy's first sweep of that tick (from where the proxy was, recorded in a run of the touch
// ---- stage, to the tracked fingertip; radius 8 mm): time of first contact and the contact
// ---- normal; for each of the 15 phalanx capsules, the deepest contact (point, depth). ---------

enum Queries : int { kSweeps = 1, kCapsules = 2, kAll = 3 };

void queries_hapticd(benchmark::State& state, int what) {
  const Script& s = script();
  hc::TouchWorld world(sculpture_scene());
  timed_ticks(state, [&](std::size_t i) {
    double n = 0.0;
    if ((what & kSweeps) != 0) {
      for (std::size_t f = 0; f < hc::kFingers; ++f) {
        // The BVH walk, not the proxies' cache: the query as such.
        const hc::SweepHit h =
            world.sweep(s.proxy_before[i][f], s.ticks[i].fingertips_m[f], kTipRadius_m);
        benchmark::DoNotOptimize(h);
        n += h.hit ? 1.0 : 0.0;
      }
    }
    if ((what & kCapsules) != 0) {
      hc::HandInput phalanges_only = s.ticks[i];
      phalanges_only.fingertip_radius_m.fill(0.0);
      (void)world.update(phalanges_only);
      n += world.contacts().count;
    }
    return n;
  });
}

/// The sculpture as an FCL mesh (OBBRSS BVH, FCL's recommended bounding volume for distance).
struct FclMesh {
  std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> model =
      std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  fcl::Transform3d pose;

  FclMesh() {
    const hc::SceneObject& o = sculpture_scene().objects[0];
    std::vector<fcl::Vector3d> vertices(o.mesh.vertices_m.begin(), o.mesh.vertices_m.end());
    std::vector<fcl::Triangle> triangles;
    triangles.reserve(o.mesh.triangles.size());
    for (const auto& t : o.mesh.triangles)
      triangles.emplace_back(t[0], t[1], t[2]);
    model->beginModel();
    model->addSubModel(vertices, triangles);
    model->endModel();
    pose = fcl::Transform3d(o.spec.pose_in_world.matrix());
  }
};

/// A sphere cast with FCL's distance queries: conservative advancement along the path (the
/// sphere moves by the distance left, which no surface can undercut) until it is within 1 um
/// (contact: time and normal from the nearest points) or past the end. Returns whether it hit;
/// `iterations` counts the distance queries.
bool fcl_sweep(const FclMesh& mesh, const fcl::Sphered& sphere, const Vector3d& from,
               const Vector3d& to, double& t_hit, Vector3d& normal, int& iterations) {
  constexpr double kTol_m = 1e-6;
  constexpr int kMaxIterations = 100;
  const double len = (to - from).norm();
  fcl::DistanceRequestd req(true);
  double s = 0.0;
  for (int k = 0; k < kMaxIterations; ++k) {
    fcl::Transform3d at = fcl::Transform3d::Identity();
    at.translation() = len > 0.0 ? Vector3d(from + (to - from) * (s / len)) : from;
    fcl::DistanceResultd d;
    fcl::distance(mesh.model.get(), mesh.pose, &sphere, at, req, d);
    ++iterations;
    if (d.min_distance <= kTol_m) {
      t_hit = len > 0.0 ? s / len : 0.0;
      normal = (at.translation() - d.nearest_points[0]).normalized();
      return true;
    }
    s += d.min_distance;
    if (s >= len) return false;
  }
  t_hit = s / len;  // not converged within the budget: stop where it got
  normal = Vector3d::Zero();
  return true;
}

void queries_fcl(benchmark::State& state, int what) {
  const Script& s = script();
  const FclMesh mesh;
  const fcl::Sphered sphere(kTipRadius_m);
  // Deepest capsule contact: every triangle contact with its depth (a capsule 3 mm into the
  // ~1 mm triangles touches a few dozen of them; 1000 is never reached).
  fcl::CollisionRequestd col_req(1000, true);
  double iterations = 0.0;
  timed_ticks(state, [&](std::size_t i) {
    double n = 0.0;
    if ((what & kSweeps) != 0) {
      for (std::size_t f = 0; f < hc::kFingers; ++f) {
        double t = 1.0;
        Vector3d normal;
        int it = 0;
        const bool hit = fcl_sweep(mesh, sphere, s.proxy_before[i][f], s.ticks[i].fingertips_m[f],
                                   t, normal, it);
        benchmark::DoNotOptimize(normal);
        iterations += it;
        n += hit ? 1.0 : 0.0;
      }
    }
    if ((what & kCapsules) != 0) {
      for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
        const hc::SegmentCapsule& c = s.ticks[i].phalanges[k];
        const Vector3d axis = c.b_m - c.a_m;
        const fcl::Capsuled capsule(c.radius_m, axis.norm());
        fcl::Transform3d tf = fcl::Transform3d::Identity();
        tf.linear() =
            Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), axis).toRotationMatrix();
        tf.translation() = 0.5 * (c.a_m + c.b_m);
        fcl::CollisionResultd res;
        fcl::collide(mesh.model.get(), mesh.pose, &capsule, tf, col_req, res);
        double deepest = 0.0;
        for (std::size_t j = 0; j < res.numContacts(); ++j) {
          deepest = std::max(deepest, res.getContact(j).penetration_depth);
        }
        benchmark::DoNotOptimize(deepest);
        n += res.isCollision() ? 1.0 : 0.0;
      }
    }
    return n;
  });
  if ((what & kSweeps) != 0) {
    state.counters["distance_queries_per_sweep"] =
        iterations / (static_cast<double>(state.iterations()) * hc::kFingers);
  }
}

/// FCL's own sphere cast (continuousCollide, translation, conservative advancement) on the same
/// 5 sweeps, for reference: on this mesh it takes seconds per tick, so one tick only.
void BM_Sweeps_FCL_ContinuousCollide(benchmark::State& state) {
  const Script& s = script();
  const FclMesh mesh;
  const fcl::Sphered sphere(kTipRadius_m);
  fcl::ContinuousCollisionRequestd ccd;
  ccd.ccd_motion_type = fcl::CCDM_TRANS;
  ccd.ccd_solver_type = fcl::CCDC_CONSERVATIVE_ADVANCEMENT;
  ccd.gjk_solver_type = fcl::GST_LIBCCD;
  ccd.num_max_iterations = 20;
  ccd.toc_err = 1e-6;
  timed_ticks(state, [&](std::size_t i) {
    double n = 0.0;
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      fcl::Transform3d from = fcl::Transform3d::Identity();
      fcl::Transform3d to = fcl::Transform3d::Identity();
      from.translation() = s.proxy_before[i][f];
      to.translation() = s.ticks[i].fingertips_m[f];
      fcl::ContinuousCollisionResultd res;
      fcl::continuousCollide(mesh.model.get(), mesh.pose, mesh.pose, &sphere, from, to, ccd, res);
      n += res.is_collide ? 1.0 : 0.0;
    }
    return n;
  });
}
BENCHMARK(BM_Sweeps_FCL_ContinuousCollide)->Iterations(1)->Unit(benchmark::kMillisecond);

// BM_Queries (both halves), BM_QuerySweeps and BM_QueryCapsules, each with its _Baseline (FCL) on
// the same queries. No fixed iteration counts here, so that tools/bench pairs each with its
// _Baseline.
struct QueryBenchmark {
  const char* name;
  const char* baseline;
  Queries what;
};
constexpr QueryBenchmark kQueryBenchmarks[] = {
    {"BM_Queries", "BM_Queries_Baseline", kAll},
    {"BM_QuerySweeps", "BM_QuerySweeps_Baseline", kSweeps},
    {"BM_QueryCapsules", "BM_QueryCapsules_Baseline", kCapsules},
};
// Registered here, between the benchmarks before and after them in this file, as BENCHMARK would.
[[maybe_unused]] const bool kQueriesRegistered = [] {
  for (const QueryBenchmark& b : kQueryBenchmarks) {
    benchmark::RegisterBenchmark(b.name, queries_hapticd, b.what)->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(b.baseline, queries_fcl, b.what)->Unit(benchmark::kMicrosecond);
  }
  return true;
}();

// ---- the fingertip sweeps alone, exact narrow phase vs Bullet's convexSweepTest ----------------

/// Each tick's 5 fingertip sweeps through `sweep` (TouchWorld::sweep or ::reference_sweep).
template <auto sweep>
void sweeps(benchmark::State& state) {
  const Script& s = script();
  hc::TouchWorld world(sculpture_scene());
  timed_ticks(state, [&](std::size_t i) {
    double n = 0.0;
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      n += (world.*sweep)(s.sweep_from[i][f], s.ticks[i].fingertips_m[f], kTipRadius_m).hit ? 1 : 0;
    }
    return n;
  });
}

void BM_Sweeps_Exact(benchmark::State& state) {
  sweeps<&hc::TouchWorld::sweep>(state);
}
BENCHMARK(BM_Sweeps_Exact)->Iterations(10000)->Unit(benchmark::kMicrosecond);

void BM_Sweeps_BulletConvexSweepTest(benchmark::State& state) {
  sweeps<&hc::TouchWorld::reference_sweep>(state);
}
BENCHMARK(BM_Sweeps_BulletConvexSweepTest)->Iterations(300)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
