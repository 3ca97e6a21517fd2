// hapticd-glove-probe: connect to a CyberGlove, say what it is, then print its records.
//
//   hapticd-glove-probe --device serial:/dev/ttyUSB0 | usb:0403:6001 | tcp:49500 | sim
//                       [--profile config/devices/X.ini] [--rate HZ] [--count N [--json]]
//                       [--capture DIR]  (the bytes both ways, timestamped, and the identity:
//                                         glove_capture.hpp, docs/DRIVERS.md "Glove captures")
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "glove_capture.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/utc.hpp"

using namespace hapticd;

int main(int argc, char** argv) {
  CLI::App app{"Probe a CyberGlove: sensor count, hand, version, rate, then its records"};
  std::string device, profile_path;
  double rate_hz = 0.0, timeout_s = 10.0;
  long count = 0;
  bool json = false;
  app.add_option("--device", device,
                 "serial:/dev/ttyUSB0, usb:0403:6001, tcp:49500, tcp:ADDR:PORT or sim")
      ->required();
  app.add_option("--profile", profile_path, "glove profile (config/devices/*.ini)");
  app.add_option("--rate", rate_hz, "record rate to configure (Hz)")
      ->check(CLI::Range(1.0, 1000.0));
  app.add_option("--count", count, "stop after N records (0: run until interrupted)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--json", json, "with --count: print one JSON summary line instead of records");
  int stall_periods = 0;
  app.add_option("--stall-periods", stall_periods,
                 "record periods without a record = stall (default: profile, 5)")
      ->check(CLI::Range(2, 1000));
  std::string capture_dir;
  app.add_option("--capture", capture_dir,
                 "record the glove's bytes, the commands sent and its identity into DIR (a new "
                 "or empty directory; give --count)");
  app.add_option("--timeout", timeout_s, "give up after this many seconds without N records");
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  if (!capture_dir.empty() && count == 0) {
    std::fprintf(stderr, "hapticd-glove-probe: --capture needs --count N\n");
    return 2;
  }
  if (json && count == 0) {
    std::fprintf(stderr, "hapticd-glove-probe: --json needs --count N\n");
    return 2;
  }
  try {
    drivers::GloveSessionConfig cfg;
    if (!profile_path.empty())
      cfg = drivers::session_config_from(drivers::load_glove_profile(profile_path));
    if (rate_hz > 0.0) cfg.rate_hz = rate_hz;
    if (stall_periods > 0) cfg.stall_periods = stall_periods;

    std::optional<sim::SimGloveServer> simulated;
    std::unique_ptr<drivers::Transport> link;
    if (device == "sim") {  // an in-process simulated glove on a pty: exercises the serial driver
      simulated.emplace(sim::GloveSimConfig{}, std::make_shared<sim::RandomMotion>(1));
      const auto link_path = (std::filesystem::temp_directory_path() /
                              ("hapticd-glove-probe-sim-" + std::to_string(::getpid())))
                                 .string();
      simulated->serve_pty(link_path);
      link = drivers::make_serial_transport(link_path);
    } else {
      link = drivers::make_transport(device, 5'000'000'000);
    }
    const std::string described = link->describe();
    struct FileCloser {
      void operator()(std::FILE* f) const { std::fclose(f); }
    };
    std::unique_ptr<std::FILE, FileCloser> io_log;
    std::unique_ptr<std::FILE, FileCloser> records_out;
    if (!capture_dir.empty()) {
      namespace fs = std::filesystem;
      fs::create_directories(capture_dir);
      if (!fs::is_empty(capture_dir)) {
        throw std::runtime_error("--capture " + capture_dir +
                                 ": not empty (a capture is never "
                                 "overwritten)");
      }
      io_log.reset(std::fopen((capture_dir + "/io.log").c_str(), "w"));
      records_out.reset(std::fopen((capture_dir + "/records.txt").c_str(), "w"));
      if (!io_log || !records_out) {
        throw std::runtime_error("--capture " + capture_dir + ": cannot write its files");
      }
      link = glove_capture::make_recording_transport(std::move(link), io_log.get());
    }
    drivers::GloveSession session(std::move(link), cfg);
    FILE* info_out = json ? stderr : stdout;

    drivers::GloveSample s;
    const auto deadline = drivers::monotonic_ns() + static_cast<std::uint64_t>(timeout_s * 1e9);
    std::uint64_t first_t = 0, last_t = 0;
    long got = 0;
    bool printed_info = false;
    while (count == 0 || got < count) {
      if (drivers::monotonic_ns() > deadline && (count != 0 || !printed_info)) break;
      const auto st = session.read(s, 200'000'000);
      if (st == drivers::Status::kProtocolError) {
        std::fprintf(stderr, "hapticd-glove-probe: %s\n", session.last_error().c_str());
      }
      if (st != drivers::Status::kOk) continue;
      if (!printed_info) {
        const auto info = session.info();
        std::fprintf(info_out,
                     "device: %s\nsensors: %d\nhand: %s\nversion: %s\ninfo: %s\nrate: %.1f Hz "
                     "(configured)\n",
                     described.c_str(), info.sensor_count,
                     info.right_hand == 1  ? "right"
                     : info.right_hand < 0 ? "unknown"
                                           : "left",
                     info.version.data(), info.info.data(), info.configured_rate_hz);
        std::fflush(info_out);
        printed_info = true;
        first_t = s.host_time_ns;
      }
      last_t = s.host_time_ns;
      ++got;
      if (records_out) {
        std::fprintf(records_out.get(), "%d", s.sensor_count);
        for (int i = 0; i < s.sensor_count; ++i)
          std::fprintf(records_out.get(), " %u", s.raw[static_cast<std::size_t>(i)]);
        std::fprintf(records_out.get(), "\n");
      }
      if (!json) {
        std::printf("%llu %llu", static_cast<unsigned long long>(s.seq),
                    static_cast<unsigned long long>(s.host_time_ns));
        for (int i = 0; i < s.sensor_count; ++i)
          std::printf(" %u", s.raw[static_cast<std::size_t>(i)]);
        if (s.has_status) std::printf(" status=%u", s.status);
        std::printf("\n");
        std::fflush(stdout);
      }
    }
    const auto c = session.counters();
    const double rate = got > 1 && last_t > first_t ? static_cast<double>(got - 1) * 1e9 /
                                                          static_cast<double>(last_t - first_t)
                                                    : 0.0;
    session.stop();
    if (!capture_dir.empty()) {
      const auto info = session.info();
      const nlohmann::ordered_json id{
          {"source", device == "sim" ? "simulator (hapticd-glove-probe --device sim)" : "glove"},
          {"device", described},
          {"sensors", info.sensor_count},
          {"hand", info.right_hand == 1  ? "right"
                   : info.right_hand < 0 ? "unknown"
                                         : "left"},
          {"version", std::string(info.version.data())},
          {"info", std::string(info.info.data())},
          {"configured_rate_hz", info.configured_rate_hz},
          {"profile", profile_path},
          {"records", got},
          {"created_utc", hapticd::tools::utc_now()}};
      std::ofstream(capture_dir + "/identity.json") << id.dump(1) << "\n";
      std::fprintf(stderr, "hapticd-glove-probe: captured %ld records into %s\n", got,
                   capture_dir.c_str());
    }
    if (json) {
      const nlohmann::ordered_json out{{"records", got},
                                       {"dropped_frames", c.dropped_frames},
                                       {"resyncs", c.resyncs},
                                       {"reconnects", c.reconnects},
                                       {"rate_hz", std::round(rate * 100.0) / 100.0}};
      std::printf("%s\n", out.dump(-1, ' ').c_str());
    }
    if (count != 0 && got < count) {
      std::fprintf(stderr, "hapticd-glove-probe: %ld of %ld records within %.1f s (%s)\n", got,
                   count, timeout_s, session.last_error().c_str());
      return 1;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-glove-probe: %s\n", e.what());
    return 2;
  }
  return 0;
}
