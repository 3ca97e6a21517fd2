// hapticd-view [--bind 127.0.0.1] [--port 8765]: a DDS subscriber that serves one local page
// (web/: three.js from npm, served from here, so it works offline) and streams the hand, the
// scene, the contacts, the forces, the daemon's status and its loop figures to every browser
// over a WebSocket. It only reads DDS: a browser, or this process, coming and going changes
// nothing in the daemon. Exit status: 0 after SIGINT/SIGTERM, 1 on a set-up error, 2 on usage.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/stop_signal.hpp"
#include "web_server.hpp"

namespace hapticd::view {
namespace {

namespace dds = daemon::dds;

// JSON text written straight into a string (no tree): the live frame (60 a second) and the
// scene's meshes. append_value writes one value: a number (shortest round-trip digits; a
// non-finite one as null, as nlohmann::json writes it), a bool, a vector [x,y,z], a capsule
// [ax,ay,az,bx,by,bz,r], a pose [x,y,z,qx,qy,qz,qw], a fingertip's contact (an object), or a span
// of them (an array); append_object writes {"key":value,...} from keys and values in turn.

template <class T>
requires std::is_arithmetic_v<T>
void append_value(std::string& out, T v) {
  if constexpr (std::is_same_v<T, bool>) {
    out += v ? "true" : "false";
  } else {
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(v)) {
        out += "null";
        return;
      }
    }
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
  }
}

void append_value(std::string& out, const hapticd_msg_Vector3& v);
void append_value(std::string& out, const hapticd_msg_Capsule& c);
void append_value(std::string& out, const hapticd_msg_Pose& p);
void append_value(std::string& out, const hapticd_msg_FingerContact& c);

template <class T, std::size_t N>
void append_value(std::string& out, std::span<T, N> values) {
  out += '[';
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) out += ',';
    append_value(out, values[i]);
  }
  out += ']';
}

/// "key":value, for each key and value in turn, comma-separated.
template <class V, class... Rest>
void append_members(std::string& out, const char* key, const V& value, const Rest&... rest) {
  out += '"';
  out += key;
  out += "\":";
  append_value(out, value);
  if constexpr (sizeof...(rest) > 0) {
    out += ',';
    append_members(out, rest...);
  }
}

template <class... KeysAndValues>
void append_object(std::string& out, const KeysAndValues&... keys_and_values) {
  out += '{';
  append_members(out, keys_and_values...);
  out += '}';
}

void append_value(std::string& out, const hapticd_msg_Vector3& v) {
  const double xyz[3] = {v.x, v.y, v.z};
  append_value(out, std::span(xyz));
}

void append_value(std::string& out, const hapticd_msg_Capsule& c) {
  const double cap[7] = {c.a_m.x, c.a_m.y, c.a_m.z, c.b_m.x, c.b_m.y, c.b_m.z, c.radius_m};
  append_value(out, std::span(cap));
}

void append_value(std::string& out, const hapticd_msg_Pose& p) {
  const double pose[7] = {p.position_m.x,  p.position_m.y,  p.position_m.z, p.orientation.x,
                          p.orientation.y, p.orientation.z, p.orientation.w};
  append_value(out, std::span(pose));
}

void append_value(std::string& out, const hapticd_msg_FingerContact& c) {
  append_object(out, "in_contact", c.in_contact, "proxy", c.proxy_m, "tracked", c.tracked_m,
                "point", c.point_m, "normal", c.normal, "depth_m", c.depth_m, "object",
                c.object_index, "segment", static_cast<unsigned>(c.segment));
}

nlohmann::json vec(const hapticd_msg_Vector3& v) {
  return {v.x, v.y, v.z};
}

