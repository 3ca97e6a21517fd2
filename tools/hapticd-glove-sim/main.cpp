// hapticd-glove-sim: a simulated CyberGlove speaking the real protocol on a pty or over TCP.
//
//   hapticd-glove-sim [--pty [--link PATH] | --tcp PORT] [--sensors 18|22] [--left] [--cg3]
//                     [--motion random|still|poses:FILE|script:FILE|csv:FILE|raw:FILE.csv|bag:DIR]
//                     [--seed N]
//                     [--duration S] [--write-calibration FILE]
// --write-calibration writes the calibration that exactly inverts this glove's hidden sensor
// model (the simulator's ground truth for --seed/--sensors/--cg3) before serving, so the daemon
// runs calibrated on it (tools/run-sim uses it). raw:FILE.csv serves recorded raw counts exactly
// (no sensor model, no noise; docs/DRIVERS.md), at the file's times or the glove's rate; bag:DIR
// the /hapticd/glove_raw records of a bag hapticd-record wrote, at the times the daemon got them.
// Pty mode prints the pty path on its first line. Faults are typed on stdin, one per line:
//   garbage N | drop N | stall MS | unplug | replug | quit
#include <poll.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <sstream>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/bag/glove_raw.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/tools/cli.hpp"

namespace {

volatile std::sig_atomic_t g_quit = 0;
void on_signal(int) {
  g_quit = 1;
}

std::shared_ptr<const hapticd::sim::MotionSource> make_motion(const std::string& spec,
                                                              std::uint64_t seed) {
  using namespace hapticd::sim;
  if (spec == "random") return std::make_shared<RandomMotion>(seed);
  if (spec == "still") return std::make_shared<ConstantMotion>(hapticd::hand::SensorAngles{});
  if (spec.starts_with("poses:")) {
    return std::make_shared<KeyframeMotion>(load_pose_keyframes(spec.substr(6), 0.8, 3.0), true);
  }
  if (spec.starts_with("script:")) {
    return std::make_shared<KeyframeMotion>(load_motion_script(spec.substr(7)), true);
  }
  if (spec.starts_with("csv:"))
    return std::make_shared<CsvReplayMotion>(CsvReplayMotion::load(spec.substr(4)));
  throw std::invalid_argument(
      "--motion '" + spec +
      "': expected random, still, poses:FILE, script:FILE, csv:FILE, raw:FILE.csv or bag:DIR");
}

/// The raw records of a bag's /hapticd/glove_raw topic, at the times the daemon received them
/// (a record read in the same burst as the one before, at the same time, 1 us after it).
hapticd::sim::RawRecording bag_recording(const std::string& dir, int sensor_count, int bits) {
  const auto msgs = hapticd::daemon::bag::read_glove_raw(dir);
  if (msgs.empty()) throw std::runtime_error(dir + ": /hapticd/glove_raw has no messages");
  hapticd::sim::RawRecording r;
  r.sensor_count = sensor_count;
  r.bits = bits;
  for (const auto& m : msgs) {
    if (m.sensor_count != sensor_count) {
      throw std::runtime_error(dir + ": glove_raw seq " + std::to_string(m.seq) + ": " +
                               std::to_string(m.sensor_count) + " sensors, the glove " +
                               std::to_string(sensor_count) + " (--sensors)");
    }
    double t = static_cast<double>(m.sample_time_ns - msgs.front().sample_time_ns) * 1e-9;
    if (!r.times_s.empty() && !(t > r.times_s.back())) t = r.times_s.back() + 1e-6;
    r.times_s.push_back(t);
    hapticd::hand::RawCounts c{};
    std::copy(m.raw.begin(), m.raw.begin() + sensor_count, c.begin());
    r.records.push_back(c);
  }
  r.validate(dir + " (/hapticd/glove_raw)");
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Simulated CyberGlove: serves the binary protocol on a pty or as a TCP client"};
  bool pty = false, left = false, cg3 = false, keep_time = false;
  std::string link, motion = "random", host = "127.0.0.1", write_calibration;
  int realtime_priority = 0;
  int tcp_port = 0, sensors = 22;
  std::uint64_t seed = 1;
  double duration_s = 0.0;
  app.add_flag("--pty", pty, "serve on a new pty (default); its path is printed on the first line");
  app.add_option("--link", link, "keep a symlink to the current pty here (survives replug)");
  app.add_option("--tcp", tcp_port, "connect to HOST:PORT as a WiFi CyberGlove III")
      ->check(CLI::Range(1, 65535));
  app.add_option("--host", host, "host to connect to in --tcp mode (default 127.0.0.1)");
  app.add_option("--sensors", sensors, "18 or 22")->check(CLI::IsMember({18, 22}));
  app.add_flag("--left", left, "a left-hand glove");
  app.add_flag("--cg3", cg3, "a CyberGlove III (also accepts the 16-bit streaming commands)");
  app.add_option("--motion", motion,
                 "random | still | poses:FILE | script:FILE | csv:FILE | raw:FILE.csv (recorded "
                 "raw counts served exactly) | bag:DIR (a bag's glove_raw records)");
  app.add_flag("--keep-time", keep_time,
               "raw:/bag: motion: a host's reconnect does not shift the recording's time (the "
               "records due while it was away are not served), so the replay stays in step with a "
               "wrist the sim force plug-in replays by the clock (motion=bag:DIR)");
  app.add_option("--seed", seed, "seed of the sensor model, noise and motion");
  app.add_option("--duration", duration_s, "exit after this many seconds (0: until quit/SIGTERM)");
  app.add_option("--realtime-priority", realtime_priority,
                 "SCHED_FIFO priority of the streaming thread (0: normal; best effort), so the "
                 "simulated glove keeps its rate on a busy machine like a real one")
      ->check(CLI::Range(0, 99));
  app.add_option("--write-calibration", write_calibration,
                 "write the calibration that inverts this glove's sensor model to FILE");
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  try {
    hapticd::sim::GloveSimConfig cfg;
    cfg.sensor_count = sensors;
    cfg.right_hand = !left;
    cfg.cg3 = cg3;
    cfg.seed = seed;
    cfg.realtime_priority = realtime_priority;
    cfg.raw_keep_time = keep_time;
    std::unique_ptr<hapticd::sim::SimGloveServer> server_ptr;
    if (motion.starts_with("raw:")) {
      server_ptr = std::make_unique<hapticd::sim::SimGloveServer>(
          cfg,
          std::make_shared<const hapticd::sim::RawRecording>(hapticd::sim::RawRecording::load_csv(
              motion.substr(4), cfg.sensor_count, cfg.cg3 ? 12 : 8)));
    } else if (motion.starts_with("bag:")) {
      server_ptr = std::make_unique<hapticd::sim::SimGloveServer>(
          cfg, std::make_shared<const hapticd::sim::RawRecording>(
                   bag_recording(motion.substr(4), cfg.sensor_count, cfg.cg3 ? 12 : 8)));
    } else {
      server_ptr = std::make_unique<hapticd::sim::SimGloveServer>(cfg, make_motion(motion, seed));
    }
    auto& server = *server_ptr;
    if (!write_calibration.empty()) {
      // The same hidden model the simulator draws from its configuration (glove_protocol_sim.cpp).
      const auto model = hapticd::sim::GloveSensorModel::random_glove(cfg.seed, cfg.sensor_count,
                                                                      cfg.cg3 ? 12 : 8);
      hapticd::calib::save_calibration(write_calibration,
                                       hapticd::sim::truth_calibration(model, 1.0, cfg.right_hand));
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    if (tcp_port != 0) {
      server.serve_tcp_client(host, static_cast<std::uint16_t>(tcp_port));
      std::printf("tcp %s:%d\n", host.c_str(), tcp_port);
    } else {
      server.serve_pty(link);
      std::printf("%s\n", link.empty() ? server.pty_path().c_str() : link.c_str());
    }
    std::fflush(stdout);
    const auto end = duration_s > 0 ? hapticd::drivers::monotonic_ns() +
                                          static_cast<std::uint64_t>(duration_s * 1e9)
                                    : 0;
    bool stdin_open = true;
    std::string pending;  // stdin bytes not yet split into lines
    std::string line;
    while (g_quit == 0 && (end == 0 || hapticd::drivers::monotonic_ns() < end)) {
      const auto nl = pending.find('\n');
      if (nl == std::string::npos) {
        pollfd pfd{0, POLLIN, 0};
        if (!stdin_open || ::poll(&pfd, 1, 50) <= 0) {
          if (!stdin_open) ::usleep(50'000);
          continue;
        }
        char buf[256];
        const ssize_t n = ::read(0, buf, sizeof buf);
        if (n <= 0) {
          stdin_open = false;  // no more commands; keep serving
        } else {
          pending.append(buf, static_cast<std::size_t>(n));
        }
        continue;
      }
      line = pending.substr(0, nl);
      pending.erase(0, nl + 1);
      std::istringstream ss(line);
      std::string cmd;
      long n = 0;
      ss >> cmd >> n;
      if (cmd == "garbage") {
        server.inject_garbage(static_cast<std::size_t>(std::max(0L, n)));
      } else if (cmd == "drop") {
        server.drop_bytes(static_cast<std::size_t>(std::max(0L, n)));
      } else if (cmd == "stall") {
        server.stall_for(static_cast<std::uint64_t>(std::max(0L, n)) * 1'000'000);
      } else if (cmd == "unplug") {
        server.unplug();
      } else if (cmd == "replug") {
        server.replug();
        if (tcp_port == 0 && link.empty()) std::printf("%s\n", server.pty_path().c_str());
      } else if (cmd == "quit") {
        break;
      } else if (!cmd.empty()) {
        std::fprintf(stderr,
                     "unknown command '%s' (garbage N, drop N, stall MS, unplug, replug, quit)\n",
                     cmd.c_str());
      }
      std::fflush(stdout);
    }
    server.stop();
    std::fprintf(stderr, "hapticd-glove-sim: %llu records sent\n",
                 static_cast<unsigned long long>(server.records_sent()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-glove-sim: %s\n", e.what());
    return 2;
  }
  return 0;
}
