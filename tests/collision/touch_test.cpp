// The touch world: god-object proxies never pass a surface, slide without sticking, contacts.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "alloc_counter.hpp"
#include "hapticd/collision/hand_input.hpp"
#include "hapticd/collision/touch_world.hpp"
#include "test_meshes.hpp"

namespace hc = hapticd::collision;
using Eigen::Vector3d;

namespace {

constexpr double kTick_s = 0.001;

hc::Scene one(hc::Mesh mesh, double k = 500.0) {
  std::vector<hc::SceneObject> v;
  v.push_back(hc::test::object("obj", std::move(mesh), k));
  return hc::make_scene("test", std::move(v));
}

Vector3d force(const hc::ProxyState& s) {
  return s.stiffness_n_per_m * (s.proxy_m - s.tracked_m);
}

/// Brute-force distance from p to the mesh (independent of the library's narrow phase).
double mesh_distance(const hc::Mesh& m, const Vector3d& p) {
  double best = 1e300;
  for (const auto& t : m.triangles) {
    const Vector3d a = m.vertices_m[t[0]], b = m.vertices_m[t[1]], c = m.vertices_m[t[2]];
    // Project onto the plane, then clamp to edges if outside.
    const Vector3d n = (b - a).cross(c - a).normalized();
    const Vector3d q = p - n * n.dot(p - a);
    const Vector3d e[3] = {b - a, c - b, a - c};
    const Vector3d v[3] = {a, b, c};
    bool inside = true;
    for (int i = 0; i < 3; ++i)
      inside &= e[i].cross(q - v[i]).dot(n) >= 0.0;
    double d = inside ? (p - q).norm() : 1e300;
    for (int i = 0; i < 3; ++i) {
      const double u = std::clamp((p - v[i]).dot(e[i]) / e[i].squaredNorm(), 0.0, 1.0);
      d = std::min(d, (p - (v[i] + u * e[i])).norm());
    }
    best = std::min(best, d);
  }
  return best;
}

/// Whether segment p->q crosses any triangle (Moller-Trumbore), the proxy centre's path.
bool segment_crosses(const hc::Mesh& m, const Vector3d& p, const Vector3d& q) {
  const Vector3d d = q - p;
  for (const auto& t : m.triangles) {
    const Vector3d a = m.vertices_m[t[0]], b = m.vertices_m[t[1]], c = m.vertices_m[t[2]];
    const Vector3d e1 = b - a, e2 = c - a;
    const Vector3d h = d.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-30) continue;
    const Vector3d s = p - a;
    const double u = s.dot(h) / det;
    if (u < 0.0 || u > 1.0) continue;
    const Vector3d qq = s.cross(e1);
    const double v = d.dot(qq) / det;
    if (v < 0.0 || u + v > 1.0) continue;
    const double t_hit = e2.dot(qq) / det;
    if (t_hit >= 0.0 && t_hit <= 1.0) return true;
  }
  return false;
}

/// A square of side 2*half_m at z = 0 cut into n x n cells (2 n^2 triangles).
hc::Mesh grid(double half_m, int n) {
  hc::Mesh m;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      m.vertices_m.emplace_back(-half_m + 2.0 * half_m * i / n, -half_m + 2.0 * half_m * j / n,
                                0.0);
    }
  }
  auto at = [n](int i, int j) { return static_cast<std::uint32_t>(i * (n + 1) + j); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      m.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  }
  return m;
}

/// A world of `scene` with the candidate cache and one without, and the random draws of a test
/// that drives both the same way.
struct CacheOnOff {
  CacheOnOff(const hc::Scene& scene, std::uint32_t seed)
      : cached(scene), walked(scene, without_cache()), rng(seed) {}
  static hc::TouchConfig without_cache() {
    hc::TouchConfig off;
    off.candidate_cache = false;
    return off;
  }
  double u() { return sym(rng); }                     ///< uniform in [-1, 1)
  double unit() { return pos(rng); }                  ///< uniform in [0, 1)
  Vector3d vec() { return Vector3d(u(), u(), u()); }  ///< each coordinate u()

  hc::TouchWorld cached;
  hc::TouchWorld walked;
  std::mt19937 rng;
  std::uniform_real_distribution<double> sym{-1.0, 1.0};
  std::uniform_real_distribution<double> pos{0.0, 1.0};
};

