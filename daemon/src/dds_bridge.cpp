#include "dds_bridge.hpp"

#include <algorithm>

namespace hapticd::daemon {
namespace {
/// An Eigen vector as the wire's x, y, z.
std::array<double, 3> wire(const Eigen::Vector3d& v) noexcept {
  return {v.x(), v.y(), v.z()};
}
}  // namespace

dds::FaultEvent to_fault_event(const FaultEpisode& e, std::uint64_t dropped) {
  using force::FaultReason;
  dds::FaultEvent ev;
  ev.seq = e.seq;
  ev.reason = force::fault_name(e.reason);
  switch (e.reason) {
    case FaultReason::kStaleInput:
    case FaultReason::kGloveError:
      ev.input = "glove";
      break;
    case FaultReason::kStaleWrist:
    case FaultReason::kWristDeviceError:
      ev.input = "wrist";
      break;
    default:
      ev.input = "tick";
      break;
  }
  ev.last_input_time_ns = e.input_ns;
  ev.fault_time_ns = e.fault_time_ns;
  ev.latch_tick_ns = e.latch_ns;
  ev.zero_tick_ns = e.zero_ns;
  auto ms = [](std::uint64_t from, std::uint64_t to) {
    return to >= from ? static_cast<double>(to - from) * 1e-6
                      : -static_cast<double>(from - to) * 1e-6;
  };
  const bool zero = e.zero_ns != 0;
  ev.last_record_to_zero_ms = zero ? ms(e.input_ns, e.zero_ns) : -1.0;
  ev.latch_to_zero_ms = zero ? ms(e.latch_ns, e.zero_ns) : -1.0;
  ev.bound_ms = static_cast<double>(e.bound_ns) * 1e-6;
  ev.within_bound = zero && e.zero_ns >= e.input_ns && e.zero_ns - e.input_ns <= e.bound_ns;
  ev.force_before_n = e.force_n;
  ev.dropped = dropped;
  return ev;
}

void to_samples(const HandStateRecord& s, dds::HandStateSample& hand,
                dds::ForceCommandSample& force, dds::ContactsSample& contacts) noexcept {
  hand.seq = s.seq;
  hand.sample_time_ns = s.sample_time_ns;
  hand.tick_time_ns = s.tick_time_ns;
  hand.stale = s.stale;
  hand.calibrated = s.calibrated;
  hand.sensor_count = s.sensor_count;
  hand.sensor_angles_rad = s.measured_rad;
  hand.projected_angles_rad = s.hand.projected_rad;
  hand.projection_distance_rad = s.hand.projection_distance_rad;
  hand.active_constraints = s.hand.active_constraints;
  hand.joint_angles_rad = s.hand.joints_rad;
  const hand::HandPose& pose = s.hand.pose;
  for (std::size_t i = 0; i < kPhalanxCount; ++i) {
    hand.phalanges[i].a_m = wire(pose.phalanges_world[i].a_m);
    hand.phalanges[i].b_m = wire(pose.phalanges_world[i].b_m);
    hand.phalanges[i].radius_m = pose.phalanges_world[i].radius_m;
  }
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    hand.fingertips_m[f] = wire(pose.fingertips_world_m[f]);
  }
  hand.wrist_position_m = wire(s.wrist_position_m);
  const Eigen::Quaterniond& q = s.wrist_orientation;
  hand.wrist_orientation_xyzw = {q.x(), q.y(), q.z(), q.w()};

  force.seq = s.seq;
  force.tick_time_ns = s.tick_time_ns;
  const force::ForceCommand& cmd = s.force.command;
  force.wrist_force_n = wire(cmd.wrist_force_n);
  force.finger_tension_n = cmd.finger_tension_n;
  // Saturated: limited by the actuator's own limits (force::kSatActuator), not by a ramp.
  force.wrist_saturated = (cmd.wrist_flags & force::kSatActuator) != 0;
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    force.finger_saturated[i] = (cmd.finger_flags[i] & force::kSatActuator) != 0;
  }
  force.enabled = s.force.enabled;
  force.ramp = s.force.ramp;

  contacts.seq = s.seq;
  contacts.tick_time_ns = s.tick_time_ns;
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    const auto& c = s.touch.fingers[i];
    auto& o = contacts.fingers[i];
    o.in_contact = c.in_contact;
    o.proxy_m = wire(c.proxy_m);
    o.tracked_m = wire(c.tracked_m);
    o.point_m = wire(c.contact.point_m);
    o.normal = wire(c.contact.normal);
    o.depth_m = c.contact.depth_m;
    o.object_index = c.in_contact ? static_cast<std::int32_t>(c.contact.object) : -1;
    o.segment = c.contact.segment;
    o.stiffness_n_per_m = c.stiffness_n_per_m;
    o.damping_n_s_per_m = c.damping_n_s_per_m;
  }
}

