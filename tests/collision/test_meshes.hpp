// Small meshes built in code for the collision tests.
#pragma once

#include <cmath>
#include <numbers>
#include <string>

#include "hapticd/collision/scene.hpp"

namespace hapticd::collision::test {

/// A square of side 2*half_m in the plane z = z_m: a zero-thickness open shell (2 triangles).
inline Mesh square(double half_m, double z_m = 0.0) {
  Mesh m;
  m.vertices_m = {{-half_m, -half_m, z_m},
                  {half_m, -half_m, z_m},
                  {half_m, half_m, z_m},
                  {-half_m, half_m, z_m}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

/// A UV sphere (closed) or its upper half (open shell, z >= centre) of radius r_m at the origin.
inline Mesh uv_sphere(double r_m, int rings, int segments, bool upper_half_only = false) {
  Mesh m;
  const int ring_end = upper_half_only ? rings / 2 : rings;
  for (int i = 0; i <= ring_end; ++i) {
    const double theta = std::numbers::pi * i / rings;  // from +z
    for (int j = 0; j < segments; ++j) {
      const double phi = 2.0 * std::numbers::pi * j / segments;
      m.vertices_m.emplace_back(r_m * std::sin(theta) * std::cos(phi),
                                r_m * std::sin(theta) * std::sin(phi), r_m * std::cos(theta));
    }
  }
  auto idx = [segments](int i, int j) {
    return static_cast<std::uint32_t>(i * segments + (j % segments));
  };
  for (int i = 0; i < ring_end; ++i) {
    for (int j = 0; j < segments; ++j) {
      if (i != 0) m.triangles.push_back({idx(i, j), idx(i + 1, j), idx(i, j + 1)});
      if (i + 1 != rings) m.triangles.push_back({idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1)});
    }
  }
  return m;
}

inline SceneObject object(std::string name, Mesh mesh, double k = 500.0, double b = 1.0) {
  SceneObject o;
  o.spec.name = std::move(name);
  o.spec.stiffness_n_per_m = k;
  o.spec.damping_n_s_per_m = b;
  o.mesh = std::move(mesh);
  return o;
}

}  // namespace hapticd::collision::test