/// Drives finger 0 of a cached and an uncached world along the same random paths and requires
/// the same proxy, contact and status at every step; returns the steps in contact.
int compare_cache_on_off(const hc::Scene& scene, std::uint32_t seed, int paths, int steps) {
  CacheOnOff w(scene, seed);
  hc::TouchWorld& cached = w.cached;
  hc::TouchWorld& walked = w.walked;
  int contacts = 0;
  for (int path = 0; path < paths; ++path) {
    const double r = 0.002 + 0.008 * w.unit();
    hc::HandInput start;
    start.fingertips_m[0] = 0.09 * w.vec().normalized();
    start.fingertip_radius_m[0] = r;
    cached.reset(start);
    walked.reset(start);
    Vector3d tracked = start.fingertips_m[0];
    for (int step = 0; step < steps; ++step) {
      const double scale = w.unit() < 0.05 ? 0.05 : (w.unit() < 0.5 ? 0.003 : 0.0003);
      // A random walk drawn toward the origin (inside the objects), now and then a jump.
      tracked += scale * w.vec() - 0.03 * tracked;
      const hc::TouchStatus a = cached.update_fingertip(0, tracked, r);
      const hc::TouchStatus b = walked.update_fingertip(0, tracked, r);
      const hc::ProxyState& pa = cached.proxies()[0];
      const hc::ProxyState& pb = walked.proxies()[0];
      bool same = a == b && pa.in_contact == pb.in_contact && pa.planes == pb.planes &&
                  (pa.proxy_m - pb.proxy_m).norm() <= 1e-12;
      if (same && pa.in_contact) {
        ++contacts;
        same = pa.contact.object == pb.contact.object &&
               (pa.contact.normal - pb.contact.normal).norm() <= 1e-9 &&
               (pa.contact.point_m - pb.contact.point_m).norm() <= 1e-12;
      }
      if (!same) {
        ADD_FAILURE() << "path " << path << " step " << step << ": cached proxy "
                      << pa.proxy_m.transpose() << " contact " << pa.in_contact << " planes "
                      << int{pa.planes} << ", walked " << pb.proxy_m.transpose() << " contact "
                      << pb.in_contact << " planes " << int{pb.planes};
        return contacts;
      }
    }
  }
  const hc::ProxyCacheStats sc = cached.cache_stats(0);
  const hc::ProxyCacheStats sw = walked.cache_stats(0);
  EXPECT_GT(sc.cached_sweeps, 0u);
  EXPECT_EQ(sw.cached_sweeps, 0u);
  EXPECT_GT(sw.uncached_sweeps, 0u);
  EXPECT_EQ(sw.refills, 0u);
  return contacts;
}

/// The same for the 15 phalanx capsules: random walks of capsules of random length and radius
/// drawn toward the origin, contacts compared; returns the contacts seen.
int compare_phalanges_on_off(const hc::Scene& scene, std::uint32_t seed, int steps) {
  CacheOnOff w(scene, seed);
  hc::TouchWorld& cached = w.cached;
  hc::TouchWorld& walked = w.walked;
  hc::HandInput in;  // fingertip radii 0: phalanges only
  std::array<Vector3d, hc::kPhalanges> dir{};
  std::array<double, hc::kPhalanges> len{};
  for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
    in.phalanges[k].a_m = 0.09 * w.vec().normalized();
    in.phalanges[k].radius_m = 0.005 + 0.005 * w.unit();
    dir[k] = w.vec().normalized();
    len[k] = 0.015 + 0.035 * w.unit();
  }
  int contacts = 0;
  for (int step = 0; step < steps; ++step) {
    for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
      const double scale = w.unit() < 0.05 ? 0.05 : (w.unit() < 0.5 ? 0.003 : 0.0003);
      hc::SegmentCapsule& c = in.phalanges[k];
      c.a_m += scale * w.vec() - 0.03 * c.a_m;
      dir[k] = (dir[k] + 0.05 * w.vec()).normalized();
      c.b_m = c.a_m + len[k] * dir[k];
    }
    EXPECT_EQ(cached.update(in), walked.update(in));
    const hc::ContactSet& ca = cached.contacts();
    const hc::ContactSet& cw = walked.contacts();
    bool same = ca.count == cw.count;
    for (std::size_t j = 0; same && j < ca.count; ++j) {
      const hc::Contact& x = ca.items[j];
      const hc::Contact& y = cw.items[j];
      same = x.segment == y.segment && x.object == y.object &&
             std::abs(x.depth_m - y.depth_m) <= 1e-12 && (x.point_m - y.point_m).norm() <= 1e-12 &&
             (x.normal - y.normal).norm() <= 1e-9;
    }
    if (!same) {
      ADD_FAILURE() << "step " << step << ": " << int{ca.count} << " cached contacts, "
                    << int{cw.count} << " walked";
      return contacts;
    }
    contacts += ca.count;
  }
  std::uint64_t cached_queries = 0;
  for (std::size_t k = 0; k < hc::kPhalanges; ++k) {
    cached_queries += cached.phalanx_cache_stats(k).cached_sweeps;
    EXPECT_EQ(walked.phalanx_cache_stats(k).cached_sweeps, 0u);
  }
  EXPECT_GT(cached_queries, 0u);
  return contacts;
}

}  // namespace

