// Levels of detail and scale: the scene file's lod_* keys, the simplifier, views of a scene, and
// the proxies re-seated outside the new surface when the level or the scale changes mid-touch.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "geometry.hpp"  // the exact closest point on a triangle (Ericson)
#include "hapticd/collision/scene.hpp"
#include "hapticd/collision/touch_world.hpp"
#include "test_meshes.hpp"

namespace hc = hapticd::collision;
namespace fs = std::filesystem;
using Eigen::Vector3d;

namespace {

void expect_scene_error(const std::string& text, const std::string& part) {
  try {
    (void)hc::parse_scene(text, "scenes/t.ini", "/nonexistent");
    FAIL() << "no error for:\n" << text;
  } catch (const hc::SceneError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("scenes/t.ini:", 0), 0u) << what;
    EXPECT_NE(what.find(part), std::string::npos) << what;
  }
}

std::string object_with(const std::string& lod_line) {
  return "[object.a]\nmesh = a.obj\nunits = m\nstiffness_n_per_m = 500\n" + lod_line + "\n";
}

/// Distance of `x` outside the closed convex mesh `m` (placed by `pose`); negative inside.
double outside_convex(const hc::Mesh& m, const Eigen::Isometry3d& pose, const Vector3d& x) {
  double plane = -1e9;
  double nearest = 1e9;
  for (const auto& t : m.triangles) {
    const Vector3d a = pose * m.vertices_m[t[0]];
    const Vector3d b = pose * m.vertices_m[t[1]];
    const Vector3d c = pose * m.vertices_m[t[2]];
    const Vector3d n = (b - a).cross(c - a).normalized();
    plane = std::max(plane, n.dot(x - a));
    const auto bt = [](const Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); };
    nearest = std::min(
        nearest,
        (bt(x) - hc::detail::closest_point_on_triangle(bt(x), bt(a), bt(b), bt(c))).length());
  }
  return plane > 0.0 ? nearest : -nearest;
}

hc::Scene sphere_scene_with_levels() {
  hc::SceneObject o = hc::test::object("ball", hc::test::uv_sphere(0.05, 48, 96), 600.0, 0.5);
  o.spec.pose_in_world.translation() = Vector3d(0.0, 0.4, 0.1);
  o.levels.push_back(hc::simplify_mesh(o.mesh, 800, 0.0, "ball"));
  o.levels.push_back(hc::simplify_mesh(o.mesh, 120, 0.0, "ball"));
  std::vector<hc::SceneObject> v;
  v.push_back(std::move(o));
  return hc::make_scene("balls", std::move(v));
}

}  // namespace

TEST(Levels, SceneFileKeysAreParsedInOrder) {
  auto spec = hc::parse_scene(object_with("lod_triangles = 2000 500 100"), "t.ini", "/s");
  ASSERT_EQ(spec.objects[0].levels.size(), 3u);
  EXPECT_EQ(spec.objects[0].levels[2].target_triangles, 100u);
  EXPECT_EQ(spec.objects[0].levels_line, 5);
  spec = hc::parse_scene(object_with("lod_error_m = 0.001 0.004"), "t.ini", "/s");
  EXPECT_DOUBLE_EQ(spec.objects[0].levels[1].target_error_m, 0.004);
  spec = hc::parse_scene(object_with("lod_meshes = a-1.obj /abs/a-2.ply"), "t.ini", "/s");
  EXPECT_EQ(spec.objects[0].levels[0].mesh_path, fs::path("/s/a-1.obj"));
  EXPECT_EQ(spec.objects[0].levels[1].mesh_path, fs::path("/abs/a-2.ply"));
}

TEST(Levels, BadLevelKeysNameTheLineAndKey) {
  struct Bad {
    const char* lod_lines;  ///< the object's lod_* lines (from line 5)
    const char* part;       ///< in the error they give
  };
  const Bad bad[] = {
      {"lod_triangles = 500 2000", ":5: key 'lod_triangles' = '2000': each level must have fewer"},
      {"lod_triangles = 0", ":5: key 'lod_triangles' = '0'"},
      {"lod_triangles = 12x", "not a triangle count"},
      {"lod_error_m = 0.004 0.001", "larger error"},
      {"lod_error_m = nan", "not a finite number"},
      {"lod_error_m = 0", "must be > 0"},
      {"lod_triangles =", "expected 1..8 values"},
      {"lod_triangles = 9 8 7 6 5 4 3 2 1", "expected 1..8 values"},
      {"lod_triangles = 100\nlod_error_m = 0.01",
       ":6: key 'lod_error_m' = '0.01': levels of detail already given on line 5"},
  };
  for (const Bad& b : bad)
    expect_scene_error(object_with(b.lod_lines), b.part);
}

