// libFuzzer target: mesh files as a scene names them (assimp's importers behind load_mesh's own
// checks). The first input byte picks the format (OBJ, STL, glTF, GLB), the rest is the file.
// Not PLY: assimp 5.2.5's PLY importer hangs on some inputs (this target found it); mutation then
// only finds that hang again, in a library we cannot fix. The daemon imports every mesh in the
// bounded helper hapticd-mesh-import, whose handling of a hang, a crash or a lying reply is
// tested on the hanging file itself (tests/collision, MeshImport).
// Each input either loads into a mesh that keeps load_mesh's promises (finite vertices within the
// coordinate limit, triangles of non-zero area indexing existing vertices) or throws SceneError;
// no crash, no other exception, no hang.
#include <unistd.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "hapticd/collision/scene.hpp"

namespace {

// load_mesh reads a file (assimp picks the importer by extension): one scratch file per
// extension, removed at exit.
struct Scratch {
  static constexpr std::array<const char*, 4> kExt = {".obj", ".stl", ".gltf", ".glb"};
  std::array<std::string, kExt.size()> paths;
  Scratch() {
    for (std::size_t i = 0; i < kExt.size(); ++i)
      paths[i] = "/tmp/hapticd_fuzz_mesh_" + std::to_string(::getpid()) + kExt[i];
  }
  ~Scratch() {
    for (const auto& p : paths)
      ::unlink(p.c_str());
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const Scratch scratch;
  const std::string& path = scratch.paths[data[0] % Scratch::kExt.size()];
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  hapticd::collision::MeshLimits limits;
  limits.max_file_bytes = 1u << 20;
  limits.max_triangles = 100'000;
  try {
    const auto mesh = hapticd::collision::load_mesh(
        path, hapticd::collision::LengthUnit::kMillimetre, 1.0, limits);
    if (mesh.triangles.empty() || mesh.triangles.size() > limits.max_triangles) std::abort();
    for (const auto& v : mesh.vertices_m)
      if (!v.allFinite() || v.cwiseAbs().maxCoeff() > limits.max_abs_coordinate_m) std::abort();
    for (const auto& t : mesh.triangles) {
      for (const auto i : t)
        if (i >= mesh.vertices_m.size()) std::abort();
      const auto& p0 = mesh.vertices_m[t[0]];
      if (!((mesh.vertices_m[t[1]] - p0).cross(mesh.vertices_m[t[2]] - p0).norm() > 0.0))
        std::abort();
    }
  } catch (const hapticd::collision::SceneError&) {
  }
  return 0;
}