TEST(Touch, PopThroughThinShellStaysOnTheEntrySide) {
  const hc::Scene scene = one(hc::test::square(0.1), 500.0);
  hc::TouchWorld world(scene);
  const double r = 0.008;
  // 1 m/s straight down through a zero-thickness square, 1 mm per 1 ms tick, slightly oblique.
  Vector3d tracked(0.01, -0.02, 0.04);
  ASSERT_EQ(world.update_fingertip(1, tracked, r), hc::TouchStatus::kOk);
  bool touched = false;
  for (int i = 0; i < 150; ++i) {
    tracked += Vector3d(0.0001, 0.0, -1.0) * kTick_s;  // 1 m/s down, 0.1 m/s sideways
    ASSERT_EQ(world.update_fingertip(1, tracked, r), hc::TouchStatus::kOk);
    const hc::ProxyState& s = world.proxies()[1];
    ASSERT_GE(s.proxy_m.z(), r - 1e-12) << "tick " << i;
    if (tracked.z() < r - 1e-4) {
      touched = true;
      ASSERT_TRUE(s.in_contact) << "tick " << i;
      EXPECT_NEAR(s.proxy_m.z(), r, 2e-5);
      EXPECT_TRUE(s.contact.normal.isApprox(Vector3d::UnitZ(), 1e-9));
      const Vector3d f = force(s);
      EXPECT_GT(f.z(), 0.0);
      EXPECT_NEAR(f.z(), 500.0 * (s.proxy_m.z() - tracked.z()), 1e-9);
      EXPECT_LT(std::hypot(f.x(), f.y()), 1e-6 * f.z());  // slides: no lateral drag
      EXPECT_NEAR(s.contact.depth_m, s.proxy_m.z() - tracked.z(), 1e-9);
    }
  }
  EXPECT_TRUE(touched);
  EXPECT_LT(tracked.z(), -0.1);  // the tracked point ended 10 cm behind the shell
  // A jump of a metre through the shell in one tick.
  ASSERT_EQ(world.update_fingertip(1, Vector3d(0.0, 0.0, -1.0), r), hc::TouchStatus::kOk);
  EXPECT_GE(world.proxies()[1].proxy_m.z(), r - 1e-12);
  // Back out: the proxy follows freely.
  ASSERT_EQ(world.update_fingertip(1, Vector3d(0.02, 0.0, 0.05), r), hc::TouchStatus::kOk);
  EXPECT_FALSE(world.proxies()[1].in_contact);
  EXPECT_TRUE(world.proxies()[1].proxy_m.isApprox(Vector3d(0.02, 0.0, 0.05), 1e-12));
}

TEST(Touch, PopThroughFromBelowToo) {
  // Zero-thickness surfaces are two-sided.
  hc::TouchWorld world(one(hc::test::square(0.1)));
  const double r = 0.005;
  Vector3d tracked(0.0, 0.0, -0.02);
  world.update_fingertip(0, tracked, r);
  for (int i = 0; i < 60; ++i) {
    tracked.z() += 0.001;
    world.update_fingertip(0, tracked, r);
    ASSERT_LE(world.proxies()[0].proxy_m.z(), -r + 1e-12);
  }
  EXPECT_LT(force(world.proxies()[0]).z(), 0.0);
}