/// The scene message of the page: the meshes written by hand (hundreds of thousands of numbers).
std::string scene_json(const dds::SceneMsg& s) {
  nlohmann::json head = {{"type", "scene"},
                         {"seq", s.seq},
                         {"name", s.name ? s.name : ""},
                         {"source", s.source_file ? s.source_file : ""},
                         {"triangle_budget", s.triangle_budget}};
  std::string out = head.dump();
  out.pop_back();  // reopen the object for the objects
  out += ",\"objects\":[";
  for (std::uint32_t i = 0; i < s.objects._length; ++i) {
    const hapticd_msg_SceneObject& o = s.objects._buffer[i];
    const auto& p = o.pose;
    nlohmann::json meta = {
        {"id", o.id},
        {"name", o.name ? o.name : ""},
        {"position", vec(p.position_m)},
        {"orientation", {p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w}},
        {"stiffness_n_per_m", o.material.stiffness_n_per_m},
        {"damping_n_s_per_m", o.material.damping_n_s_per_m},
        {"friction", o.material.friction},
        {"colour",
         {o.material.colour_rgba[0], o.material.colour_rgba[1], o.material.colour_rgba[2],
          o.material.colour_rgba[3]}},
        {"world_min", vec(o.world_min_m)},
        {"world_max", vec(o.world_max_m)},
        {"touch_triangles", o.mesh.touch_triangles},
        {"decimated", o.mesh.decimated}};
    std::string m = meta.dump();
    m.pop_back();
    if (i) out += ',';
    out += m;
    out += ",\"vertices\":";
    append_value(out, std::span(o.mesh.vertices_m._buffer, o.mesh.vertices_m._length));
    out += ",\"triangles\":";
    append_value(out, std::span(o.mesh.triangles._buffer, o.mesh.triangles._length));
    out += '}';
  }
  out += "]}";
  return out;
}

struct Limits {
  double wrist_n = 0.0;
  double finger_n = 0.0;
};

/// The live frame (60 a second) written straight into `out`, which is reused (no JSON tree of
/// some 300 nodes per frame, as nlohmann::json built it). The page reads
/// {"type":"frame","seq","hand":{"stale", "calibrated","fingertips":[[x,y,z]
/// x5],"phalanges":[[ax,ay,az,bx,by,bz,r] x15],"wrist":[x,y,
/// z,qx,qy,qz,qw]},"limits":{"wrist_n","finger_n"},"contacts":[{"in_contact","proxy","tracked",
/// "point","normal","depth_m","object","segment"} x5]?,"force":{"wrist_n","tension_n",
/// "wrist_saturated","finger_saturated","enabled","ramp"}?}.
void frame_json(std::string& out, const dds::HandStateMsg& h, const dds::ContactsMsg* c,
                const dds::ForceCommandMsg* f, const Limits& limits) {
  out.clear();
  out += R"({"type":"frame","seq":)";
  append_value(out, h.seq);
  out += R"(,"hand":)";
  append_object(out, "stale", h.stale, "calibrated", h.calibrated, "fingertips",
                std::span(h.fingertips_m), "phalanges", std::span(h.phalanges), "wrist",
                h.wrist_pose);
  out += R"(,"limits":)";
  append_object(out, "wrist_n", limits.wrist_n, "finger_n", limits.finger_n);
  if (c != nullptr) {
    out += R"(,"contacts":)";
    append_value(out, std::span(c->fingers));
  }
  if (f != nullptr) {
    out += R"(,"force":)";
    append_object(out, "wrist_n", f->wrist_force_n, "tension_n", std::span(f->finger_tension_n),
                  "wrist_saturated", f->wrist_saturated, "finger_saturated",
                  std::span(f->finger_saturated), "enabled", f->enabled, "ramp", f->ramp);
  }
  out += '}';
}

std::string status_json(const dds::DaemonStatusMsg& s) {
  return nlohmann::json{{"type", "status"},
                        {"state", s.state ? s.state : ""},
                        {"calibrated", s.calibrated},
                        {"forces_enabled", s.forces_enabled},
                        {"stale", s.stale},
                        {"scene_file", s.scene_file ? s.scene_file : ""},
                        {"glove_hand", s.glove_hand ? s.glove_hand : ""}}
      .dump();
}

std::string loop_json(const dds::LoopDiagnosticsMsg& d) {
  const double window_s = static_cast<double>(d.window_ns) * 1e-9;
  return nlohmann::json{{"type", "loop"},
                        {"rate_hz", window_s > 0 ? static_cast<double>(d.ticks) / window_s : 0.0},
                        {"configured_rate_hz", d.rate_hz},
                        {"overruns", d.overruns},
                        {"overruns_total", d.overruns_total},
                        {"wakeup_p50_us", static_cast<double>(d.wakeup_latency.p50_ns) * 1e-3},
                        {"wakeup_p99_us", static_cast<double>(d.wakeup_latency.p99_ns) * 1e-3},
                        {"compute_p99_us", static_cast<double>(d.compute_time.p99_ns) * 1e-3},
                        {"publish_drops", d.publish_drops},
                        {"rt_sched_fifo", d.rt_sched_fifo}}
      .dump();
}

