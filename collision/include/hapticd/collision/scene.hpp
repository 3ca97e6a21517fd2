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

/// A scene object with its mesh.
struct SceneObject {
  ObjectSpec spec;
  Mesh mesh;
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

}  // namespace hapticd::collision