TEST(Touch, SlidesAlongASphereWithoutStickingOrJitter) {
  const double R = 0.05, r = 0.006, inside = 0.004;
  const hc::Scene scene = one(hc::test::uv_sphere(R, 64, 128), 400.0);
  hc::TouchWorld world(scene);
  // A circle tilted 30 degrees about x, 4 mm inside the surface, at 0.2 m/s.
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(0.5236, Vector3d::UnitX()).toRotationMatrix();
  auto on_circle = [&](double angle, double radius) -> Vector3d {
    return tilt * Vector3d(radius * std::cos(angle), radius * std::sin(angle), 0.0);
  };
  // Approach from outside along the radius.
  for (int i = 0; i <= 40; ++i) {
    world.update_fingertip(2, on_circle(0.0, R + 0.02 - (0.02 + inside) * i / 40.0), r);
  }
  const double speed = 0.2;
  const double dphi = speed * kTick_s / (R - inside);
  auto angle_of = [&](const Vector3d& p) {
    const Vector3d l = tilt.transpose() * p;
    return std::atan2(l.y(), l.x());
  };
  double last_angle = angle_of(world.proxies()[2].proxy_m);
  double f_sum = 0.0, f2_sum = 0.0;
  const int n = static_cast<int>(1.5 / dphi);  // 1.5 rad of sliding
  for (int i = 1; i <= n; ++i) {
    ASSERT_EQ(world.update_fingertip(2, on_circle(i * dphi, R - inside), r), hc::TouchStatus::kOk);
    const hc::ProxyState& s = world.proxies()[2];
    ASSERT_TRUE(s.in_contact) << "tick " << i;
    const double dist = s.proxy_m.norm();
    // On the tessellated surface: faces lie at most ~16 um inside the sphere.
    ASSERT_GT(dist, R + r - 5e-5) << "tick " << i;
    ASSERT_LT(dist, R + r + 2e-5) << "tick " << i;
    const double a = angle_of(s.proxy_m);
    const double step = a - last_angle;
    // No sticking: every tick moves forward. On a facet the proxy moves with the tracked point
    // (angular ratio (R - inside) / (R + r) = 0.82); crossing an edge between facets 2.8 degrees
    // apart, the nearest free point swings round the edge, a step of at most about
    // (r + inside) * 2.8 deg. No step goes back and none jumps further than that.
    ASSERT_GT(step, 0.75 * dphi) << "tick " << i;
    ASSERT_LT(step, 3.0 * dphi) << "tick " << i;
    ASSERT_NEAR(a, i * dphi, 0.008) << "tick " << i;
    last_angle = a;
    const double f = force(s).norm();
    f_sum += f;
    f2_sum += f * f;
    // The force points out of the sphere.
    ASSERT_GT(force(s).dot(s.proxy_m.normalized()), 0.95 * f);
  }
  const double mean = f_sum / n;
  const double sd = std::sqrt(std::max(0.0, f2_sum / n - mean * mean));
  EXPECT_NEAR(mean, 400.0 * (r + inside), 0.05 * 400.0 * (r + inside));
  EXPECT_LT(sd, 0.02 * mean);
}

TEST(Touch, ProxyNeverCrossesTheSurfaceOnRandomPaths) {
  std::mt19937 rng(20261214);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::vector<std::pair<std::string, hc::Mesh>> meshes = {
      {"square shell", hc::test::square(0.05)},
      {"hemisphere shell", hc::test::uv_sphere(0.04, 16, 24, true)},
      {"closed sphere", hc::test::uv_sphere(0.03, 12, 16)},
  };
  for (const auto& [name, mesh] : meshes) {
    SCOPED_TRACE(name);
    const hc::Scene scene = one(mesh);
    hc::TouchWorld world(scene);
    int contacts = 0;
    for (int path = 0; path < 60; ++path) {
      const double r = 0.002 + 0.008 * unit(rng);
      Vector3d tracked;
      do {  // start where the sphere is free
        tracked = 0.07 * Vector3d(u(rng), u(rng), u(rng));
      } while (mesh_distance(mesh, tracked) <= r + 1e-4);
      hc::HandInput reset_in;
      reset_in.fingertips_m[0] = tracked;
      reset_in.fingertip_radius_m[0] = r;
      world.reset(reset_in);
      Vector3d last = tracked;
      for (int step = 0; step < 60; ++step) {
        const double scale = unit(rng) < 0.1 ? 0.1 : 0.004;  // now and then a big jump
        tracked += scale * Vector3d(u(rng), u(rng), u(rng));
        tracked = tracked.cwiseMax(Vector3d::Constant(-0.1)).cwiseMin(Vector3d::Constant(0.1));
        ASSERT_NE(world.update_fingertip(0, tracked, r), hc::TouchStatus::kBadInput);
        const Vector3d p = world.proxies()[0].proxy_m;
        contacts += world.proxies()[0].in_contact ? 1 : 0;
        ASSERT_FALSE(segment_crosses(mesh, last, p)) << "path " << path << " step " << step;
        ASSERT_GE(mesh_distance(mesh, p), r - 1e-9) << "path " << path << " step " << step;
        last = p;
      }
    }
    EXPECT_GT(contacts, 50);  // the paths did touch
  }
}