TEST(Levels, SimplifierReachesTheTargetAndKeepsTheSurface) {
  const hc::Mesh full = hc::test::uv_sphere(0.05, 48, 96);
  const hc::Mesh coarse = hc::simplify_mesh(full, 500, 0.0, "ball");
  EXPECT_LE(coarse.triangles.size(), 500u);
  EXPECT_GT(coarse.triangles.size(), 100u);
  for (const auto& v : coarse.vertices_m)
    EXPECT_NEAR(v.norm(), 0.05, 1e-6);  // edge collapse keeps original vertices
  // By error: within 1 mm of the surface, coarser than the full mesh, and finer at 0.2 mm.
  const hc::Mesh by_error = hc::simplify_mesh(full, 0, 0.001, "ball");
  const hc::Mesh finer = hc::simplify_mesh(full, 0, 0.0002, "ball");
  EXPECT_LT(by_error.triangles.size(), finer.triangles.size());
  EXPECT_LT(finer.triangles.size(), full.triangles.size());
  for (const auto& t : by_error.triangles) {  // each face's centre lies within ~1 mm of the sphere
    const Vector3d c =
        (by_error.vertices_m[t[0]] + by_error.vertices_m[t[1]] + by_error.vertices_m[t[2]]) / 3.0;
    EXPECT_GT(c.norm(), 0.05 - 0.002);  // meshopt's error is approximate: within 2x
  }
  EXPECT_THROW((void)hc::simplify_mesh(full, 0, 0.0, "ball"), hc::SceneError);
}

