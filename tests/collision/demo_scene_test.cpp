// The generated demo scene: a closed, consistently oriented ~100k-triangle sculpture and an open
// thin shell, both loadable through config/scenes/demo.ini.
#include <gtest/gtest.h>

#include <map>
#include <utility>

#include "geometry.hpp"  // the exact closest point on a triangle (Ericson)
#include "hapticd/collision/scene.hpp"
#include "hapticd/collision/touch_world.hpp"
#include "hapticd/force_control/guidance.hpp"

namespace hc = hapticd::collision;

namespace {

struct EdgeCounts {
  std::size_t boundary = 0;      // undirected edges used by one triangle
  std::size_t non_manifold = 0;  // used by more than two
  std::size_t misoriented = 0;   // a directed edge used twice (inconsistent winding)
};

EdgeCounts edges(const hc::Mesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : m.triangles) {
    for (int i = 0; i < 3; ++i)
      ++directed[{t[i], t[(i + 1) % 3]}];
  }
  EdgeCounts c;
  for (const auto& [e, n] : directed) {
    if (n > 1) ++c.misoriented;
    const int reverse = directed.count({e.second, e.first}) ? directed.at({e.second, e.first}) : 0;
    if (reverse == 0) ++c.boundary;
    if (n + reverse > 2) ++c.non_manifold;
  }
  return c;
}

double signed_volume(const hc::Mesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles) {
    v += m.vertices_m[t[0]].dot(m.vertices_m[t[1]].cross(m.vertices_m[t[2]])) / 6.0;
  }
  return v;
}

}  // namespace

TEST(DemoScene, SculptureIsClosedAndShellIsOpen) {
  const hc::Scene scene = hc::load_scene(HAPTICD_DEMO_SCENE);
  ASSERT_EQ(scene.objects.size(), 2u);
  const int s = scene.find("sculpture");
  const int sh = scene.find("shell");
  ASSERT_GE(s, 0);
  ASSERT_GE(sh, 0);
  const hc::Mesh& sculpture = scene.objects[static_cast<std::size_t>(s)].mesh;
  EXPECT_GT(sculpture.triangles.size(), 90'000u);
  EXPECT_LT(sculpture.triangles.size(), 110'000u);
  EXPECT_EQ(sculpture.dropped_degenerate, 0u);
  const EdgeCounts e = edges(sculpture);
  EXPECT_EQ(e.boundary, 0u);
  EXPECT_EQ(e.non_manifold, 0u);
  EXPECT_EQ(e.misoriented, 0u);
  EXPECT_GT(signed_volume(sculpture), 0.0);  // outward winding
  // Sculpture-sized: a couple of decimetres.
  const Eigen::Vector3d size = scene.objects[static_cast<std::size_t>(s)].local_bounds_m.sizes();
  EXPECT_GT(size.minCoeff(), 0.1);
  EXPECT_LT(size.maxCoeff(), 0.5);

  const hc::Mesh& shell = scene.objects[static_cast<std::size_t>(sh)].mesh;
  EXPECT_GT(edges(shell).boundary, 0u);
  EXPECT_EQ(edges(shell).non_manifold, 0u);
  hc::TouchWorld world(scene);  // builds the BVHs
  EXPECT_EQ(world.object_count(), 2u);

  // Its levels of detail (demo.ini: lod_triangles = 20000 4000): closed like level 0,
  // their volume within 2% of it, and a world at the coarsest level of both objects.
  const hc::SceneObject& so = scene.objects[static_cast<std::size_t>(s)];
  ASSERT_EQ(so.level_count(), 3u);
  EXPECT_LE(so.level(1).triangles.size(), 20'000u);
  EXPECT_GT(so.level(1).triangles.size(), 10'000u);
  EXPECT_LE(so.level(2).triangles.size(), 4'000u);
  for (std::size_t k = 1; k < 3; ++k) {
    const EdgeCounts le = edges(so.level(k));
    EXPECT_EQ(le.boundary, 0u) << "level " << k;
    // The simplifier may fold a triangle or two over (2 misoriented edges seen at 4000
    // triangles); the touch world's surfaces are two-sided, so only a few are allowed.
    EXPECT_LE(le.misoriented, 8u) << "level " << k;
    EXPECT_NEAR(signed_volume(so.level(k)) / signed_volume(sculpture), 1.0, 0.02) << "level " << k;
  }
  hc::SceneView coarse;
  coarse.levels = {2, 0};
  hc::TouchWorld coarse_world(hc::scene_at(scene, coarse));
  EXPECT_EQ(coarse_world.object_count(), 2u);
}

// config/paths/demo-tour.csv tours the sculpture: every point 28 mm from its surface (the 2 cm
// corridor plus the default fingertip's 8 mm radius, config/paths/README.md), by the exact
// point-triangle distance to the generated mesh, and outside it (the mesh is star-shaped about its
// centre: the point is farther from the centre than the surface point nearest to it).
TEST(DemoTour, EveryPointIsTheCorridorPlusAFingertipFromTheSculpture) {
  const hc::Scene scene = hc::load_scene(HAPTICD_DEMO_SCENE);
  const int s = scene.find("sculpture");
  ASSERT_GE(s, 0);
  const hc::SceneObject& o = scene.objects[static_cast<std::size_t>(s)];
  const Eigen::Isometry3d& pose = o.spec.pose_in_world;
  std::vector<Eigen::Vector3d> v;
  for (const auto& p : o.mesh.vertices_m)
    v.push_back(pose * p);
  const hapticd::force::GuidePath tour =
      hapticd::force::load_guide_path(HAPTICD_CONFIG_DIR "/paths/demo-tour.csv");
  EXPECT_DOUBLE_EQ(tour.corridor_radius_m(), 0.020);
  const Eigen::Vector3d centre = pose.translation();
  const auto bt = [](const Eigen::Vector3d& x) { return btVector3(x.x(), x.y(), x.z()); };
  for (const Eigen::Vector3d& p : tour.points_m()) {
    double best = 1e9;
    btVector3 nearest(0.0, 0.0, 0.0);
    for (const auto& t : o.mesh.triangles) {
      const btVector3 q =
          hc::detail::closest_point_on_triangle(bt(p), bt(v[t[0]]), bt(v[t[1]]), bt(v[t[2]]));
      const double d = (bt(p) - q).length();
      if (d < best) {
        best = d;
        nearest = q;
      }
    }
    EXPECT_GE(best, 0.027) << p.transpose();
    EXPECT_LE(best, 0.029) << p.transpose();
    const Eigen::Vector3d n(nearest.x(), nearest.y(), nearest.z());
    EXPECT_GT((p - centre).norm(), (n - centre).norm()) << p.transpose();
  }
}
