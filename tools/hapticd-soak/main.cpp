// hapticd-soak: the daemon under load and faults for a given time; see soak.hpp.
//   hapticd-soak --duration 60s [--seed N] [--json] [--hapticd PATH] [--config-dir DIR]
//                [--hands 2 [--fault-zeroes own|both]]
// Exit status: 0 when every check passed, 1 when one failed, 2 on a usage or set-up error.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>

#include "hapticd/common/text.hpp"
#include "hapticd/tools/cli.hpp"
#include "soak.hpp"

namespace {

/// "90", "90s", "15m", "1h" -> seconds; throws on anything else.
double parse_duration(const std::string& s) {
  const std::size_t used = std::min(s.find_first_not_of("0123456789.+-"), s.size());
  const auto number = hapticd::common::parse_double(s.substr(0, used));
  if (!number) throw std::invalid_argument("not a number");
  const double v = *number;
  const std::string unit = s.substr(used);
  double k = 1.0;
  if (unit.empty() || unit == "s") {
    k = 1.0;
  } else if (unit == "m" || unit == "min") {
    k = 60.0;
  } else if (unit == "h") {
    k = 3600.0;
  } else {
    throw std::invalid_argument("unknown unit '" + unit + "'");
  }
  if (!(v > 0.0) || v * k > 7 * 24 * 3600.0) throw std::invalid_argument("out of range");
  return v * k;
}

std::string self_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "hapticd-soak: runs hapticd on simulated devices under injected faults and checks it"};
  hapticd::soak::SoakOptions opt;
  opt.hapticd_path = self_dir() + "/hapticd";
  opt.config_dir = HAPTICD_DEFAULT_CONFIG_DIR;
  std::string duration = "60s";
  bool json = false;
  std::string json_file;
  double recovery_ms = opt.recovery_goal_s * 1e3;
  double stale_ms = opt.stale_to_zero_goal_s * 1e3;
  double stop_ms = opt.stop_goal_s * 1e3;
  double slack_ms = opt.fault_bound_slack_s * 1e3;
  app.add_option("--duration", duration, "how long: 90, 90s, 15m, 1h (default 60s)");
  app.add_option("--seed", opt.seed, "fault schedule, glove model and motion seed (default 1)");
  app.add_flag("--json", json, "print the report as one JSON object instead of text");
  app.add_option("--json-file", json_file, "also write the JSON report to this file");
  app.add_option("--hapticd", opt.hapticd_path, "the daemon executable (default: next to this)");
  app.add_option("--config-dir", opt.config_dir, "the config/ folder (hapticd-sim.ini, profiles)");
  app.add_option("--work-dir", opt.work_dir, "keep the run's files there (default: temporary)");
  app.add_flag("--keep", opt.keep_work_dir, "keep the temporary work folder");
  app.add_option(
         "--domain", opt.domain_id,
         "DDS domain id (default: the first of 220..229, from the pid, with no hapticd on it)")
      ->check(CLI::Range(1, 230));
  app.add_option("--fault-gap", opt.fault_gap_s, "mean quiet time between faults, s (default 2)")
      ->check(CLI::Range(0.1, 600.0));
  app.add_option("--recovery-goal-ms", recovery_ms, "fault to recovered state bound (1000)");
  app.add_option("--stale-goal-ms", stale_ms, "stale input to zero force bound (10)");
  app.add_option("--stop-goal-ms", stop_ms, "SIGTERM to daemon exit bound (1000)");
  app.add_option("--max-rss-growth-mib", opt.max_rss_growth_mib, "resident memory growth bound");
  app.add_option("--max-gap-fraction", opt.max_gap_fraction,
                 "hand_state samples lost before the soak's reader, bound (0.05)");
  app.add_option("--fault-bound-slack-ms", slack_ms,
                 "added to each fault's last-good-input-to-zero-force bound when judging it, for a "
                 "sanitizer build whose timing is not the product's (default 0)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--hang-s", opt.hang_s,
                 "a hand_state silence longer than this is a hang (default 1)")
      ->check(CLI::Range(0.1, 60.0));
  app.add_option("--force-via", opt.force_via,
                 "sim: the force devices in the daemon's process (the sim plug-in); udp: behind "
                 "one hapticd-force-bridge each on loopback (the udp plug-in), faults through the "
                 "bridges; udp-netns: the same with the bridges in a network namespace of the "
                 "soak's own, joined by a veth to the daemon's (needs CAP_NET_ADMIN; exit 77 "
                 "where none can be made) (default sim)")
      ->check(CLI::IsMember({"sim", "udp", "udp-netns"}));
  app.add_option(
         "--udp-watchdog-periods", opt.udp_watchdog_periods,
         "--force-via udp, udp-netns: watchdog_periods of the plug-in and the bridges (default 10)")
      ->check(CLI::Range(1u, 1000u));
  app.add_option(
      "--bridge", opt.bridge_path,
      "hapticd-force-bridge for --force-via udp, udp-netns (default: next to the daemon)");
  app.add_option("--kinds", opt.kinds,
                 "inject only these fault kinds (comma-separated; default: every kind)")
      ->delimiter(',');
  app.add_option("--hands", opt.hands,
                 "1: config/hapticd-sim.ini, one glove; 2: config/hapticd-sim-2hands.ini, a right "
                 "and a left glove, each fault into one hand (from the seed) and the other hand "
                 "checked unaffected (default 1)")
      ->check(CLI::Range(1, 2));
  app.add_option("--fault-zeroes", opt.fault_zeroes,
                 "--hands 2: the daemon's force.fault_zeroes: own (one hand's fault leaves the "
                 "other's forces on, what the soak checks) or both (the other hand's forces drop "
                 "with every fault, so the soak fails: the check's own test) (default own)")
      ->check(CLI::IsMember({"own", "both"}));
  app.add_flag("-v,--verbose", opt.verbose, "print each fault as it is injected (stderr)");
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  try {
    opt.duration_s = parse_duration(duration);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-soak: --duration '%s': %s\n", duration.c_str(), e.what());
    return 2;
  }
  opt.recovery_goal_s = recovery_ms * 1e-3;
  opt.stale_to_zero_goal_s = stale_ms * 1e-3;
  opt.stop_goal_s = stop_ms * 1e-3;
  opt.fault_bound_slack_s = slack_ms * 1e-3;
  if (opt.hands != 2 && app.count("--fault-zeroes") > 0) {
    std::fprintf(stderr, "hapticd-soak: --fault-zeroes: only with --hands 2\n");
    return 2;
  }
  if (opt.duration_s < 15.0) {
    std::fprintf(stderr, "hapticd-soak: --duration: at least 15 s\n");
    return 2;
  }
  try {
    const auto report = hapticd::soak::run_soak(opt);
    const std::string js = hapticd::soak::format_json(report);
    if (!json_file.empty()) {
      std::FILE* f = std::fopen(json_file.c_str(), "w");
      if (f == nullptr) {
        std::fprintf(stderr, "hapticd-soak: %s: cannot write\n", json_file.c_str());
      } else {
        std::fputs(js.c_str(), f);
        std::fclose(f);
      }
    }
    std::cout << (json ? js : hapticd::soak::format_text(report)) << std::flush;
    return report.ok() ? 0 : 1;
  } catch (const hapticd::soak::Unavailable& e) {
    std::fprintf(stderr, "hapticd-soak: cannot run here: %s\n", e.what());
    return hapticd::soak::kExitUnavailable;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-soak: %s\n", e.what());
    return 2;
  }
}