TEST(Touch, ExactSweepAgreesWithBulletConvexSweepTest) {
  const hc::Scene scene = one(hc::test::uv_sphere(0.05, 24, 48));
  hc::TouchWorld world(scene);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int both = 0, disagree = 0;
  for (int i = 0; i < 500; ++i) {
    const Vector3d from = Vector3d(u(rng), u(rng), u(rng)).normalized() * 0.09;
    const Vector3d to = 0.04 * Vector3d(u(rng), u(rng), u(rng));
    const double r = 0.005;
    const hc::SweepHit a = world.sweep(from, to, r);
    const hc::SweepHit b = world.reference_sweep(from, to, r);
    if (a.hit != b.hit) {
      ++disagree;
      continue;
    }
    if (!a.hit) continue;
    ++both;
    const double len = (to - from).norm();
    // Bullet's conservative advancement stops within 1 um (1e-3 units in this mm world).
    EXPECT_NEAR(a.fraction * len, b.fraction * len, 3e-6) << i;
    EXPECT_GT(a.normal.dot(b.normal), 0.99) << i;
  }
  EXPECT_GT(both, 400);
  EXPECT_LE(disagree, 2);
}

TEST(Touch, InsideCornerHoldsOnThreePlanes) {
  // Three faces of a box corner (open): floor z=0, walls x=0 and y=0, each 10 cm.
  hc::Mesh m;
  m.vertices_m = {{0, 0, 0},   {0.1, 0, 0},   {0.1, 0.1, 0}, {0, 0.1, 0},
                  {0, 0, 0.1}, {0.1, 0, 0.1}, {0, 0.1, 0.1}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 1, 5}, {0, 5, 4}, {0, 3, 6}, {0, 6, 4}};
  hc::TouchWorld world(one(m));
  const double r = 0.005;
  Vector3d tracked(0.05, 0.05, 0.05);
  world.update_fingertip(0, tracked, r);
  for (int i = 0; i < 200; ++i) {
    tracked -= Vector3d(0.0004, 0.0003, 0.0005);
    world.update_fingertip(0, tracked, r);
    const Vector3d p = world.proxies()[0].proxy_m;
    ASSERT_GE(p.minCoeff(), r - 1e-12) << i;
  }
  const hc::ProxyState& s = world.proxies()[0];
  EXPECT_TRUE(s.in_contact);
  // In the corner, one skin (10 um) or less off each wall.
  EXPECT_LT((s.proxy_m - Vector3d::Constant(r)).cwiseAbs().maxCoeff(), 1.5e-5) << s.proxy_m;
  EXPECT_EQ(s.planes, 3);
  EXPECT_GT(force(s).minCoeff(), 0.0);  // pushes out of all three faces
}

TEST(Touch, PhalanxCapsuleContacts) {
  hc::TouchWorld world(one(hc::test::square(0.1)));
  hc::HandInput in;
  in.phalanges[4] = {Vector3d(-0.02, 0.0, 0.005), Vector3d(0.02, 0.0, 0.006), 0.008};  // lies on it
  in.phalanges[7] = {Vector3d(0.03, 0.03, 0.004), Vector3d(0.03, 0.03, -0.01), 0.007};  // crosses
  in.phalanges[9] = {Vector3d(0.0, 0.05, 0.02), Vector3d(0.0, 0.07, 0.02), 0.008};      // free
  ASSERT_EQ(world.update(in), hc::TouchStatus::kOk);
  const hc::ContactSet& cs = world.contacts();
  ASSERT_EQ(cs.count, 2);
  EXPECT_EQ(cs.items[0].segment, 4);
  EXPECT_NEAR(cs.items[0].depth_m, 0.003, 1e-9);  // deepest point: the lower end
  EXPECT_TRUE(cs.items[0].normal.isApprox(Vector3d::UnitZ(), 1e-9));
  EXPECT_NEAR(cs.items[0].point_m.x(), -0.02, 1e-9);
  EXPECT_NEAR(cs.items[0].point_m.z(), 0.0, 1e-12);
  EXPECT_EQ(cs.items[1].segment, 7);
  EXPECT_NEAR(cs.items[1].depth_m, 0.007 + 0.004, 1e-9);
  EXPECT_TRUE(cs.items[1].normal.isApprox(Vector3d::UnitZ(), 1e-9));  // toward the proximal end
  EXPECT_EQ(cs.items[1].object, 0);
}

