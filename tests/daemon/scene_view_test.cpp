// hapticd/scene's content (daemon/src/scene_view.cpp): meshes within the display budget go out
// whole, larger ones are decimated below it (and say so), and every object carries its id, name,
// pose, material and colour.
#include "scene_view.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace hapticd::daemon {
namespace {

/// A closed UV sphere of radius r with about 2 * n * n triangles.
collision::Mesh sphere(int n, double r) {
  collision::Mesh m;
  for (int i = 0; i <= n; ++i) {
    const double th = std::numbers::pi * i / n;
    for (int j = 0; j < n; ++j) {
      const double ph = 2 * std::numbers::pi * j / n;
      m.vertices_m.emplace_back(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph),
                                r * std::cos(th));
    }
  }
  const auto at = [n](int i, int j) { return static_cast<std::uint32_t>(i * n + (j % n)); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (i > 0) m.triangles.push_back({at(i, j), at(i + 1, j), at(i, j + 1)});
      if (i < n - 1) m.triangles.push_back({at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
    }
  }
  return m;
}

TEST(SceneView, MeshWithinTheBudgetGoesOutWhole) {
  const collision::Mesh m = sphere(40, 0.05);
  const DisplayMesh d = display_mesh(m, m.triangles.size());
  EXPECT_FALSE(d.decimated);
  ASSERT_EQ(d.triangles.size(), m.triangles.size() * 3);
  ASSERT_EQ(d.vertices_m.size(), m.vertices_m.size() * 3);
  EXPECT_EQ(d.triangles[3], m.triangles[1][0]);
  EXPECT_FLOAT_EQ(d.vertices_m[4], static_cast<float>(m.vertices_m[1].y()));
}

TEST(SceneView, LargerMeshIsDecimatedBelowTheBudgetKeepingItsShape) {
  const collision::Mesh m = sphere(300, 0.05);  // ~180k triangles
  ASSERT_GT(m.triangles.size(), 150'000U);
  const std::size_t budget = 20'000;
  int passes = 0;
  const DisplayMesh d = display_mesh(m, budget, [&] { ++passes; });
  EXPECT_GT(passes, 3) << "the caller's hook runs between the clustering passes";
  EXPECT_TRUE(d.decimated);
  const std::size_t tris = d.triangles.size() / 3;
  EXPECT_LE(tris, budget);
  EXPECT_GT(tris, budget / 8) << "the finest grid that fits should use much of the budget";
  const std::size_t verts = d.vertices_m.size() / 3;
  for (std::uint32_t i : d.triangles)
    ASSERT_LT(i, verts);
  // Every decimated vertex (a mean of clustered sphere points) is near the sphere's surface.
  for (std::size_t v = 0; v < verts; ++v) {
    const double r =
        std::hypot(d.vertices_m[3 * v], d.vertices_m[3 * v + 1], d.vertices_m[3 * v + 2]);
    ASSERT_NEAR(r, 0.05, 0.005) << "vertex " << v;
  }
  // No collapsed triangle survives.
  for (std::size_t t = 0; t < tris; ++t) {
    const auto* c = &d.triangles[3 * t];
    ASSERT_TRUE(c[0] != c[1] && c[1] != c[2] && c[0] != c[2]) << "triangle " << t;
  }
}

TEST(SceneView, ObjectsCarryIdNamePoseMaterialAndColour) {
  std::vector<collision::SceneObject> objects(2);
  objects[0].spec.name = "ball";
  objects[0].spec.stiffness_n_per_m = 600;
  objects[0].spec.damping_n_s_per_m = 0.5;
  objects[0].spec.pose_in_world =
      Eigen::Translation3d(0.1, 0.45, 0.2) * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ());
  objects[0].mesh = sphere(300, 0.05);
  objects[1].spec.name = "small";
  objects[1].spec.stiffness_n_per_m = 400;
  objects[1].mesh = sphere(10, 0.02);
  const collision::Scene scene = collision::make_scene("test", std::move(objects));
  const dds::SceneDescription v = describe_scene(&scene, "/x/test.ini", 10'000);
  EXPECT_EQ(v.name, "test");
  EXPECT_EQ(v.source_file, "/x/test.ini");
  EXPECT_EQ(v.triangle_budget, 10'000U);
  ASSERT_EQ(v.objects.size(), 2U);
  const auto& a = v.objects[0];
  EXPECT_EQ(a.id, 0);
  EXPECT_EQ(a.name, "ball");
  EXPECT_DOUBLE_EQ(a.position_m[1], 0.45);
  EXPECT_NEAR(a.orientation_xyzw[2], std::sin(0.25), 1e-12);
  EXPECT_NEAR(a.orientation_xyzw[3], std::cos(0.25), 1e-12);
  EXPECT_DOUBLE_EQ(a.stiffness_n_per_m, 600);
  EXPECT_DOUBLE_EQ(a.damping_n_s_per_m, 0.5);
  EXPECT_TRUE(a.decimated);
  EXPECT_EQ(a.touch_triangles, scene.objects[0].mesh.triangles.size());
  EXPECT_LE(a.triangles.size() / 3, 10'000U);
  EXPECT_NEAR(a.world_min_m[2], 0.2 - 0.05, 1e-3);
  const auto& b = v.objects[1];
  EXPECT_EQ(b.id, 1);
  EXPECT_FALSE(b.decimated);
  EXPECT_EQ(b.triangles.size() / 3, b.touch_triangles);
  EXPECT_NE(a.colour_rgba, b.colour_rgba);
  EXPECT_EQ(a.colour_rgba[3], 1.0F);
  EXPECT_TRUE(describe_scene(nullptr, "", 10).objects.empty());
}

}  // namespace
}  // namespace hapticd::daemon
