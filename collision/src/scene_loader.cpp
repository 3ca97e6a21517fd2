// Mesh loading through assimp and scene assembly, with every value from the file checked.
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <system_error>

#include "hapticd/collision/scene.hpp"
#include "mesh_import.hpp"

namespace hapticd::collision {
namespace detail {

[[noreturn]] void mesh_fail(const std::filesystem::path& path, std::string_view what) {
  throw SceneError(path.string() + ": " + std::string(what));
}

}  // namespace detail

namespace {

using detail::mesh_fail;

bool supported_extension(std::string ext) {
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".obj" || ext == ".stl" || ext == ".ply" || ext == ".gltf" || ext == ".glb";
}

Eigen::AlignedBox3d bounds_of(const std::vector<Eigen::Vector3d>& v,
                              const Eigen::Isometry3d& pose) {
  Eigen::AlignedBox3d box;
  for (const auto& p : v)
    box.extend(pose * p);
  return box;
}

/// Vertex `i` (of assimp mesh `m`, or of the whole mesh when m < 0) is finite and within the limit.
void check_vertex(const std::filesystem::path& path, const Eigen::Vector3d& v, std::size_t i,
                  long m, const MeshLimits& limits) {
  const bool finite = v.allFinite();
  if (finite && v.cwiseAbs().maxCoeff() <= limits.max_abs_coordinate_m) return;
  std::ostringstream s;
  s << "vertex " << i;
  if (m >= 0) s << " of mesh " << m;
  if (!finite) {
    s << " is not finite";
  } else {
    s << " at " << v.transpose() << " m is beyond " << limits.max_abs_coordinate_m
      << " m (check 'units' and 'scale')";
  }
  mesh_fail(path, s.str());
}

/// Zero-area (or sub-nanometre) triangles carry no normal.
bool degenerate(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2) {
  return !((p1 - p0).cross(p2 - p0).norm() > 1e-18);
}

void check_counts(const std::filesystem::path& path, std::size_t triangles, std::size_t vertices,
                  const MeshLimits& limits) {
  if (triangles > limits.max_triangles) {
    mesh_fail(path, std::to_string(triangles) + " triangles exceed the limit of " +
                        std::to_string(limits.max_triangles));
  }
  if (vertices > 3 * limits.max_triangles + 3) {
    mesh_fail(path, std::to_string(vertices) + " vertices: too many for the triangle limit");
  }
  if (vertices > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    mesh_fail(path, "too many vertices");
  }
}

/// The scene-file key that gave an object's levels of detail.
std::string level_key(const ObjectSpec& o) {
  if (o.levels.empty()) return "";
  if (!o.levels.front().mesh_path.empty()) return "lod_meshes";
  return o.levels.front().target_triangles != 0 ? "lod_triangles" : "lod_error_m";
}

}  // namespace

namespace detail {

void check_mesh(const std::filesystem::path& path, const Mesh& mesh, const MeshLimits& limits) {
  check_counts(path, mesh.triangles.size() + mesh.dropped_degenerate, mesh.vertices_m.size(),
               limits);
  for (std::size_t i = 0; i < mesh.vertices_m.size(); ++i)
    check_vertex(path, mesh.vertices_m[i], i, -1, limits);
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const auto& t = mesh.triangles[f];
    for (auto i : t) {
      if (i >= mesh.vertices_m.size()) {
        mesh_fail(path, "triangle " + std::to_string(f) + " indexes a vertex out of range");
      }
    }
    if (degenerate(mesh.vertices_m[t[0]], mesh.vertices_m[t[1]], mesh.vertices_m[t[2]])) {
      mesh_fail(path, "triangle " + std::to_string(f) + " is degenerate (zero area)");
    }
  }
  if (mesh.triangles.empty()) {
    mesh_fail(path, mesh.dropped_degenerate > 0
                        ? "empty mesh: every triangle is degenerate (zero area)"
                        : "empty mesh: no triangles");
  }
}

Mesh import_in_process(const std::filesystem::path& path, LengthUnit units, double scale,
                       const MeshLimits& limits) {
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  importer.SetPropertyInteger(
      AI_CONFIG_PP_RVC_FLAGS,
      aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS | aiComponent_COLORS |
          aiComponent_TEXCOORDS | aiComponent_BONEWEIGHTS | aiComponent_ANIMATIONS |
          aiComponent_TEXTURES | aiComponent_LIGHTS | aiComponent_CAMERAS | aiComponent_MATERIALS);
  const unsigned flags = aiProcess_ValidateDataStructure | aiProcess_RemoveComponent |
                         aiProcess_Triangulate | aiProcess_SortByPType |
                         aiProcess_PreTransformVertices | aiProcess_JoinIdenticalVertices;
  const aiScene* scene = importer.ReadFile(path.string(), flags);
  if (scene == nullptr) mesh_fail(path, std::string("cannot import: ") + importer.GetErrorString());
  if ((scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0) mesh_fail(path, "incomplete scene");

  std::size_t total_faces = 0;
  std::size_t total_vertices = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if (mesh == nullptr) continue;
    total_faces += mesh->mNumFaces;
    total_vertices += mesh->mNumVertices;
  }
  check_counts(path, total_faces, total_vertices, limits);

  const double k = metres_per_unit(units) * scale;
  Mesh out;
  out.vertices_m.reserve(total_vertices);
  out.triangles.reserve(total_faces);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if (mesh == nullptr || mesh->mVertices == nullptr) continue;
    if ((mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) continue;
    const std::size_t base = out.vertices_m.size();
    for (unsigned i = 0; i < mesh->mNumVertices; ++i) {
      const aiVector3D& a = mesh->mVertices[i];
      const Eigen::Vector3d v(k * static_cast<double>(a.x), k * static_cast<double>(a.y),
                              k * static_cast<double>(a.z));
      check_vertex(path, v, i, m, limits);
      out.vertices_m.push_back(v);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3 || face.mIndices == nullptr) continue;
      std::array<std::uint32_t, 3> tri{};
      for (int c = 0; c < 3; ++c) {
        if (face.mIndices[c] >= mesh->mNumVertices) {
          mesh_fail(path, "face " + std::to_string(f) + " indexes a vertex out of range");
        }
        tri[c] = static_cast<std::uint32_t>(base + face.mIndices[c]);
      }
      if (degenerate(out.vertices_m[tri[0]], out.vertices_m[tri[1]], out.vertices_m[tri[2]])) {
        ++out.dropped_degenerate;  // drop it
        continue;
      }
      out.triangles.push_back(tri);
    }
  }
  check_mesh(path, out, limits);
  return out;
}

}  // namespace detail