TEST(Touch, BadInputKeepsTheProxy) {
  hc::TouchWorld world(one(hc::test::square(0.1)));
  ASSERT_EQ(world.update_fingertip(0, Vector3d(0, 0, 0.02), 0.005), hc::TouchStatus::kOk);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(world.update_fingertip(0, Vector3d(nan, 0, 0), 0.005), hc::TouchStatus::kBadInput);
  EXPECT_EQ(world.update_fingertip(0, Vector3d(0, 0, 1e6), 0.005), hc::TouchStatus::kBadInput);
  EXPECT_EQ(world.update_fingertip(0, Vector3d(0, 0, 0.01), nan), hc::TouchStatus::kBadInput);
  EXPECT_EQ(world.update_fingertip(7, Vector3d(0, 0, 0.01), 0.005), hc::TouchStatus::kBadInput);
  EXPECT_TRUE(world.proxies()[0].proxy_m.isApprox(Vector3d(0, 0, 0.02)));
  hc::HandInput in;
  in.fingertips_m[0] = Vector3d(0, 0, 0.02);
  in.fingertip_radius_m[0] = 0.005;
  in.phalanges[0] = {Vector3d(nan, 0, 0), Vector3d(0, 0, 0), 0.008};
  EXPECT_EQ(world.update(in), hc::TouchStatus::kBadInput);
  EXPECT_EQ(hc::touch_status_name(hc::TouchStatus::kBadInput), "bad_input");
  EXPECT_EQ(hc::touch_status_name(hc::TouchStatus::kOk), "ok");
  EXPECT_EQ(hc::touch_status_name(hc::TouchStatus::kSlideLimit), "slide_limit");
  EXPECT_EQ(hc::touch_status_name(static_cast<hc::TouchStatus>(3)), "unknown");
}

TEST(Touch, WholeHandTickAllocatesNothingAfterWarmUp) {
  const hc::Scene scene = one(hc::test::uv_sphere(0.05, 32, 64));
  hc::TouchWorld world(scene);
  hc::HandInput in;
  for (std::size_t f = 0; f < hc::kFingers; ++f) {
    const double a = 0.3 * static_cast<double>(f);
    const Vector3d dir(std::cos(a), std::sin(a), 0.2);
    in.fingertip_radius_m[f] = 0.007;
    in.fingertips_m[f] = dir.normalized() * 0.09;
    for (int k = 0; k < 3; ++k) {
      in.phalanges[f * 3 + k] = {dir.normalized() * (0.09 + 0.02 * (3 - k)),
                                 dir.normalized() * (0.09 + 0.02 * (2 - k)), 0.008};
    }
  }
  world.reset(in);
  auto press = [&](double depth) {
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      const Vector3d dir = in.fingertips_m[f].normalized();
      in.fingertips_m[f] = dir * (0.05 + 0.007 - depth);
      for (int k = 0; k < 3; ++k) {
        auto& c = in.phalanges[f * 3 + k];
        c.a_m = dir * (0.057 - depth + 0.02 * (3 - k));
        c.b_m = dir * (0.057 - depth + 0.02 * (2 - k));
      }
    }
    return world.update(in);
  };
  for (int i = 0; i < 20; ++i)
    ASSERT_EQ(press(0.0002 * i), hc::TouchStatus::kOk);
  std::uint64_t refills = 0;
  for (std::size_t f = 0; f < hc::kFingers; ++f)
    refills += world.cache_stats(f).refills;
  hapticd::test::ThreadAllocationScope scope;
  int contacts = 0;
  for (int i = 0; i < 500; ++i) {
    if (press(0.004 + 0.003 * std::sin(i * 0.05)) != hc::TouchStatus::kOk) FAIL();
    contacts += world.contacts().count;
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GE(contacts, 500 * 5);  // every fingertip touched in every tick
  // The proxies' candidate caches were refilled on the way (and that allocated nothing either).
  std::uint64_t refills_after = 0;
  for (std::size_t f = 0; f < hc::kFingers; ++f)
    refills_after += world.cache_stats(f).refills;
  EXPECT_GT(refills_after, refills);
}