TEST(Levels, LoadSceneGeneratesAndReadsLevels) {
  const fs::path dir =
      fs::temp_directory_path() /
      ("hapticd_levels_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  fs::create_directories(dir);
  const hc::Mesh m = hc::test::uv_sphere(50.0, 24, 48);  // mm
  std::ofstream obj(dir / "ball.obj");
  for (const auto& v : m.vertices_m)
    obj << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& t : m.triangles)
    obj << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  obj.close();
  std::ofstream(dir / "s.ini") << "[object.ball]\nmesh = ball.obj\nunits = mm\n"
                                  "stiffness_n_per_m = 500\nlod_triangles = 400 60\n"
                                  "[object.twin]\nmesh = ball.obj\nunits = mm\n"
                                  "stiffness_n_per_m = 500\nlod_meshes = ball.obj\n";
  const hc::Scene s = hc::load_scene(dir / "s.ini");
  ASSERT_EQ(s.objects[0].level_count(), 3u);
  EXPECT_LE(s.objects[0].level(1).triangles.size(), 400u);
  EXPECT_LE(s.objects[0].level(2).triangles.size(), 60u);
  EXPECT_NEAR(s.objects[0].level(2).vertices_m[0].norm(), 0.05, 1e-6);  // in metres
  ASSERT_EQ(s.objects[1].level_count(), 2u);
  EXPECT_EQ(s.objects[1].level(1).triangles.size(), s.objects[1].mesh.triangles.size());
  // A level file that is missing: named with the scene's line and key.
  std::ofstream(dir / "bad.ini") << "[object.ball]\nmesh = ball.obj\nunits = mm\n"
                                    "stiffness_n_per_m = 500\nlod_meshes = ball.obj gone.obj\n";
  try {
    (void)hc::load_scene(dir / "bad.ini");
    ADD_FAILURE() << "no error";
  } catch (const hc::SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.ini:5: key 'lod_meshes' of [object.ball], level 2"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("gone.obj"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(Levels, ViewsPickLevelsAndScaleAboutAPoint) {
  const hc::Scene base = sphere_scene_with_levels();
  hc::SceneView view;
  view.levels = {2};
  const hc::Scene coarse = hc::scene_at(base, view);
  EXPECT_EQ(coarse.objects[0].mesh.triangles.size(), base.objects[0].level(2).triangles.size());
  EXPECT_TRUE(coarse.objects[0].levels.empty());
  view.levels = {3};
  EXPECT_THROW((void)hc::scene_at(base, view), hc::SceneError);
  const Vector3d centre(0.0, 0.4, 0.15);  // the top of the ball
  const hc::SceneView big = hc::rescaled(hc::SceneView{}, 2.0, centre);
  EXPECT_TRUE(big.apply(centre).isApprox(centre));
  const hc::Scene scaled = hc::scene_at(base, big);
  EXPECT_NEAR(scaled.objects[0].world_bounds_m.max().z(), 0.15, 1e-9);  // the top stays put
  EXPECT_NEAR(scaled.objects[0].world_bounds_m.min().z(), 0.15 - 0.2, 1e-9);
  // Composition: back to 1x about another point; view_change maps points between the views.
  const hc::SceneView back = hc::rescaled(big, 1.0, Vector3d(0.1, 0.2, 0.3));
  const Vector3d p(0.01, 0.4, 0.1);
  EXPECT_TRUE(hc::view_change(big, back) * big.apply(p) - back.apply(p) == Vector3d::Zero() ||
              (hc::view_change(big, back) * big.apply(p)).isApprox(back.apply(p)));
  EXPECT_THROW((void)hc::rescaled(big, 10.5, centre), hc::SceneError);
  EXPECT_THROW((void)hc::rescaled(big, 0.05, centre), hc::SceneError);
  EXPECT_THROW((void)hc::rescaled(big, std::nan(""), centre), hc::SceneError);
}

// Touching, then switching level or scale: every proxy is outside the new surface at once and
// after the next updates, whatever the switch.
TEST(Levels, SwitchingWhileTouchingNeverLeavesAProxyInside) {
  const hc::Scene base = sphere_scene_with_levels();
  const Vector3d centre(0.0, 0.4, 0.1);
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> level(0, 2);
  std::uniform_real_distribution<double> log_scale(std::log(0.3), std::log(3.0));
  const double radius = 0.008;
  int reseated = 0;
  for (int trial = 0; trial < 40; ++trial) {
    hc::SceneView view;
    view.levels = {static_cast<std::size_t>(level(rng))};
    auto world = std::make_unique<hc::TouchWorld>(hc::scene_at(base, view));
    // Five fingertips pressing 8 mm into the ball from random directions above it.
    std::array<Vector3d, hc::kFingers> start;
    std::array<Vector3d, hc::kFingers> tracked;
    hc::HandInput in;
    for (std::size_t f = 0; f < hc::kFingers; ++f) {
      Vector3d d(u(rng), u(rng), std::abs(u(rng)) + 0.3);
      d.normalize();
      start[f] = centre + d * 0.09;  // outside, then pressing in
      tracked[f] = centre + d * (0.05 + radius - 0.008);
      in.fingertips_m[f] = start[f];
      in.fingertip_radius_m[f] = radius;
    }
    world->reset(in);
    for (int step = 1; step <= 20; ++step) {
      for (std::size_t f = 0; f < hc::kFingers; ++f)
        in.fingertips_m[f] = start[f] + (tracked[f] - start[f]) * (step / 20.0);
      (void)world->update(in);
    }
    ASSERT_TRUE(world->proxies()[1].in_contact)
        << world->proxies()[1].proxy_m.transpose() << " / " << tracked[1].transpose() << " / "
        << (world->proxies()[1].proxy_m - centre).norm() << " trial " << trial << " level "
        << view.levels[0] << " sweep " << world->sweep(start[1], tracked[1], radius).hit
        << " bounds " << hc::scene_at(base, view).objects[0].world_bounds_m.max().transpose();
    const hc::SceneView next =
        trial % 2 == 0
            ? hc::rescaled(view, std::exp(log_scale(rng)), world->proxies()[1].contact.point_m)
            : hc::SceneView{{static_cast<std::size_t>(level(rng))}, 1.0, Vector3d::Zero()};
    const hc::Scene shown = hc::scene_at(base, next);
    hc::TouchWorld after(shown);
    reseated += static_cast<int>(after.reseat(world->proxies(), hc::view_change(view, next)));
    const hc::SceneObject& o = shown.objects[0];
    for (int step = 0; step < 3; ++step) {
      for (std::size_t f = 0; f < hc::kFingers; ++f) {
        const Vector3d p = after.proxies()[f].proxy_m;
        EXPECT_GT(outside_convex(o.mesh, o.spec.pose_in_world, p), radius - 2e-5)
            << "trial " << trial << " finger " << f << " step " << step;
        EXPECT_TRUE(after.proxies()[f].tracked_m.isApprox(in.fingertips_m[f]));
      }
      (void)after.update(in);
    }
    world.reset();
  }
  EXPECT_GT(reseated, 20);  // the switches did have proxies to lift
}