Mesh load_mesh(const std::filesystem::path& path, LengthUnit units, double scale,
               const MeshLimits& limits) {
  if (!std::isfinite(scale) || scale <= 0.0) mesh_fail(path, "scale must be finite and > 0");
  if (!supported_extension(path.extension().string())) {
    mesh_fail(path, "unsupported mesh format '" + path.extension().string() +
                        "' (expected .obj, .stl, .ply, .gltf or .glb)");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) mesh_fail(path, "not a readable file");
  const std::uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (ec) mesh_fail(path, "cannot read its size: " + ec.message());
  if (bytes == 0) mesh_fail(path, "empty file");
  if (bytes > limits.max_file_bytes) {
    mesh_fail(path, "file of " + std::to_string(bytes) + " bytes exceeds the limit of " +
                        std::to_string(limits.max_file_bytes));
  }
  return limits.importer_path.empty() ? detail::import_in_process(path, units, scale, limits)
                                      : detail::import_isolated(path, units, scale, limits);
}

int Scene::find(std::string_view object_name) const noexcept {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].spec.name == object_name) return static_cast<int>(i);
  }
  return -1;
}

Scene make_scene(std::string name, std::vector<SceneObject> objects) {
  if (objects.empty()) throw SceneError(name + ": a scene needs at least one object");
  if (objects.size() > kMaxSceneObjects) throw SceneError(name + ": too many objects");
  Scene s;
  s.name = name;
  s.source = name;
  for (auto& o : objects) {
    if (o.mesh.triangles.empty())
      throw SceneError(name + ": object '" + o.spec.name + "' is empty");
    for (const auto& t : o.mesh.triangles) {
      for (auto i : t) {
        if (i >= o.mesh.vertices_m.size()) {
          throw SceneError(name + ": object '" + o.spec.name + "': index out of range");
        }
      }
    }
    for (const auto& v : o.mesh.vertices_m) {
      if (!v.allFinite()) throw SceneError(name + ": object '" + o.spec.name + "': vertex NaN");
    }
    if (!(o.spec.stiffness_n_per_m > 0.0 && o.spec.stiffness_n_per_m <= kMaxStiffnessNPerM) ||
        !(o.spec.damping_n_s_per_m >= 0.0 && o.spec.damping_n_s_per_m <= kMaxDampingNsPerM)) {
      throw SceneError(name + ": object '" + o.spec.name + "': stiffness/damping out of range");
    }
    for (std::size_t k = 0; k < o.levels.size(); ++k) {
      const Mesh& m = o.levels[k];
      bool ok = !m.triangles.empty();
      for (const auto& t : m.triangles) {
        for (auto i : t)
          ok = ok && i < m.vertices_m.size();
      }
      for (const auto& v : m.vertices_m)
        ok = ok && v.allFinite();
      if (!ok) {
        throw SceneError(name + ": object '" + o.spec.name + "': level " + std::to_string(k + 1) +
                         " is empty, has an index out of range or a vertex NaN");
      }
    }
    if (o.levels.size() > kMaxDetailLevels) {
      throw SceneError(name + ": object '" + o.spec.name + "': more than " +
                       std::to_string(kMaxDetailLevels) + " levels of detail");
    }
    o.local_bounds_m = bounds_of(o.mesh.vertices_m, Eigen::Isometry3d::Identity());
    o.world_bounds_m = bounds_of(o.mesh.vertices_m, o.spec.pose_in_world);
    s.objects.push_back(std::move(o));
  }
  return s;
}