template <std::uint32_t W, std::size_t N>
void to_histogram(const Histogram<W, N>& h, const std::array<std::uint64_t, 32>& edges_ns,
                  dds::HistogramSample& out) noexcept {
  out = dds::HistogramSample{};
  out.upper_edge_ns = edges_ns;
  std::size_t e = 0;
  bool seen = false;
  for (std::size_t i = 0; i < N; ++i) {
    const std::uint64_t n = h.bin(i);
    if (n == 0) continue;
    const std::uint64_t upper = i + 1 == N ? h.max_ns() : (i + 1) * std::uint64_t{W};
    if (!seen) {
      out.min_ns = i * std::uint64_t{W};
      seen = true;
    }
    while (e + 1 < edges_ns.size() && edges_ns[e + 1] != 0 && upper > edges_ns[e])
      ++e;
    out.counts[e] += n;
    out.samples += n;
  }
  out.max_ns = h.max_ns();
  out.mean_ns = h.mean_ns();
  out.p50_ns = h.quantile_ns(0.5);
  out.p99_ns = h.quantile_ns(0.99);
}

namespace {
constexpr std::uint64_t kUs = 1000;
// Wake-up latency and period: 5 us .. 20 ms, the last edge catches the rest.
constexpr std::array<std::uint64_t, 32> kLatencyEdges = {
    5 * kUs,     10 * kUs,    15 * kUs,     20 * kUs,         30 * kUs,   40 * kUs,   50 * kUs,
    60 * kUs,    80 * kUs,    100 * kUs,    125 * kUs,        150 * kUs,  200 * kUs,  250 * kUs,
    300 * kUs,   400 * kUs,   500 * kUs,    600 * kUs,        800 * kUs,  900 * kUs,  1000 * kUs,
    1100 * kUs,  1200 * kUs,  1500 * kUs,   2000 * kUs,       3000 * kUs, 5000 * kUs, 10000 * kUs,
    20000 * kUs, 50000 * kUs, 100000 * kUs, ~std::uint64_t{0}};
constexpr std::array<std::uint64_t, 32> kComputeEdges = {
    500,        1 * kUs,    2 * kUs,    3 * kUs,          4 * kUs,   5 * kUs,   6 * kUs,
    8 * kUs,    10 * kUs,   12 * kUs,   15 * kUs,         20 * kUs,  25 * kUs,  30 * kUs,
    40 * kUs,   50 * kUs,   60 * kUs,   80 * kUs,         100 * kUs, 125 * kUs, 150 * kUs,
    200 * kUs,  250 * kUs,  300 * kUs,  400 * kUs,        500 * kUs, 600 * kUs, 800 * kUs,
    1000 * kUs, 2000 * kUs, 5000 * kUs, ~std::uint64_t{0}};
}  // namespace

dds::LoopDiagnosticsSample make_diagnostics(const LoopStats& stats, const RtGrant& grant,
                                            bool enforced, std::uint64_t window_ns,
                                            std::uint64_t window_ticks,
                                            std::uint64_t window_overruns) {
  dds::LoopDiagnosticsSample d{};
  d.window_ns = window_ns;
  d.ticks = window_ticks;
  d.overruns = window_overruns;
  d.rate_hz = window_ns == 0 ? 0.0 : static_cast<double>(window_ticks) * 1e9 / window_ns;
  d.ticks_total = stats.ticks.load(std::memory_order_relaxed);
  d.overruns_total = stats.overruns.load(std::memory_order_relaxed);
  to_histogram(stats.period, kLatencyEdges, d.period);
  to_histogram(stats.wakeup_latency, kLatencyEdges, d.wakeup_latency);
  to_histogram(stats.compute, kComputeEdges, d.compute_time);
  d.rt_sched_fifo = grant.fifo;
  d.rt_priority = grant.priority;
  d.rt_memory_locked = grant.memory_locked;
  for (int c : grant.cpus) {
    if (c >= 0 && c < 64) d.rt_cpu_mask |= std::uint64_t{1} << c;
  }
  d.rt_enforced = enforced;
  return d;
}

template void to_histogram(const Histogram<1000, 5000>&, const std::array<std::uint64_t, 32>&,
                           dds::HistogramSample&) noexcept;
template void to_histogram(const Histogram<100, 5000>&, const std::array<std::uint64_t, 32>&,
                           dds::HistogramSample&) noexcept;

