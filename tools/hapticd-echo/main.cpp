// hapticd-echo TOPIC: prints the samples of a hapticd topic, like `ros2 topic echo`.
//   hapticd-echo hand_state                 YAML-like text, one document per sample
//   hapticd-echo hand_state --json          one JSON object per line
//   hapticd-echo /hapticd/joint_states -n 1 the ROS mirror, one sample
//   hapticd-echo hand_state --rate          rate and sequence gaps, once a second
// Exit status: 0 when --count samples (or, without --count, at least one) arrived, 1 otherwise
// (timeout or interrupted before), 2 on usage or set-up errors.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>

#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/dds_security.hpp"
#include "printer.hpp"

namespace hapticd::tools {
namespace {

using namespace daemon::dds;
using std::uint64_t;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

void print(Printer& p, const hapticd_msg_Vector3& v, std::string_view name) {
  p.vec3(name, v.x, v.y, v.z);
}

void print(Printer& p, const GloveRawMsg& m) {
  p.field("seq", uint64_t{m.seq});
  p.field("sample_time_ns", uint64_t{m.sample_time_ns});
  p.field("publish_time_ns", uint64_t{m.publish_time_ns});
  p.field("sensor_count", uint64_t{m.sensor_count});
  p.numbers("raw", m.raw, m.sensor_count <= 22 ? m.sensor_count : 22);
  p.field("has_status", m.has_status);
  p.field("status", uint64_t{m.status});
  p.field("records", uint64_t{m.records});
  p.field("dropped_frames", uint64_t{m.dropped_frames});
  p.field("resyncs", uint64_t{m.resyncs});
  p.field("reconnects", uint64_t{m.reconnects});
}

void print(Printer& p, const HandStateMsg& m) {
  p.field("seq", uint64_t{m.seq});
  p.field("sample_time_ns", uint64_t{m.sample_time_ns});
  p.field("tick_time_ns", uint64_t{m.tick_time_ns});
  p.field("publish_time_ns", uint64_t{m.publish_time_ns});
  p.field("stale", m.stale);
  p.field("calibrated", m.calibrated);
  p.field("sensor_count", uint64_t{m.sensor_count});
  p.numbers("sensor_angles_rad", m.sensor_angles_rad, 22);
  p.numbers("projected_angles_rad", m.projected_angles_rad, 22);
  p.field("projection_distance_rad", m.projection_distance_rad);
  p.field("active_constraints", uint64_t{m.active_constraints});
  const char* names[23];
  for (int i = 0; i < 23; ++i)
    names[i] = m.joint_names[i];
  p.strings("joint_names", names, 23);
  p.numbers("joint_angles_rad", m.joint_angles_rad, 23);
  p.begin_list("phalanges");
  for (const auto& c : m.phalanges) {
    p.begin_object("");
    print(p, c.a_m, "a_m");
    print(p, c.b_m, "b_m");
    p.field("radius_m", c.radius_m);
    p.end_object();
  }
  p.end_list();
  p.begin_list("fingertips_m");
  for (const auto& f : m.fingertips_m)
    print(p, f, "");
  p.end_list();
  p.begin_object("wrist_pose");
  print(p, m.wrist_pose.position_m, "position_m");
  const auto& q = m.wrist_pose.orientation;
  p.quat("orientation", q.x, q.y, q.z, q.w);
  p.end_object();
}

void print(Printer& p, const ForceCommandMsg& m) {
  p.field("seq", uint64_t{m.seq});
  p.field("tick_time_ns", uint64_t{m.tick_time_ns});
  p.field("publish_time_ns", uint64_t{m.publish_time_ns});
  print(p, m.wrist_force_n, "wrist_force_n");
  p.numbers("finger_tension_n", m.finger_tension_n, 5);
  p.field("wrist_saturated", m.wrist_saturated);
  p.bools("finger_saturated", m.finger_saturated, 5);
  p.field("enabled", m.enabled);
  p.field("ramp", m.ramp);
}

void print(Printer& p, const ContactsMsg& m) {
  p.field("seq", uint64_t{m.seq});
  p.field("tick_time_ns", uint64_t{m.tick_time_ns});
  p.field("publish_time_ns", uint64_t{m.publish_time_ns});
  p.begin_list("fingers");
  for (const auto& f : m.fingers) {
    p.begin_object("");
    p.field("in_contact", f.in_contact);
    print(p, f.proxy_m, "proxy_m");
    print(p, f.tracked_m, "tracked_m");
    print(p, f.point_m, "point_m");
    print(p, f.normal, "normal");
    p.field("depth_m", f.depth_m);
    p.field("object_index", std::int64_t{f.object_index});
    p.field("segment", uint64_t{f.segment});
    p.field("stiffness_n_per_m", f.stiffness_n_per_m);
    p.field("damping_n_s_per_m", f.damping_n_s_per_m);
    p.end_object();
  }
  p.end_list();
}

void print(Printer& p, const hapticd_msg_Histogram& h, std::string_view name) {
  p.begin_object(name);
  p.field("samples", uint64_t{h.samples});
  p.field("min_ns", uint64_t{h.min_ns});
  p.field("p50_ns", uint64_t{h.p50_ns});
  p.field("p99_ns", uint64_t{h.p99_ns});
  p.field("max_ns", uint64_t{h.max_ns});
  p.field("mean_ns", h.mean_ns);
  std::size_t bins = 0;
  while (bins < 32 && h.upper_edge_ns[bins] != 0)
    ++bins;
  p.numbers("upper_edge_ns", h.upper_edge_ns, bins);
  p.numbers("counts", h.counts, bins);
  p.end_object();
}

void print(Printer& p, const LoopDiagnosticsMsg& m) {
  p.field("seq", uint64_t{m.seq});
  p.field("publish_time_ns", uint64_t{m.publish_time_ns});
  p.field("window_ns", uint64_t{m.window_ns});
  p.field("rate_hz", m.rate_hz);
  p.field("ticks", uint64_t{m.ticks});
  p.field("overruns", uint64_t{m.overruns});
  p.field("ticks_total", uint64_t{m.ticks_total});
  p.field("overruns_total", uint64_t{m.overruns_total});
  print(p, m.period, "period");
  print(p, m.wakeup_latency, "wakeup_latency");
  print(p, m.compute_time, "compute_time");
  p.field("rt_sched_fifo", m.rt_sched_fifo);
  p.field("rt_priority", std::int64_t{m.rt_priority});
  p.field("rt_memory_locked", m.rt_memory_locked);
  p.field("rt_cpu_mask", uint64_t{m.rt_cpu_mask});
  p.field("rt_enforced", m.rt_enforced);
  p.field("publish_drops", uint64_t{m.publish_drops});
}

std::string_view str(const char* s) {
  return s ? s : "";
}

void print(Printer& p, const DaemonStatusMsg& m) {
  p.field("seq", uint64_t{m.seq});
  p.field("publish_time_ns", uint64_t{m.publish_time_ns});
  p.field("state", str(m.state));
  p.field("version", str(m.version));
  p.field("calibrated", m.calibrated);
  p.field("calibration_file", str(m.calibration_file));
  p.field("scene_file", str(m.scene_file));
  p.field("forces_enabled", m.forces_enabled);
  p.field("stale", m.stale);
  p.field("glove_sensor_count", uint64_t{m.glove_sensor_count});
  p.field("uptime_ns", uint64_t{m.uptime_ns});
  p.field("glove_hand", str(m.glove_hand));
  p.field("glove_info", str(m.glove_info));
  p.field("glove_version", str(m.glove_version));
  p.field("announcement", str(m.announcement));
}

void print(Printer& p, const FaultEventMsg& m) {
  p.field("seq", uint64_t{m.seq});
  p.field("publish_time_ns", uint64_t{m.publish_time_ns});
  p.field("reason", str(m.reason));
  p.field("input", str(m.input));
  p.field("last_input_time_ns", uint64_t{m.last_input_time_ns});
  p.field("fault_time_ns", uint64_t{m.fault_time_ns});
  p.field("latch_tick_ns", uint64_t{m.latch_tick_ns});
  p.field("zero_tick_ns", uint64_t{m.zero_tick_ns});
  p.field("last_record_to_zero_ms", m.last_record_to_zero_ms);
  p.field("latch_to_zero_ms", m.latch_to_zero_ms);
  p.field("bound_ms", m.bound_ms);
  p.field("within_bound", m.within_bound);
  p.field("force_before_n", m.force_before_n);
  p.field("dropped", uint64_t{m.dropped});
  p.field("hand", str(m.hand));
}

void print(Printer& p, const CommandRequestMsg& m) {
  p.field("client_id", str(m.client_id));
  p.field("request_id", uint64_t{m.request_id});
  p.field("command", str(m.command));
  p.field("argument", str(m.argument));
  p.field("hand", str(m.hand));
}

void print(Printer& p, const CommandReplyMsg& m) {
  p.field("client_id", str(m.client_id));
  p.field("request_id", uint64_t{m.request_id});
  p.field("ok", m.ok);
  p.field("code", std::int64_t{m.code});
  p.field("message", str(m.message));
}

void print(Printer& p, const std_msgs_msg_dds__Header_& h) {
  p.begin_object("header");
  p.begin_object("stamp");
  p.field("sec", std::int64_t{h.stamp.sec});
  p.field("nanosec", uint64_t{h.stamp.nanosec});
  p.end_object();
  p.field("frame_id", str(h.frame_id));
  p.end_object();
}

void print(Printer& p, const RosJointStateMsg& m) {
  print(p, m.header);
  p.strings("name", m.name._buffer, m.name._length);
  p.numbers("position", m.position._buffer, m.position._length);
  p.numbers("velocity", m.velocity._buffer, m.velocity._length);
  p.numbers("effort", m.effort._buffer, m.effort._length);
}

void print(Printer& p, const RosPoseStampedMsg& m) {
  print(p, m.header);
  p.begin_object("pose");
  p.vec3("position", m.pose.position.x, m.pose.position.y, m.pose.position.z);
  const auto& q = m.pose.orientation;
  p.quat("orientation", q.x, q.y, q.z, q.w);
  p.end_object();
}

void print(Printer& p, const RosWrenchStampedMsg& m) {
  print(p, m.header);
  p.begin_object("wrench");
  p.vec3("force", m.wrench.force.x, m.wrench.force.y, m.wrench.force.z);
  p.vec3("torque", m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z);
  p.end_object();
}

// The sequence number used for gap statistics, when the type has one.
template <class T>
std::optional<uint64_t> seq_of(const T& m) {
  if constexpr (requires { m.seq; }) {
    return m.seq;
  } else {
    return std::nullopt;
  }
}

struct Options {
  std::string topic;
  bool json = false;
  bool rate = false;
  std::uint64_t count = 0;  // 0 = unlimited
  std::int32_t depth = 0;   // the reader's keep-last history; 0 = the topic's own (state topics: 1)
  double timeout_s = 0;     // 0 = none
  std::uint32_t domain = 0;
  std::string dds_config;
  DdsSecurityOptions security{"", "", "/hapticd/viewer"};
  std::string side;  // --side: a two-hand daemon's per-hand topic of that hand ("" none)
};

// Rate and gap statistics over the whole run and per one-second window.
struct RateStats {
  std::uint64_t received = 0, missing = 0, gaps = 0, reordered = 0;
  std::optional<uint64_t> last_seq;
  void add(std::optional<uint64_t> seq) {
    ++received;
    if (!seq) return;
    if (last_seq) {
      if (*seq > *last_seq + 1) {
        ++gaps;
        missing += *seq - *last_seq - 1;
      } else if (*seq <= *last_seq) {
        ++reordered;
      }
    }
    if (!last_seq || *seq > *last_seq) last_seq = seq;
  }
};

void print_rate(const char* label, const RateStats& s, double seconds, bool has_seq) {
  std::printf("%s: %.1f Hz over %.2f s, %llu samples", label,
              seconds > 0 ? static_cast<double>(s.received) / seconds : 0.0, seconds,
              static_cast<unsigned long long>(s.received));
  if (has_seq) {
    std::printf(", gaps %llu (missing %llu), out of order %llu",
                static_cast<unsigned long long>(s.gaps), static_cast<unsigned long long>(s.missing),
                static_cast<unsigned long long>(s.reordered));
  }
  std::printf("\n");
  std::fflush(stdout);
}

template <class T>
int echo(const Participant& participant, std::string_view topic_name, const Options& o) {
  const Topic topic = make_topic<T>(participant, topic_name);
  Qos qos = qos_for_topic(topic_name);
  if (o.depth > 0) qos.keep_last(o.depth);
  Reader<T> reader(participant, topic, qos);
  Printer printer(stdout, o.json);
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto deadline = o.timeout_s > 0 ? start + std::chrono::duration_cast<Clock::duration>(
                                                      std::chrono::duration<double>(o.timeout_s))
                                        : Clock::time_point::max();
  RateStats total, window;
  auto window_start = start;
  bool has_seq = false;
  const auto seconds = [](Clock::duration d) { return std::chrono::duration<double>(d).count(); };
  while (!g_stop && Clock::now() < deadline && (o.count == 0 || total.received < o.count)) {
    if (reader.wait(std::chrono::milliseconds(100))) {
      reader.take([&](const T& m, const dds_sample_info_t&) {
        if (o.count != 0 && total.received >= o.count) return;
        const auto seq = seq_of(m);
        has_seq = seq.has_value();
        total.add(seq);
        window.add(seq);
        if (!o.rate) {
          printer.begin_sample();
          print(printer, m);
          printer.end_sample();
        }
      });
    }
    if (o.rate && Clock::now() - window_start >= std::chrono::seconds(1)) {
      print_rate("window", window, seconds(Clock::now() - window_start), has_seq);
      window = RateStats{};
      window.last_seq = total.last_seq;
      window_start = Clock::now();
    }
  }
  if (o.rate) print_rate("total", total, seconds(Clock::now() - start), has_seq);
  const bool ok = o.count == 0 ? total.received > 0 : total.received >= o.count;
  return ok ? 0 : 1;
}

// "hand_state", "hapticd/hand_state", "/hapticd/joint_states" or "rt/hapticd/joint_states".
std::string canonical(std::string t) {
  if (t.starts_with("/")) t = "rt" + t;
  if (t.find('/') == std::string::npos) t = "hapticd/" + t;
  if (t == "hapticd/joint_states" || t == "hapticd/wrist_pose" || t == "hapticd/wrist_wrench") {
    t = "rt/" + t;
  }
  return t;
}

bool per_hand(std::string_view t) {
  return t == kGloveRawTopic || t == kHandStateTopic || t == kForceCommandTopic ||
         t == kContactsTopic || t == kRosJointStatesTopic || t == kRosWristPoseTopic ||
         t == kRosWristWrenchTopic;
}

/// A topic name keyed by side ("hapticd/left/hand_state", "/hapticd/right/joint_states") as its
/// one-hand name and the side; any other name as it is, side empty.
std::pair<std::string, std::string> split_side(std::string t) {
  constexpr std::string_view kRoot = "hapticd/";
  for (const std::string_view side : {"left", "right"}) {
    const auto at = t.find(kRoot);
    if (at == std::string::npos) break;
    const std::string keyed = std::string(side) + "/";
    if (t.compare(at + kRoot.size(), keyed.size(), keyed) == 0) {
      t.erase(at + kRoot.size(), keyed.size());
      return {canonical(t.starts_with("rt/") ? t.substr(3) : t), std::string(side)};
    }
  }
  return {t, ""};
}

int run(const Options& o) {
  auto [t, side] = split_side(canonical(o.topic));
  if (!o.side.empty()) {
    if (!side.empty() && side != o.side) {
      throw std::invalid_argument("topic '" + o.topic + "' is the " + side +
                                  " hand's, not --side " + o.side + "'s");
    }
    side = o.side;
  }
  qos_for_topic(t);  // throws for an unknown topic, before joining DDS
  if (!side.empty() && !per_hand(t)) {
    throw std::invalid_argument("--side " + side + ": topic '" + t +
                                "' is not per hand (a two-hand daemon writes it once for both)");
  }
  const std::string wire = side_topic(t, side);  // what a two-hand daemon writes for that hand
  const Participant participant(
      tool_participant(o.domain, o.dds_config, "hapticd-echo", o.security));
  if (t == kGloveRawTopic) return echo<GloveRawMsg>(participant, wire, o);
  if (t == kHandStateTopic) return echo<HandStateMsg>(participant, wire, o);
  if (t == kForceCommandTopic) return echo<ForceCommandMsg>(participant, wire, o);
  if (t == kContactsTopic) return echo<ContactsMsg>(participant, wire, o);
  if (t == kDiagnosticsTopic) return echo<LoopDiagnosticsMsg>(participant, t, o);
  if (t == kStatusTopic) return echo<DaemonStatusMsg>(participant, t, o);
  if (t == kCommandRequestTopic) return echo<CommandRequestMsg>(participant, t, o);
  if (t == kCommandReplyTopic) return echo<CommandReplyMsg>(participant, t, o);
  if (t == kRosJointStatesTopic) return echo<RosJointStateMsg>(participant, wire, o);
  if (t == kRosWristPoseTopic) return echo<RosPoseStampedMsg>(participant, wire, o);
  if (t == kFaultTopic) return echo<FaultEventMsg>(participant, t, o);
  if (t == kRosWristWrenchTopic) return echo<RosWrenchStampedMsg>(participant, wire, o);
  throw std::invalid_argument("hapticd-echo: topic '" + t + "' is not printed (see --help)");
}

}  // namespace
}  // namespace hapticd::tools

