// Scenes as data: objects loaded from mesh files, each with units, scale, pose, stiffness and
// damping, described by an INI file in config/scenes/ (format: config/scenes/README.md).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace hapticd::collision {

/// Thrown by everything that loads or parses a scene or a mesh. The message names the file, the
/// line and the key where there is one ("config/scenes/x.ini:12: key 'scale' = 'big': ...").
class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Length unit of the coordinates in a mesh file.
enum class LengthUnit : std::uint8_t { kMetre, kCentimetre, kMillimetre, kInch };

/// Metres per unit (kMillimetre -> 0.001).
double metres_per_unit(LengthUnit u) noexcept;

/// Limits that a mesh must respect; anything past them is an error, not a truncation. Also how
/// the mesh is imported: assimp in this process, or (importer_path set) in a separate process,
/// hapticd-mesh-import, bounded in time and memory, whose reply is checked again here. assimp
/// 5.2.5 (Debian 12) hangs in its PLY importer on some malformed files and leaks on others (found
/// by fuzz_mesh_loader), so a daemon that loads untrusted meshes must not run it in-process.
struct MeshLimits {
  std::uintmax_t max_file_bytes = 256u << 20;  ///< refuses larger files before parsing them
  std::size_t max_triangles = 2'000'000;       ///< per object, before dropping degenerate ones
  double max_abs_coordinate_m = 100.0;         ///< after units and scale, in the object frame
  /// hapticd-mesh-import to run for each mesh; empty: import in this process (tests, fuzzers,
  /// the helper itself).
  std::filesystem::path importer_path;
  double import_timeout_s = 20.0;  ///< wall clock per mesh; then the importer is killed
  std::uintmax_t import_memory_bytes = std::uintmax_t{4} << 30;  ///< the importer's RLIMIT_AS
  /// Called on the loading thread about every 100 ms while it waits for the importer (the daemon
  /// feeds the systemd watchdog from it and checks for SIGTERM); may be empty. Must not throw.
  /// Returning false abandons the import: the importer is killed and reaped, and the load throws
  /// "mesh import abandoned".
  std::function<bool()> on_wait;
};

/// Valid range of MeshLimits::import_timeout_s and import_memory_bytes.
inline constexpr double kMinImportTimeoutS = 0.1;
inline constexpr double kMaxImportTimeoutS = 3600.0;
inline constexpr std::uintmax_t kMinImportMemoryBytes = std::uintmax_t{64} << 20;

/// File name of the mesh import helper executable.
inline constexpr std::string_view kMeshImporterName = "hapticd-mesh-import";

/// hapticd-mesh-import in the folder of the running executable (/proc/self/exe), where the build
/// and the install put it next to hapticd and hapticd-touch. Empty if /proc/self/exe is unreadable.
std::filesystem::path default_mesh_importer();

/// A triangle mesh in metres in the object's own frame (after units and scale). Every triangle
/// has non-zero area and indices within vertices_m.
struct Mesh {
  std::vector<Eigen::Vector3d> vertices_m;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::size_t dropped_degenerate = 0;  ///< zero-area triangles removed while loading
};

/// One coarser level of detail of an object as its scene file gives it: a mesh file of its own
/// (lod_meshes), or a target the simplifier reaches from the full mesh (lod_triangles: at most
/// this many triangles; lod_error_m: the largest surface deviation allowed, metres).
struct LevelSpec {
  std::filesystem::path mesh_path;   ///< empty: generated from the full mesh
  std::size_t target_triangles = 0;  ///< generated to at most this many triangles (0: by error)
  double target_error_m = 0.0;       ///< generated within this error (0: by triangle count)
};

/// Most levels of detail an object may have besides its full mesh (level 0).
inline constexpr std::size_t kMaxDetailLevels = 8;

/// One object as written in a scene file (no mesh data yet).
struct ObjectSpec {
  std::string name;                 ///< [object.NAME]: letters, digits, '_' and '-'
  std::filesystem::path mesh_path;  ///< resolved relative to the scene file's folder
  LengthUnit units = LengthUnit::kMetre;
  double scale = 1.0;                                               ///< applied after units
  Eigen::Isometry3d pose_in_world = Eigen::Isometry3d::Identity();  ///< object frame in world (m)
  double stiffness_n_per_m = 0.0;  ///< spring of the proxy coupling while touching this object
  double damping_n_s_per_m = 0.0;  ///< damping of the proxy coupling while touching it
  int line = 0;                    ///< line of the [object.NAME] header in the scene file
  int mesh_line = 0;               ///< line of its 'mesh' key
  /// Levels 1..n, each coarser than the one before (level 0 is 'mesh'); empty: one level.
  std::vector<LevelSpec> levels;
  int levels_line = 0;  ///< line of its lod_meshes / lod_triangles / lod_error_m key
};

/// A parsed scene file.
struct SceneSpec {
  std::string name;                 ///< [scene] name, or the file stem
  std::string source;               ///< the file name used in error messages
  std::vector<ObjectSpec> objects;  ///< in file order; object index = position here
};

