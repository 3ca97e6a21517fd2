// The command-line convention of every hapticd tool: --help exits 0, a usage error exits 2 (CLI11's
// own codes are 105-109), with CLI11's message on stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <optional>
#include <utility>

#include "hapticd/tools/stop_signal.hpp"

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

/// The --domain option of the DDS tools: a DDS domain id, 0 to 232; unset, domain 0.
inline CLI::Option* add_domain_option(CLI::App& app, std::optional<std::uint32_t>& domain) {
  return app
      .add_option("--domain", domain, "DDS domain id (default 0; $CYCLONEDDS_URI is the config)")
      ->check(CLI::Range(0, 232));
}

/// Runs a tool's body after its arguments are parsed: the status it returns, or, when it throws,
/// `failed` (the tool's documented exit status for an error) with "<tool>: <what>" on stderr.
template <class Body>
int run_or_report(const char* tool, Body&& body, int failed = 1) {
  try {
    return body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
    return failed;
  }
}

/// The whole end of the main() of a tool that runs until SIGINT or SIGTERM: parses argv
/// (parse_args: 0 after --help, kExitUsage on a usage error), installs the stop signals
/// (stop_signal.hpp) and runs `body` through run_or_report.
template <class Body>
int parse_and_run_until_stopped(CLI::App& app, int argc, char** argv, const char* tool, Body&& body,
                                int failed = 1) {
  if (const auto rc = parse_args(app, argc, argv)) return *rc;
  install_stop_signals();
  return run_or_report(tool, std::forward<Body>(body), failed);
}

}  // namespace hapticd::tools