int main(int argc, char** argv) {
  using namespace hapticd::tools;
  Options o;
  CLI::App app{
      "Prints the samples of a hapticd DDS topic (like ros2 topic echo).\n"
      "Topics: glove_raw hand_state force_command contacts diagnostics status fault "
      "command/request "
      "command/reply /hapticd/joint_states /hapticd/wrist_pose /hapticd/wrist_wrench\n"
      "A two-hand daemon's per-hand topics: --side left|right (or the keyed name, "
      "hapticd/left/hand_state, /hapticd/right/joint_states)"};
  app.add_option("topic", o.topic, "topic, e.g. hand_state or /hapticd/joint_states")->required();
  app.add_flag("--json", o.json, "one JSON object per line instead of YAML-like text");
  app.add_flag("--rate", o.rate, "print rate and sequence-gap statistics instead of samples");
  app.add_option("-n,--count", o.count, "stop after N samples");
  app.add_option("-t,--timeout", o.timeout_s, "stop after S seconds");
  app.add_option(
         "--depth", o.depth,
         "keep the last N samples in the reader (like ros2 topic echo --qos-depth; default: "
         "the topic's history, 1 for the 1 kHz state topics: the newest only, so a slow "
         "terminal skips samples)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--side", o.side,
                 "a two-hand daemon's hand: its per-hand topic (glove_raw, hand_state, "
                 "force_command, contacts, joint_states, wrist_pose, wrist_wrench)")
      ->check(CLI::IsMember({std::string("left"), std::string("right")}));
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--dds-config", o.dds_config,
                 "Cyclone DDS config file (default: $CYCLONEDDS_URI)");
  add_dds_security_options(app, o.security);
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  return hapticd::tools::run_or_report(
      "hapticd-echo", [&] { return run(o); }, 2);
}