TEST(Touch, HandInputFromTheHandModelsPose) {
  // A posed hand from hand_model's forward kinematics, above the square, then lowered onto it.
  const hapticd::hand::HandGeometry g = hapticd::hand::HandGeometry::from_hand_size(0.19, 0.085);
  hapticd::hand::JointAngles joints{};
  Eigen::Isometry3d wrist = Eigen::Isometry3d::Identity();
  wrist.translation() = Vector3d(0.0, 0.0, 0.3);
  hapticd::hand::HandPose pose;
  ASSERT_TRUE(hapticd::hand::forward_kinematics(g, joints, wrist, pose));
  hc::HandInput in;
  hc::hand_input_from_pose(pose, in);
  for (std::size_t f = 0; f < hc::kFingers; ++f) {
    EXPECT_TRUE(in.fingertips_m[f].isApprox(pose.fingertips_world_m[f]));
    EXPECT_EQ(in.fingertip_radius_m[f], pose.phalanges_world[f * 3 + 2].radius_m);
    EXPECT_GT(in.fingertip_radius_m[f], 0.0);
  }
  EXPECT_TRUE(in.phalanges[7].a_m.isApprox(pose.phalanges_world[7].a_m));
  // Lower the whole hand through a large square: no fingertip proxy passes it.
  hc::TouchWorld world(one(hc::test::square(1.0)));
  for (std::size_t f = 0; f < hc::kFingers; ++f) {
    ASSERT_GT(in.fingertips_m[f].z(), in.fingertip_radius_m[f] + 0.01);
  }
  world.reset(in);
  for (int i = 0; i < 600; ++i) {
    wrist.translation().z() = 0.3 - 0.001 * i;
    ASSERT_TRUE(hapticd::hand::forward_kinematics(g, joints, wrist, pose));
    hc::hand_input_from_pose(pose, in);
    ASSERT_NE(world.update(in), hc::TouchStatus::kBadInput);
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      // Every fingertip started above the square: every proxy stays on top of it.
      ASSERT_GE(world.proxies()[f].proxy_m.z(), in.fingertip_radius_m[f] - 1e-9) << i << " " << f;
    }
  }
  int touching = 0;
  for (std::size_t f = 0; f < hc::kFingers; ++f)
    touching += world.proxies()[f].in_contact ? 1 : 0;
  EXPECT_EQ(touching, 5);  // the wrist ended 30 cm below the square
  EXPECT_GE(world.contacts().count, 5);
}

TEST(TouchCache, SameResultsWithAndWithoutTheCacheOnRandomPaths) {
  {
    SCOPED_TRACE("closed sphere");
    EXPECT_GT(compare_cache_on_off(one(hc::test::uv_sphere(0.04, 24, 48)), 11, 40, 80), 300);
  }
  {
    SCOPED_TRACE("hemisphere shell");
    EXPECT_GT(compare_cache_on_off(one(hc::test::uv_sphere(0.04, 16, 24, true)), 12, 40, 80), 200);
  }
  {
    // Two objects, one turned and moved: candidates of both, grouped per object.
    std::vector<hc::SceneObject> v;
    v.push_back(hc::test::object("ball", hc::test::uv_sphere(0.03, 16, 32), 400.0));
    hc::SceneObject plate = hc::test::object("plate", grid(0.06, 12), 700.0);
    plate.spec.pose_in_world = Eigen::Translation3d(0.0, 0.0, -0.025) *
                               Eigen::AngleAxisd(0.4, Vector3d(1.0, 0.5, 0.0).normalized());
    v.push_back(std::move(plate));
    const hc::Scene scene = hc::make_scene("two", std::move(v));
    SCOPED_TRACE("sphere and plate");
    EXPECT_GT(compare_cache_on_off(scene, 13, 40, 80), 300);
    EXPECT_GT(compare_phalanges_on_off(scene, 15, 300), 500);
  }
  {
    SCOPED_TRACE("phalanges, closed sphere");
    EXPECT_GT(compare_phalanges_on_off(one(hc::test::uv_sphere(0.04, 24, 48)), 16, 300), 500);
  }
}

