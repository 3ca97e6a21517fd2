// Levels of detail (meshoptimizer's edge-collapse simplifier) and views of a scene: which level of
// each object is in force and the scale the whole scene is shown at.
#include <meshoptimizer.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "hapticd/collision/scene.hpp"

namespace hapticd::collision {
namespace {

bool degenerate(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2) {
  return !((p1 - p0).cross(p2 - p0).norm() > 1e-18);
}

}  // namespace

Mesh simplify_mesh(const Mesh& full, std::size_t target_triangles, double target_error_m,
                   const std::string& what) {
  if (full.triangles.empty()) throw SceneError(what + ": cannot simplify an empty mesh");
  if (!std::isfinite(target_error_m) || target_error_m < 0.0 ||
      (target_triangles == 0 && target_error_m == 0.0)) {
    throw SceneError(what + ": a level needs a triangle count or an error bound > 0");
  }
  // meshoptimizer works in float: positions relative to the mesh's centre keep their precision.
  Eigen::AlignedBox3d box;
  for (const auto& v : full.vertices_m)
    box.extend(v);
  const Eigen::Vector3d centre = box.center();
  std::vector<float> positions;
  positions.reserve(full.vertices_m.size() * 3);
  for (const auto& v : full.vertices_m) {
    for (int k = 0; k < 3; ++k)
      positions.push_back(static_cast<float>(v[k] - centre[k]));
  }
  std::vector<unsigned> indices;
  indices.reserve(full.triangles.size() * 3);
  for (const auto& t : full.triangles) {
    for (auto i : t)
      indices.push_back(i);
  }
  // Weld vertices at the same position (a mesh built in code may repeat a pole or a seam; the
  // simplifier would take the copies for a border and tear the surface there).
  std::vector<unsigned> weld(full.vertices_m.size());
  const std::size_t unique =
      meshopt_generateVertexRemap(weld.data(), indices.data(), indices.size(), positions.data(),
                                  full.vertices_m.size(), 3 * sizeof(float));
  std::vector<unsigned> welded_indices(indices.size());
  meshopt_remapIndexBuffer(welded_indices.data(), indices.data(), indices.size(), weld.data());
  std::vector<float> welded(unique * 3);
  meshopt_remapVertexBuffer(welded.data(), positions.data(), full.vertices_m.size(),
                            3 * sizeof(float), weld.data());
  std::vector<std::uint32_t> original(unique, 0);  // a full-mesh vertex of each welded one
  for (std::size_t i = full.vertices_m.size(); i-- > 0;) {
    if (weld[i] != ~0u) original[weld[i]] = static_cast<std::uint32_t>(i);
  }
  // The simplifier's error is relative to the mesh's extent; the file's is in metres.
  const float extent = meshopt_simplifyScale(welded.data(), unique, 3 * sizeof(float));
  const float relative_error =
      target_error_m > 0.0 && extent > 0.0f ? static_cast<float>(target_error_m / extent) : 1.0f;
  const std::size_t target_indices =
      target_triangles == 0 ? 0 : std::min(target_triangles, full.triangles.size()) * 3;
  std::vector<unsigned> out_indices(welded_indices.size());
  float result_error = 0.0f;
  const std::size_t n = meshopt_simplify(
      out_indices.data(), welded_indices.data(), welded_indices.size(), welded.data(), unique,
      3 * sizeof(float), target_indices, relative_error, 0, &result_error);
  out_indices.resize(n);
  // Keep only the vertices the level uses, in the full mesh's (double) coordinates.
  Mesh out;
  std::vector<std::uint32_t> remap(unique, UINT32_MAX);
  for (std::size_t f = 0; f + 2 < out_indices.size(); f += 3) {
    const std::array<std::uint32_t, 3> t{original[out_indices[f]], original[out_indices[f + 1]],
                                         original[out_indices[f + 2]]};
    if (degenerate(full.vertices_m[t[0]], full.vertices_m[t[1]], full.vertices_m[t[2]])) {
      ++out.dropped_degenerate;
      continue;
    }
    std::array<std::uint32_t, 3> tri{};
    for (int c = 0; c < 3; ++c) {
      const unsigned w = out_indices[f + static_cast<std::size_t>(c)];
      if (remap[w] == UINT32_MAX) {
        remap[w] = static_cast<std::uint32_t>(out.vertices_m.size());
        out.vertices_m.push_back(full.vertices_m[t[c]]);
      }
      tri[c] = remap[w];
    }
    out.triangles.push_back(tri);
  }
  if (out.triangles.empty()) {
    throw SceneError(what + ": the simplified level has no triangle left");
  }
  return out;
}

SceneView rescaled(const SceneView& from, double scale, const Eigen::Vector3d& centre_m) {
  if (!std::isfinite(scale) || scale < kMinViewScale || scale > kMaxViewScale) {
    std::ostringstream m;
    m << "scale " << scale << ": out of range [" << kMinViewScale << ", " << kMaxViewScale << "]";
    throw SceneError(m.str());
  }
  if (!centre_m.allFinite()) throw SceneError("scale: the centre is not finite");
  // world' = c + k (world - c), world = s b + o: world' = (k s) b + (k o + (1 - k) c).
  const double k = scale / from.scale;
  SceneView to = from;
  to.scale = scale;
  to.offset_m = k * from.offset_m + (1.0 - k) * centre_m;
  return to;
}

Eigen::Affine3d view_change(const SceneView& from, const SceneView& to) noexcept {
  // x = s0 b + o0 -> b = (x - o0) / s0 -> x' = s1 b + o1 = k x + (o1 - k o0), k = s1 / s0.
  const double k = to.scale / from.scale;
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  t.linear() *= k;
  t.translation() = to.offset_m - k * from.offset_m;
  return t;
}

Scene scene_at(const Scene& base, const SceneView& view, double max_abs_coordinate_m) {
  if (!std::isfinite(view.scale) || view.scale < kMinViewScale || view.scale > kMaxViewScale ||
      !view.offset_m.allFinite()) {
    std::ostringstream m;
    m << base.source << ": scale " << view.scale << " (offset " << view.offset_m.transpose()
      << " m): out of range [" << kMinViewScale << ", " << kMaxViewScale << "] or not finite";
    throw SceneError(m.str());
  }
  if (view.levels.size() > base.objects.size()) {
    throw SceneError(base.source + ": levels given for " + std::to_string(view.levels.size()) +
                     " objects, the scene has " + std::to_string(base.objects.size()));
  }
  std::vector<SceneObject> objects;
  objects.reserve(base.objects.size());
  for (std::size_t i = 0; i < base.objects.size(); ++i) {
    const SceneObject& in = base.objects[i];
    const std::size_t k = view.level(i);
    if (k >= in.level_count()) {
      throw SceneError(base.source + ": [object." + in.spec.name + "] has no level " +
                       std::to_string(k) + " (levels 0.." + std::to_string(in.level_count() - 1) +
                       ")");
    }
    SceneObject out;
    out.spec = in.spec;
    out.spec.levels.clear();
    out.mesh = in.level(k);
    for (auto& v : out.mesh.vertices_m)
      v *= view.scale;
    // R (s v) + (s t + o): the rotation stays, the mesh and the position scale.
    out.spec.pose_in_world.translation() = view.apply(in.spec.pose_in_world.translation());
    objects.push_back(std::move(out));
  }
  Scene s = make_scene(base.name, std::move(objects));
  s.source = base.source;
  for (const SceneObject& o : s.objects) {
    if (o.world_bounds_m.min().cwiseAbs().maxCoeff() > max_abs_coordinate_m ||
        o.world_bounds_m.max().cwiseAbs().maxCoeff() > max_abs_coordinate_m) {
      std::ostringstream m;
      m << base.source << ": [object." << o.spec.name << "] at scale " << view.scale
        << " lies beyond " << max_abs_coordinate_m << " m of the world origin";
      throw SceneError(m.str());
    }
  }
  return s;
}

}  // namespace hapticd::collision
