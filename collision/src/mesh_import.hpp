// Private to collision: the two ways load_mesh imports a mesh (assimp in this process, or
// hapticd-mesh-import in a child process), the checks both share, and the helper's reply format.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "hapticd/collision/scene.hpp"
#include "hapticd/common/names.hpp"

namespace hapticd::collision::detail {

[[noreturn]] void mesh_fail(const std::filesystem::path& path, std::string_view what);

/// The checks every mesh passes whichever way it was imported: counts within `limits`, every
/// vertex finite and within max_abs_coordinate_m, every triangle's indices in range and its area
/// non-zero, at least one triangle. Throws SceneError naming `path`.
void check_mesh(const std::filesystem::path& path, const Mesh& mesh, const MeshLimits& limits);

/// assimp in this process, then check_mesh. The file checks (extension, size) are done already.
Mesh import_in_process(const std::filesystem::path& path, LengthUnit units, double scale,
                       const MeshLimits& limits);

/// limits.importer_path in a child process (bounded by import_timeout_s and import_memory_bytes),
/// its reply decoded, then check_mesh. Always reaps the child before returning or throwing.
Mesh import_isolated(const std::filesystem::path& path, LengthUnit units, double scale,
                     const MeshLimits& limits);

/// Scene-file names of the units ("m", "cm", "mm", "in") and back: the scene parser reads them,
/// the helper's command line carries them.
inline constexpr std::array<std::string_view, 4> kUnitNames = {"m", "cm", "mm", "in"};
static_assert(kUnitNames.size() == static_cast<std::size_t>(LengthUnit::kInch) + 1);
constexpr std::string_view units_name(LengthUnit u) noexcept {
  return common::name_at(kUnitNames, u, "m");
}
constexpr std::optional<LengthUnit> units_from_name(std::string_view name) noexcept {
  return common::from_name_at<LengthUnit>(kUnitNames, name);
}

// ---- hapticd-mesh-import's reply on stdout (native byte order: parent and child are one host)
// ---- 40-byte header: magic "hdmesh\0\0", u32 version, u32 zero, u64 vertex count, u64 triangle
// count, u64 dropped_degenerate; then vertices as 3 doubles (metres) each, then triangles as 3
// u32 each. Nothing after.
inline constexpr std::string_view kReplyMagic{"hdmesh\0\0", 8};
inline constexpr std::uint32_t kReplyVersion = 1;
inline constexpr std::size_t kReplyHeaderBytes = 40;

std::string encode_reply(const Mesh& mesh);
/// The largest reply a mesh within `limits` can need.
std::uintmax_t max_reply_bytes(const MeshLimits& limits) noexcept;
/// Decodes a reply; throws SceneError "<path>: mesh importer sent a malformed reply (...)". Does
/// not run check_mesh.
Mesh decode_reply(const std::filesystem::path& path, std::string_view bytes,
                  const MeshLimits& limits);

}  // namespace hapticd::collision::detail
