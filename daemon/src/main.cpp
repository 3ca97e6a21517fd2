// hapticd: the haptic runtime daemon. See config/hapticd.ini and docs/ARCHITECTURE.md.
#include <CLI/CLI.hpp>
#include <exception>
#include <stdexcept>
#include <string>

#include "dds_bridge.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/daemon/daemon.hpp"
#include "log.hpp"
#include "modules.hpp"

namespace {

int run_main(int argc, char** argv) {
  using hapticd::daemon::LogLevel;
  CLI::App app{"hapticd: real-time haptic runtime daemon (CyberGlove, CyberGrasp, CyberForce)"};
  hapticd::daemon::RunOptions opts;
  bool check_only = false;
  app.add_option("-c,--config", opts.config_path, "configuration file (INI)")->required();
  app.add_option("--set", opts.overrides,
                 "override a setting: section.key=value (repeatable, also on reload)");
  app.add_option("--status-file", opts.status_file,
                 "write a key=value status line there every diagnostics period");
  app.add_flag("--check", check_only, "load and validate the configuration, then exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help: 0; a usage error: 2, as in every hapticd tool
  }
  if (check_only) {
    try {
      const auto cfg = hapticd::daemon::load_config(opts.config_path, opts.overrides);
      hapticd::daemon::check_modules(cfg);  // the start's own device-kind and profile checks
      // The start's network rule: security off on an interface beyond loopback is refused.
      if (const auto refusal = hapticd::daemon::insecure_network_refusal(cfg.dds);
          !refusal.empty()) {
        throw std::runtime_error(cfg.source + ": " + refusal);
      }
      hapticd::daemon::log_line(LogLevel::kInfo, "%s: configuration valid", cfg.source.c_str());
      return 0;
    } catch (const std::exception& e) {
      hapticd::daemon::log_line(LogLevel::kError, "%s", e.what());
      return 1;
    }
  }
  return hapticd::daemon::run(opts);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run_main(argc, argv);
  } catch (const std::exception& e) {  // run() reports its own errors; this is set-up failing
    hapticd::daemon::log_line(hapticd::daemon::LogLevel::kError, "%s", e.what());
  } catch (...) {
    hapticd::daemon::log_line(hapticd::daemon::LogLevel::kError, "unknown exception at start");
  }
  return 1;
}
