// The command-line convention of every hapticd tool: --help exits 0, a usage error exits 2 (CLI11's
// own codes are 105-109), with CLI11's message on stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>

namespace hapticd::tools {

inline constexpr int kExitUsage = 2;

/// Parses argv into `app`: nullopt to go on, or the status to exit with (0 after --help or
/// --version, kExitUsage on a usage error).
[[nodiscard]] inline std::optional<int> parse_args(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitUsage;
  }
  return std::nullopt;
}

}  // namespace hapticd::tools