/// Hard limits of the scene file format.
inline constexpr std::size_t kMaxSceneObjects = 64;
inline constexpr std::size_t kMaxSceneFileBytes = 1u << 20;
inline constexpr double kMaxStiffnessNPerM = 1.0e5;
inline constexpr double kMaxDampingNsPerM = 1.0e3;

/// Parses scene-file text (no file access). `source` names the file in messages, `base_dir` is
/// where relative mesh paths are resolved. Throws SceneError.
SceneSpec parse_scene(std::string_view text, const std::string& source,
                      const std::filesystem::path& base_dir);

/// Loads a mesh through assimp (OBJ, STL, PLY, glTF/GLB), converts it to metres with `units` and
/// `scale`, and checks it against `limits`. Throws SceneError naming the file. With
/// limits.importer_path set, assimp runs in that helper process: a hang is killed after
/// import_timeout_s ("timed out"), a crash is reported with its signal, and the mesh received is
/// checked like an in-process one; no child process outlives the call.
Mesh load_mesh(const std::filesystem::path& path, LengthUnit units, double scale,
               const MeshLimits& limits = {});

/// Simplifies `full` by edge collapse (meshoptimizer's meshopt_simplify) to at most
/// `target_triangles` triangles (0: no count target) and within `target_error_m` of its surface
/// (0: no error bound; as far as the count target needs). The result keeps only the vertices it
/// uses and has no degenerate triangle. Throws SceneError (naming `what`) when nothing is left.
Mesh simplify_mesh(const Mesh& full, std::size_t target_triangles, double target_error_m,
                   const std::string& what);

/// A scene object with its mesh.
struct SceneObject {
  ObjectSpec spec;
  Mesh mesh;                 ///< level 0: the full mesh
  std::vector<Mesh> levels;  ///< levels 1..n (levels[k - 1] is level k), each coarser
  /// Number of levels of detail, the full mesh included.
  [[nodiscard]] std::size_t level_count() const noexcept { return 1 + levels.size(); }
  /// The mesh of level `k` (0: the full mesh); k must be < level_count().
  [[nodiscard]] const Mesh& level(std::size_t k) const noexcept {
    return k == 0 ? mesh : levels[k - 1];
  }
  Eigen::AlignedBox3d local_bounds_m;  ///< of the mesh, object frame
  Eigen::AlignedBox3d world_bounds_m;  ///< of the transformed vertices, world frame
};

/// A loaded scene: every object with its mesh, in file order.
struct Scene {
  std::string name;
  std::string source;
  std::vector<SceneObject> objects;

  /// Index of the object called `name`, or -1.
  [[nodiscard]] int find(std::string_view object_name) const noexcept;
};

/// Reads, parses and loads a scene file and every mesh it names. Throws SceneError.
Scene load_scene(const std::filesystem::path& path, const MeshLimits& limits = {});

/// Builds a scene from meshes already in memory (tests, generated content); checks like load_scene.
Scene make_scene(std::string name, std::vector<SceneObject> objects);

/// Range of SceneView::scale.
inline constexpr double kMinViewScale = 0.1;
inline constexpr double kMaxViewScale = 10.0;

/// What of a loaded scene is in force: a level of detail per object and a uniform scale of the
/// whole scene (world = scale * scene + offset_m). The hand is never scaled: a larger scene makes
/// the fingertip relatively smaller.
struct SceneView {
  std::vector<std::size_t> levels;  ///< per object; empty or short: level 0 for the rest
  double scale = 1.0;               ///< [kMinViewScale, kMaxViewScale]
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();

  /// The world point where scene point `p_m` lies in this view.
  [[nodiscard]] Eigen::Vector3d apply(const Eigen::Vector3d& p_m) const noexcept {
    return scale * p_m + offset_m;
  }
  /// The level in force for object `i`.
  [[nodiscard]] std::size_t level(std::size_t i) const noexcept {
    return i < levels.size() ? levels[i] : 0;
  }
};

/// `from` at scale `scale` about `centre_m` (a world point as `from` shows it, which stays put).
/// Throws SceneError when `scale` is not in [kMinViewScale, kMaxViewScale] or not finite.
SceneView rescaled(const SceneView& from, double scale, const Eigen::Vector3d& centre_m);

/// The map from world points as `from` shows them to where `to` shows them (a uniform scale and
/// a translation): the proxies of a touch world follow it when the view changes.
Eigen::Affine3d view_change(const SceneView& from, const SceneView& to) noexcept;

/// `base` as `view` shows it: each object's level in force as its mesh (no other levels), meshes
/// and positions scaled. Throws SceneError (naming the object and the level) on a level an object
/// does not have, a scale out of range, or an object that ends beyond `max_abs_coordinate_m` of
/// the world origin.
Scene scene_at(const Scene& base, const SceneView& view, double max_abs_coordinate_m = 100.0);

}  // namespace hapticd::collision
