// The scene in force as hapticd/scene carries it (docs/DDS.md): every object with its pose, its
// material and its mesh at display resolution. Control thread only (allocates).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "hapticd/collision/scene.hpp"
#include "hapticd/daemon/dds/publisher.hpp"

namespace hapticd::daemon {

/// Display triangles per object: a larger touch mesh is decimated to at most this many for
/// hapticd/scene (the demo sculpture, about 100k triangles, goes out whole).
inline constexpr std::uint32_t kSceneTriangleBudget = 150'000;

/// A mesh for display: vertices as float triples, three indices per triangle.
struct DisplayMesh {
  std::vector<float> vertices_m;
  std::vector<std::uint32_t> triangles;
  bool decimated = false;
};

/// `mesh` as it is when it has at most `budget` triangles, else decimated by vertex clustering
/// on a uniform grid (the finest grid whose clustered mesh fits the budget; each cluster's vertex
/// is the mean of its members; collapsed and duplicate triangles dropped). budget >= 1.
/// `between_passes` (may be empty) runs between two clustering passes (about 13 for 2 million
/// triangles, each a pass over the mesh): the daemon feeds its watchdog from it.
DisplayMesh display_mesh(const collision::Mesh& mesh, std::size_t budget,
                         const std::function<void()>& between_passes = {});

/// The display colour of object `index` (a fixed palette, repeated; opaque).
std::array<float, 4> display_colour(std::size_t index) noexcept;

/// What hapticd/scene carries for `scene`, loaded from `file`; `scene` may be null (no scene:
/// no objects). `between_passes` as for display_mesh.
dds::SceneDescription describe_scene(const collision::Scene* scene, const std::string& file,
                                     std::uint32_t budget = kSceneTriangleBudget,
                                     const std::function<void()>& between_passes = {});

}  // namespace hapticd::daemon