/// Writes `text` to `path` atomically (temp file + rename): the test reads whole reports only.
void write_report(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << text << '\n';
    if (!out) {
      std::fprintf(stderr, "hapticd-view: cannot write %s\n", tmp.c_str());
      return;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    std::fprintf(stderr, "hapticd-view: cannot write %s: %s\n", path.c_str(), ec.message().c_str());
}

std::filesystem::path exe_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path(".") : exe.parent_path();
}

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// A latency histogram: 10 us bins up to 100 ms, the rest in the last bin.
struct SendLatency {
  static constexpr std::int64_t kBinNs = 10'000;
  std::vector<std::uint64_t> bins = std::vector<std::uint64_t>(10'001, 0);
  std::uint64_t count = 0;
  std::int64_t max_ns = 0;
  void add(std::int64_t ns) {
    if (ns < 0) ns = 0;
    bins[std::min<std::size_t>(static_cast<std::size_t>(ns / kBinNs), bins.size() - 1)]++;
    ++count;
    max_ns = std::max(max_ns, ns);
  }
  /// The upper edge of the bin holding quantile q, microseconds.
  [[nodiscard]] double quantile_us(double q) const {
    const auto target = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count)));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < bins.size(); ++i) {
      seen += bins[i];
      if (seen >= target) return static_cast<double>((i + 1) * kBinNs) / 1e3;
    }
    return max_us();
  }
  [[nodiscard]] double max_us() const { return static_cast<double>(max_ns) / 1e3; }
};

struct Options {
  std::string bind = "127.0.0.1";
  std::uint16_t port = 8765;
  std::uint32_t domain = 0;
  std::string dds_config;
  std::string web_root;
  double rate_hz = 60.0;
  std::string wrist_profile, finger_profile;
  std::string report;
  std::size_t max_backlog_kib = 256;
};