std::string insecure_network_refusal(const DdsConfig& cfg) {
  if (cfg.security_enforce || cfg.allow_insecure_network) return {};
  const std::string exposure = dds::network_exposure(cfg.config_file);
  if (exposure.empty()) return {};
  return "dds: refusing to start with dds.security = off on a network beyond this host (" +
         exposure +
         "): anyone on that network could enable forces or load scenes. Set dds.security = "
         "enforce with a keystore (docs/SECURITY.md), bind Cyclone to the loopback interface "
         "(config/dds/cyclonedds-loopback.xml), or set dds.allow_insecure_network = true";
}

namespace {

dds::ParticipantConfig participant_config(const DdsConfig& cfg) {
  dds::ParticipantConfig pc;
  pc.domain_id = cfg.domain_id;
  pc.config = cfg.config_file;
  pc.name = "hapticd";
  if (cfg.security_enforce) {
    pc.security = {dds::SecurityMode::enforce, cfg.keystore, cfg.enclave};
  } else if (const std::string refusal = insecure_network_refusal(cfg); !refusal.empty()) {
    throw dds::DdsError(refusal);
  }
  return pc;
}

dds::PublisherConfig publisher_config(const DdsConfig& cfg,
                                      const std::array<std::string, kJointCount>& joint_names,
                                      int publisher_priority) {
  dds::PublisherConfig pub;
  std::copy(joint_names.begin(), joint_names.end(), pub.joint_names.begin());
  pub.ros_mirrors = cfg.ros2_mirrors;
  pub.sched_fifo_priority = publisher_priority;
  return pub;
}

void glove_sample(const GloveInput& in, dds::GloveRawSample& g) noexcept {
  g = {};
  g.seq = in.seq;
  g.sample_time_ns = in.host_time_ns;
  g.sensor_count = in.sensor_count;
  g.raw = in.raw;
  g.has_status = in.has_status;
  g.status = in.status;
  g.records = in.records;
  g.dropped_frames = in.dropped_frames;
  g.resyncs = in.resyncs;
  g.reconnects = in.reconnects;
}

}  // namespace

DdsBridge::DdsBridge(const DdsConfig& cfg, const std::array<std::string, kJointCount>& joint_names,
                     int publisher_priority, hand::HandLinks links, std::string urdf) {
  participant_ = std::make_unique<dds::Participant>(participant_config(cfg));
  dds::PublisherConfig pub = publisher_config(cfg, joint_names, publisher_priority);
  pub.hand_links = std::move(links);
  pub.robot_description = std::move(urdf);
  publisher_ = std::make_unique<dds::Publisher>(*participant_, std::move(pub));
}

DdsBridge::DdsBridge(const DdsConfig& cfg, std::array<HandTopics, 2> hands, int publisher_priority,
                     std::string urdf) {
  participant_ = std::make_unique<dds::Participant>(participant_config(cfg));
  dds::PublisherConfig first = publisher_config(cfg, hands[0].joint_names, publisher_priority);
  first.side = hand::side_name(hands[0].side);
  first.hand_links = std::move(hands[0].links);
  first.robot_description = std::move(urdf);
  publisher_ = std::make_unique<dds::Publisher>(*participant_, std::move(first));
  dds::PublisherConfig second = publisher_config(cfg, hands[1].joint_names, publisher_priority);
  second.side = hand::side_name(hands[1].side);
  second.hand_links = std::move(hands[1].links);
  second.shared_topics = false;
  second_publisher_ = std::make_unique<dds::Publisher>(*participant_, std::move(second));
  second_ = std::make_unique<HandSink>(*second_publisher_);
}

DdsBridge::~DdsBridge() {
  if (publisher_) publisher_->stop();
  if (second_publisher_) second_publisher_->stop();
}

void DdsBridge::push(const HandStateRecord& state) noexcept {
  to_samples(state, hand_, force_, contacts_);
  (void)publisher_->try_publish(hand_);
  (void)publisher_->try_publish(force_);
  (void)publisher_->try_publish(contacts_);
}

void DdsBridge::push(const GloveInput& in) noexcept {
  dds::GloveRawSample g;
  glove_sample(in, g);
  (void)publisher_->try_publish(g);
}

void HandSink::push(const HandStateRecord& state) noexcept {
  to_samples(state, hand_, force_, contacts_);
  (void)publisher_.try_publish(hand_);
  (void)publisher_.try_publish(force_);
  (void)publisher_.try_publish(contacts_);
}

void HandSink::push(const GloveInput& in) noexcept {
  dds::GloveRawSample g;
  glove_sample(in, g);
  (void)publisher_.try_publish(g);
}

}  // namespace hapticd::daemon
