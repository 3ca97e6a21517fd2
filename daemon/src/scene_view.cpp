#include "scene_view.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

namespace hapticd::daemon {
namespace {

/// Vertex clustering on a grid of `cells` cells along the longest side of `box`.
DisplayMesh cluster(const collision::Mesh& mesh, const Eigen::AlignedBox3d& box,
                    std::uint32_t cells) {
  const Eigen::Vector3d size = box.sizes();
  const double cell = std::max(size.maxCoeff(), 1e-9) / cells;
  const auto key_of = [&](const Eigen::Vector3d& v) {
    const Eigen::Vector3d q = (v - box.min()) / cell;
    const auto c = [&](double x) {
      return static_cast<std::uint64_t>(std::clamp(std::floor(x), 0.0, static_cast<double>(cells)));
    };
    return (c(q.x()) << 42) | (c(q.y()) << 21) | c(q.z());
  };
  std::unordered_map<std::uint64_t, std::uint32_t> cluster_of;
  cluster_of.reserve(mesh.vertices_m.size());
  std::vector<std::uint32_t> remap(mesh.vertices_m.size());
  std::vector<Eigen::Vector3d> sum;
  std::vector<std::uint32_t> count;
  for (std::size_t i = 0; i < mesh.vertices_m.size(); ++i) {
    const auto [it, added] =
        cluster_of.try_emplace(key_of(mesh.vertices_m[i]), static_cast<std::uint32_t>(sum.size()));
    if (added) {
      sum.emplace_back(Eigen::Vector3d::Zero());
      count.push_back(0);
    }
    remap[i] = it->second;
    sum[it->second] += mesh.vertices_m[i];
    ++count[it->second];
  }
  DisplayMesh out;
  out.decimated = true;
  std::unordered_set<std::uint64_t> seen;
  const bool exact = sum.size() < (std::size_t{1} << 21);
  for (const auto& t : mesh.triangles) {
    const std::array<std::uint32_t, 3> c{remap[t[0]], remap[t[1]], remap[t[2]]};
    if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
    std::array<std::uint64_t, 3> s{c[0], c[1], c[2]};
    std::sort(s.begin(), s.end());
    // The same three clusters twice (either winding) is one triangle: packed exactly while the
    // cluster ids fit 21 bits (below 2M clusters; past that duplicates are kept).
    if (exact && !seen.insert((s[0] << 42) | (s[1] << 21) | s[2]).second) continue;
    out.triangles.insert(out.triangles.end(), c.begin(), c.end());
  }
  out.vertices_m.reserve(sum.size() * 3);
  for (std::size_t i = 0; i < sum.size(); ++i) {
    const Eigen::Vector3d v = sum[i] / count[i];
    out.vertices_m.push_back(static_cast<float>(v.x()));
    out.vertices_m.push_back(static_cast<float>(v.y()));
    out.vertices_m.push_back(static_cast<float>(v.z()));
  }
  return out;
}

}  // namespace

DisplayMesh display_mesh(const collision::Mesh& mesh, std::size_t budget,
                         const std::function<void()>& between_passes) {
  budget = std::max<std::size_t>(budget, 1);
  if (mesh.triangles.size() <= budget) {
    DisplayMesh out;
    out.vertices_m.reserve(mesh.vertices_m.size() * 3);
    for (const auto& v : mesh.vertices_m) {
      out.vertices_m.push_back(static_cast<float>(v.x()));
      out.vertices_m.push_back(static_cast<float>(v.y()));
      out.vertices_m.push_back(static_cast<float>(v.z()));
    }
    out.triangles.reserve(mesh.triangles.size() * 3);
    for (const auto& t : mesh.triangles)
      out.triangles.insert(out.triangles.end(), t.begin(), t.end());
    return out;
  }
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh.vertices_m)
    box.extend(v);
  // The clustered triangle count grows with the grid: bisect for the finest grid that fits.
  // A surface of T triangles clustered on an n^3 grid keeps about n^2 of them: a grid of
  // 4 sqrt(T) cells is finer than any that fits the budget.
  std::uint32_t lo = 1;
  auto hi = static_cast<std::uint32_t>(
      std::min(4.0 * std::sqrt(static_cast<double>(mesh.triangles.size())) + 2.0, 1048575.0));
  DisplayMesh best = cluster(mesh, box, lo);
  while (hi - lo > 1) {
    if (between_passes) between_passes();
    const std::uint32_t mid = lo + (hi - lo) / 2;
    DisplayMesh m = cluster(mesh, box, mid);
    if (m.triangles.size() / 3 <= budget) {
      best = std::move(m);
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return best;
}

std::array<float, 4> display_colour(std::size_t index) noexcept {
  // Stone, slate, sage, lilac, teal, sand: distinct on a dark background and from the hand's
  // skin tone and orange fingertips.
  static constexpr std::array<std::array<float, 4>, 6> kPalette{{
      {0.78F, 0.76F, 0.72F, 1.0F},
      {0.42F, 0.56F, 0.72F, 1.0F},
      {0.55F, 0.68F, 0.50F, 1.0F},
      {0.66F, 0.58F, 0.76F, 1.0F},
      {0.36F, 0.66F, 0.66F, 1.0F},
      {0.85F, 0.80F, 0.60F, 1.0F},
  }};
  return kPalette[index % kPalette.size()];
}

dds::SceneDescription describe_scene(const collision::Scene* scene, const std::string& file,
                                     std::uint32_t budget,
                                     const std::function<void()>& between_passes) {
  dds::SceneDescription view;
  view.source_file = file;
  view.triangle_budget = budget;
  if (scene == nullptr) return view;
  view.name = scene->name;
  view.objects.reserve(scene->objects.size());
  for (std::size_t i = 0; i < scene->objects.size(); ++i) {
    const collision::SceneObject& o = scene->objects[i];
    dds::SceneObjectView v;
    v.id = static_cast<std::int32_t>(i);
    v.name = o.spec.name;
    const Eigen::Vector3d p = o.spec.pose_in_world.translation();
    const Eigen::Quaterniond q(o.spec.pose_in_world.rotation());
    v.position_m = {p.x(), p.y(), p.z()};
    v.orientation_xyzw = {q.x(), q.y(), q.z(), q.w()};
    v.stiffness_n_per_m = o.spec.stiffness_n_per_m;
    v.damping_n_s_per_m = o.spec.damping_n_s_per_m;
    v.friction = 0.0;  // the touch world renders no friction: the proxies slide freely
    v.colour_rgba = display_colour(i);
    const auto& wmin = o.world_bounds_m.min();
    const auto& wmax = o.world_bounds_m.max();
    v.world_min_m = {wmin.x(), wmin.y(), wmin.z()};
    v.world_max_m = {wmax.x(), wmax.y(), wmax.z()};
    DisplayMesh m = display_mesh(o.mesh, budget, between_passes);
    v.vertices_m = std::move(m.vertices_m);
    v.triangles = std::move(m.triangles);
    v.decimated = m.decimated;
    v.touch_triangles = static_cast<std::uint32_t>(o.mesh.triangles.size());
    view.objects.push_back(std::move(v));
  }
  return view;
}

}  // namespace hapticd::daemon