int run(const Options& o) {
  const std::filesystem::path root = o.web_root.empty()
                                         ? exe_dir() / ".." / "share" / "hapticd-view"
                                         : std::filesystem::path(o.web_root);
  const auto profile = [](const std::string& given, const char* name) {
    if (!given.empty()) return drivers::load_force_device_profile(given).max_force_n;
    // The source tree's config/ (a build) or the package's data folder (an install).
    for (const char* dir : {HAPTICD_VIEW_SOURCE_CONFIG, HAPTICD_VIEW_INSTALLED_CONFIG}) {
      const auto p = std::filesystem::path(dir) / "devices" / name;
      if (std::filesystem::is_regular_file(p)) {
        return drivers::load_force_device_profile(p.string()).max_force_n;
      }
    }
    throw std::runtime_error(std::string("no devices/") + name + " in " +
                             HAPTICD_VIEW_SOURCE_CONFIG + " or " + HAPTICD_VIEW_INSTALLED_CONFIG +
                             ": name the profile (--wrist-profile, --finger-profile)");
  };
  Limits limits;
  limits.wrist_n = profile(o.wrist_profile, "cyberforce.ini");
  limits.finger_n = profile(o.finger_profile, "cybergrasp.ini");

  WebServerOptions wo;
  wo.bind = o.bind;
  wo.port = o.port;
  wo.max_backlog_bytes = o.max_backlog_kib * 1024;
  wo.files = {{"/", root / "index.html"},
              {"/viewer.js", root / "viewer.js"},
              {"/three/three.module.js", root / "three" / "three.module.js"},
              {"/three/three.core.js", root / "three" / "three.core.js"}};
  for (const auto& [url, path] : wo.files) {
    if (!std::filesystem::is_regular_file(path)) {
      throw std::runtime_error(path.string() +
                               ": missing (the page's files: --web-root; three.js " +
                               "is installed by tools/setup-deps, npm ci)");
    }
  }
  const std::string report = o.report;
  wo.on_message = [report](const std::string& text) {
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || j.value("type", "") != "report") return false;
    if (!report.empty()) write_report(report, j.dump());
    return true;
  };

  dds::ParticipantConfig pc;
  pc.domain_id = o.domain;
  pc.config = o.dds_config;
  pc.name = "hapticd-view";
  dds::Participant participant(pc);
  auto hand_topic = dds::make_topic<dds::HandStateMsg>(participant, dds::kHandStateTopic);
  auto contacts_topic = dds::make_topic<dds::ContactsMsg>(participant, dds::kContactsTopic);
  auto force_topic = dds::make_topic<dds::ForceCommandMsg>(participant, dds::kForceCommandTopic);
  auto status_topic = dds::make_topic<dds::DaemonStatusMsg>(participant, dds::kStatusTopic);
  auto diag_topic = dds::make_topic<dds::LoopDiagnosticsMsg>(participant, dds::kDiagnosticsTopic);
  auto scene_topic = dds::make_topic<dds::SceneMsg>(participant, dds::kSceneTopic);
  dds::Reader<dds::HandStateMsg> hand(participant, hand_topic,
                                      dds::qos_for_topic(dds::kHandStateTopic));
  dds::Reader<dds::ContactsMsg> contacts(participant, contacts_topic,
                                         dds::qos_for_topic(dds::kContactsTopic));
  dds::Reader<dds::ForceCommandMsg> force(participant, force_topic,
                                          dds::qos_for_topic(dds::kForceCommandTopic));
  dds::Reader<dds::DaemonStatusMsg> status(participant, status_topic,
                                           dds::qos_for_topic(dds::kStatusTopic));
  dds::Reader<dds::LoopDiagnosticsMsg> diag(participant, diag_topic,
                                            dds::qos_for_topic(dds::kDiagnosticsTopic));
  dds::Reader<dds::SceneMsg> scene(participant, scene_topic, dds::qos_for_topic(dds::kSceneTopic));
  // One waitset over the low-rate readers' data-available status (a few samples a second): this
  // thread sleeps until one.
  dds::Entity waitset(dds::check(dds_create_waitset(participant.handle()), "create waitset"));
  for (dds_entity_t r : {status.handle(), diag.handle(), scene.handle()}) {
    dds::check(dds_set_status_mask(r, DDS_DATA_AVAILABLE_STATUS), "set status mask");
    dds::check(dds_waitset_attach(waitset.handle(), r, r), "attach reader");
  }

  WebServer server(wo);
  // DDS sample to WebSocket send: from the hand state's publish_time_ns (the daemon's
  // CLOCK_MONOTONIC, the steady clock here: the same host) to the frame handed to the sockets,
  // in 10 us bins up to 100 ms; on the server's thread, read after it is joined. In two parts:
  // publish to send() (DDS delivery, take, encoding) and send() to the sockets (the hand-over to
  // asio's thread).
  SendLatency latency, to_send, to_sockets;
  server.on_sent = [&](Channel c, std::int64_t given_ns, std::int64_t publish_ns) {
    if (c != Channel::kFrame || publish_ns <= 0) return;
    const std::int64_t now = steady_now_ns();
    latency.add(now - publish_ns);
    to_send.add(given_ns - publish_ns);
    to_sockets.add(now - given_ns);
  };

  // The live frame is made on Cyclone's thread that delivers the hand state (a data-available
  // listener: no thread of ours wakes for a sample), at most --rate-hz a second, from the newest
  // hand state with the newest contacts and force command, and handed to asio's thread, the one
  // hop left. The first version's DDS thread woke for each of 3000 samples a second and then
  // handed over: two wake-ups per frame (docs/BENCHMARKS.md, "Viewer").
  struct Live {
    dds::Reader<dds::HandStateMsg>* hand = nullptr;
    dds::Reader<dds::ContactsMsg>* contacts = nullptr;
    dds::Reader<dds::ForceCommandMsg>* force = nullptr;
    WebServer* server = nullptr;
    const Limits* limits = nullptr;
    std::chrono::nanoseconds period{};
    std::chrono::steady_clock::time_point next_frame{};
    dds::HandStateMsg last_hand{};
    dds::ContactsMsg last_contacts{};
    dds::ForceCommandMsg last_force{};
    bool have_contacts = false, have_force = false;
    std::string text;  // the frame's JSON, reused
    // Listener callbacks of one reader do not overlap (Cyclone serialises them): no lock.
    void on_hand() {
      bool hand_new = false;
      hand->take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
        last_hand = m;
        hand_new = true;
      });
      contacts->take([&](const dds::ContactsMsg& m, const dds_sample_info_t&) {
        last_contacts = m;
        have_contacts = true;
      });
      force->take([&](const dds::ForceCommandMsg& m, const dds_sample_info_t&) {
        last_force = m;
        have_force = true;
      });
      const auto now = std::chrono::steady_clock::now();
      if (!hand_new || now < next_frame) return;
      frame_json(text, last_hand, have_contacts ? &last_contacts : nullptr,
                 have_force ? &last_force : nullptr, *limits);
      server->send(Channel::kFrame, text, static_cast<std::int64_t>(last_hand.publish_time_ns));
      next_frame = std::max(next_frame + period, now);
    }
  } live;
  live.hand = &hand;
  live.contacts = &contacts;
  live.force = &force;
  live.server = &server;
  live.limits = &limits;
  live.period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / o.rate_hz));
  live.text.reserve(16 * 1024);
  server.start();
  {
    dds_listener_t* l = dds_create_listener(&live);
    dds_lset_data_available(l, [](dds_entity_t, void* arg) { static_cast<Live*>(arg)->on_hand(); });
    const dds_return_t rc = dds_set_listener(hand.handle(), l);
    dds_delete_listener(l);
    dds::check(rc, "set the hand state reader's listener");
  }
  // Removes the listener (waiting for a callback in progress) before `live` and the server go,
  // however run() ends.
  struct ListenerOff {
    dds_entity_t reader;
    ~ListenerOff() { (void)dds_set_listener(reader, nullptr); }
  } listener_off{hand.handle()};
  std::printf("hapticd-view: serving http://%s:%u/ (DDS domain %u)\n", o.bind.c_str(),
              static_cast<unsigned>(server.port()), o.domain);
  std::fflush(stdout);

  while (!tools::stop_requested()) {
    (void)dds_waitset_wait(waitset.handle(), nullptr, 0, DDS_MSECS(50));
    status.take([&](const dds::DaemonStatusMsg& m, const dds_sample_info_t&) {
      server.send(Channel::kStatus, status_json(m));
    });
    diag.take([&](const dds::LoopDiagnosticsMsg& m, const dds_sample_info_t&) {
      server.send(Channel::kLoop, loop_json(m));
    });
    scene.take([&](const dds::SceneMsg& m, const dds_sample_info_t&) {
      server.send(Channel::kScene, scene_json(m));
    });
  }
  (void)dds_set_listener(hand.handle(), nullptr);  // no frame after this (as ListenerOff)
  const auto st = server.stats();
  server.stop();
  std::printf("hapticd-view: stopped (%llu browsers served, %llu frames sent, %llu dropped)\n",
              static_cast<unsigned long long>(st.connections_total),
              static_cast<unsigned long long>(st.frames_sent),
              static_cast<unsigned long long>(st.frames_dropped));
  if (latency.count > 0) {
    std::printf(
        "hapticd-view: DDS sample to WebSocket send: %llu frames, p50 %.0f us, p99 %.0f us, max "
        "%.0f us (publish to send() p50 %.0f us, p99 %.0f us; send() to the sockets p50 %.0f us, "
        "p99 %.0f us)\n",
        static_cast<unsigned long long>(latency.count), latency.quantile_us(0.5),
        latency.quantile_us(0.99), latency.max_us(), to_send.quantile_us(0.5),
        to_send.quantile_us(0.99), to_sockets.quantile_us(0.5), to_sockets.quantile_us(0.99));
  }
  return 0;
}

}  // namespace
}  // namespace hapticd::view