Scene load_scene(const std::filesystem::path& path, const MeshLimits& limits) {
  const std::string source = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw SceneError(source + ": cannot open scene file");
  }
  const std::uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (ec || bytes > kMaxSceneFileBytes) {
    throw SceneError(source + ": scene file missing or larger than 1 MiB");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(source + ": cannot open scene file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  SceneSpec spec = parse_scene(text, source, path.parent_path());

  std::vector<SceneObject> objects;
  objects.reserve(spec.objects.size());
  for (auto& o : spec.objects) {
    SceneObject so;
    try {
      so.mesh = load_mesh(o.mesh_path, o.units, o.scale, limits);
    } catch (const SceneError& e) {
      throw SceneError(source + ":" + std::to_string(o.mesh_line) + ": key 'mesh' of [object." +
                       o.name + "]: " + e.what());
    }
    const std::string levels_where = source + ":" + std::to_string(o.levels_line) + ": key '" +
                                     level_key(o) + "' of [object." + o.name + "], level ";
    for (std::size_t k = 0; k < o.levels.size(); ++k) {
      const LevelSpec& level = o.levels[k];
      const std::string where = levels_where + std::to_string(k + 1) + ": ";
      try {
        so.levels.push_back(
            level.mesh_path.empty()
                ? simplify_mesh(so.mesh, level.target_triangles, level.target_error_m, o.name)
                : load_mesh(level.mesh_path, o.units, o.scale, limits));
      } catch (const SceneError& e) {
        throw SceneError(where + e.what());
      }
    }
    so.spec = std::move(o);
    const auto world = bounds_of(so.mesh.vertices_m, so.spec.pose_in_world);
    if (world.min().cwiseAbs().maxCoeff() > limits.max_abs_coordinate_m ||
        world.max().cwiseAbs().maxCoeff() > limits.max_abs_coordinate_m) {
      throw SceneError(source + ":" + std::to_string(so.spec.line) + ": [object." + so.spec.name +
                       "] lies beyond " + std::to_string(limits.max_abs_coordinate_m) +
                       " m of the world origin");
    }
    objects.push_back(std::move(so));
  }
  Scene scene = make_scene(spec.name, std::move(objects));
  scene.source = source;
  return scene;
}

}  // namespace hapticd::collision
