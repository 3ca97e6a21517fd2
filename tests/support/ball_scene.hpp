// A closed ball as a scene with levels of detail, for the tests and benchmarks of level and
// scale switches (collision's public API only).
#pragma once

#include <cmath>
#include <cstddef>
#include <initializer_list>
#include <utility>
#include <vector>

#include "hapticd/collision/scene.hpp"

namespace hapticd::test {

/// A UV ball of `radius_m` (rings x segments, single pole vertices, closed) in its own frame.
inline collision::Mesh ball_mesh(double radius_m, int rings, int segments) {
  collision::Mesh m;
  for (int i = 1; i < rings; ++i) {
    const double theta = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2.0 * M_PI * j / segments;
      m.vertices_m.emplace_back(radius_m * std::sin(theta) * std::cos(phi),
                                radius_m * std::sin(theta) * std::sin(phi),
                                radius_m * std::cos(theta));
    }
  }
  const auto top = static_cast<std::uint32_t>(m.vertices_m.size());
  m.vertices_m.emplace_back(0.0, 0.0, radius_m);
  m.vertices_m.emplace_back(0.0, 0.0, -radius_m);
  auto idx = [segments](int i, int j) {
    return static_cast<std::uint32_t>((i - 1) * segments + (j % segments));
  };
  for (int j = 0; j < segments; ++j) {
    m.triangles.push_back({top, idx(1, j), idx(1, j + 1)});
    m.triangles.push_back({top + 1, idx(rings - 1, j + 1), idx(rings - 1, j)});
  }
  for (int i = 1; i + 1 < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      m.triangles.push_back({idx(i, j), idx(i + 1, j), idx(i, j + 1)});
      m.triangles.push_back({idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1)});
    }
  }
  return m;
}

/// One object "ball" at `centre_m` (500 N/m), its levels simplified to `level_triangles`.
inline collision::Scene ball_scene(const Eigen::Vector3d& centre_m, double radius_m, int rings,
                                   int segments,
                                   std::initializer_list<std::size_t> level_triangles) {
  collision::SceneObject o;
  o.spec.name = "ball";
  o.spec.stiffness_n_per_m = 500.0;
  o.spec.damping_n_s_per_m = 0.0;
  o.spec.pose_in_world.translation() = centre_m;
  o.mesh = ball_mesh(radius_m, rings, segments);
  for (const std::size_t n : level_triangles)
    o.levels.push_back(collision::simplify_mesh(o.mesh, n, 0.0, "ball"));
  std::vector<collision::SceneObject> v;
  v.push_back(std::move(o));
  return collision::make_scene("ball", std::move(v));
}

}  // namespace hapticd::test