int main(int argc, char** argv) {
  hapticd::view::Options o;
  CLI::App app{"hapticd-view: the hand, the scene, contacts and forces live in a browser"};
  app.add_option("--bind", o.bind, "address to listen on (default: loopback only)");
  app.add_option("--port", o.port, "TCP port of the page and its WebSocket (0: any free port)");
  app.add_option("--domain", o.domain, "DDS domain id (the daemon's [dds] domain_id)")
      ->check(CLI::Range(0, 232));
  app.add_option("--dds-config", o.dds_config,
                 "Cyclone DDS configuration (default: $CYCLONEDDS_URI)");
  app.add_option("--web-root", o.web_root, "folder of the page (default: ../share/hapticd-view)");
  app.add_option("--rate-hz", o.rate_hz, "live frames per second sent to each browser")
      ->check(CLI::Range(1.0, 240.0));
  app.add_option("--wrist-profile", o.wrist_profile,
                 "CyberForce profile: force arrows scaled by its max_force_n");
  app.add_option("--finger-profile", o.finger_profile,
                 "CyberGrasp profile: tension arrows scaled by its max_force_n");
  app.add_option("--report", o.report, "write the page's self-check reports to this file");
  app.add_option("--max-backlog-kib", o.max_backlog_kib,
                 "a browser with more unsent data than this misses live frames")
      ->check(CLI::Range(16, 65536));
  if (auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  hapticd::tools::install_stop_signals();
  return hapticd::tools::run_or_report("hapticd-view", [&] { return hapticd::view::run(o); });
}