TEST(TouchCache, RefilledOnlyWhenASweepLeavesItsBall) {
  const double R = 0.05, r = 0.006;
  hc::TouchWorld world(one(hc::test::uv_sphere(R, 64, 128)));
  EXPECT_EQ(world.cache_stats(1).refills, 0u);
  EXPECT_EQ(world.cache_stats(9).refills, 0u);  // out of range: zeros
  // Free, far from the sphere: the first sweep fills an empty but valid cache.
  ASSERT_EQ(world.update_fingertip(1, Vector3d(0.0, 0.0, 0.2), r), hc::TouchStatus::kOk);
  ASSERT_EQ(world.update_fingertip(1, Vector3d(0.0, 0.0, 0.19), r), hc::TouchStatus::kOk);
  hc::ProxyCacheStats s = world.cache_stats(1);
  EXPECT_EQ(s.refills, 1u);
  EXPECT_TRUE(s.valid);
  EXPECT_EQ(s.candidates, 0u);
  // Down onto the sphere and 2 mm into it: the cache refills as the sweeps leave its ball.
  for (int i = 1; i <= 40; ++i) {
    world.update_fingertip(1, Vector3d(0.0, 0.0, 0.19 - (0.19 - (R + r - 0.002)) * i / 40.0), r);
  }
  ASSERT_TRUE(world.proxies()[1].in_contact);
  s = world.cache_stats(1);
  EXPECT_TRUE(s.valid);
  EXPECT_GT(s.candidates, 0u);
  EXPECT_GT(s.refills, 1u);
  // Small motions inside the ball (0.2 mm, against a 2 mm margin): no refill, every sweep cached.
  const std::uint64_t refills = s.refills;
  const std::uint64_t cached = s.cached_sweeps;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Vector3d jitter = 0.0002 * Vector3d(u(rng), u(rng), 0.0);
    ASSERT_EQ(world.update_fingertip(1, Vector3d(0.0, 0.0, R + r - 0.002) + jitter, r),
              hc::TouchStatus::kOk);
    ASSERT_TRUE(world.proxies()[1].in_contact);
  }
  s = world.cache_stats(1);
  EXPECT_EQ(s.refills, refills);
  EXPECT_GE(s.cached_sweeps, cached + 200);
  EXPECT_EQ(s.uncached_sweeps, 0u);
  // Sliding 1 cm across the surface leaves the ball: refilled, still cached, still in contact.
  for (int i = 1; i <= 50; ++i) {
    const double a = 0.01 / (R - 0.002) * i / 50.0;
    ASSERT_EQ(
        world.update_fingertip(1, (R + r - 0.002) * Vector3d(std::sin(a), 0.0, std::cos(a)), r),
        hc::TouchStatus::kOk);
    ASSERT_TRUE(world.proxies()[1].in_contact);
  }
  s = world.cache_stats(1);
  EXPECT_GT(s.refills, refills);
  EXPECT_EQ(s.uncached_sweeps, 0u);
  // Other fingers' caches are their own.
  EXPECT_EQ(world.cache_stats(0).refills, 0u);
}

TEST(TouchCache, TooManyTrianglesAroundFallsBackToTheBvhWalk) {
  // 0.5 mm cells: an 8 mm proxy's ball holds far more than the cache's 1024 triangles.
  const hc::Scene scene = one(grid(0.03, 120));
  hc::TouchWorld world(scene);
  const double r = 0.008;
  Vector3d tracked(0.001, 0.002, 0.02);
  world.update_fingertip(2, tracked, r);
  for (int i = 0; i < 60; ++i) {
    tracked += Vector3d(0.0001, 0.0, -0.0005);
    ASSERT_EQ(world.update_fingertip(2, tracked, r), hc::TouchStatus::kOk);
    ASSERT_GE(world.proxies()[2].proxy_m.z(), r - 1e-12) << i;
  }
  EXPECT_TRUE(world.proxies()[2].in_contact);
  const hc::ProxyCacheStats s = world.cache_stats(2);
  EXPECT_FALSE(s.valid);
  EXPECT_GT(s.uncached_sweeps, 0u);
  // The overflowing ball is remembered: not gathered again for every sweep inside it.
  EXPECT_LT(s.refills, s.uncached_sweeps);
  // And the answers are those of the walk.
  EXPECT_GT(compare_cache_on_off(scene, 14, 20, 60), 40);
}

TEST(TouchCache, MarginIsChecked) {
  hc::TouchConfig c;
  c.candidate_cache_margin_m = -0.001;
  EXPECT_THROW(hc::TouchWorld(one(hc::test::square(0.1)), c), hc::SceneError);
  c.candidate_cache_margin_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(hc::TouchWorld(one(hc::test::square(0.1)), c), hc::SceneError);
}
