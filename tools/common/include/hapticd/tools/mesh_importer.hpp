// The --mesh-importer option of the tools that load scenes (hapticd-touch, hapticd-explore):
// meshes are imported by hapticd-mesh-import in a bounded process of its own, as in the daemon,
// by default the one next to the running program. Header-only: a tool that includes it links
// hapticd::collision (tools_common itself does not depend on the modules).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "hapticd/collision/scene.hpp"

namespace hapticd::tools {

/// Adds --mesh-importer to `app` (or a subcommand), into `path`, which it first sets to the
/// default: collision::default_mesh_importer(), empty where /proc/self/exe is unreadable.
inline CLI::Option* add_mesh_importer_option(CLI::App& app, std::string& path) {
  path = collision::default_mesh_importer().string();
  return app.add_option(
      "--mesh-importer", path,
      "hapticd-mesh-import to import meshes with (default: next to this program)");
}

/// Makes `limits` import through `path`: true; or, `path` empty (no default was found and none
/// was given), "<tool>: cannot find hapticd-mesh-import; use --mesh-importer" on stderr and false
/// (a usage error: the tool exits 2).
[[nodiscard]] inline bool use_mesh_importer(const char* tool, const std::string& path,
                                            collision::MeshLimits& limits) {
  if (path.empty()) {
    std::fprintf(stderr, "%s: cannot find hapticd-mesh-import; use --mesh-importer\n", tool);
    return false;
  }
  limits.importer_path = path;
  return true;
}

}  // namespace hapticd::tools
