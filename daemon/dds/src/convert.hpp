// Sample structs (samples.hpp) -> idlc-generated DDS samples, and the ROS 2 mirror views.
// Publisher-thread code: fills preallocated samples in place, allocates nothing.
#pragma once

#include <array>
#include <cstring>
#include <string>

#include "hapticd/daemon/dds/publisher.hpp"
#include "hapticd/daemon/dds/samples.hpp"
#include "hapticd/daemon/dds/topics.hpp"

namespace hapticd::daemon::dds {

inline void to_msg(const Vec3& v, hapticd_msg_Vector3& out) noexcept {
  out.x = v[0];
  out.y = v[1];
  out.z = v[2];
}

template <class T, std::size_t N>
inline void copy_array(const std::array<T, N>& in, T (&out)[N]) noexcept {
  std::memcpy(out, in.data(), sizeof(out));
}

inline void to_msg(const GloveRawSample& s, GloveRawMsg& m) noexcept {
  m.seq = s.seq;
  m.sample_time_ns = s.sample_time_ns;
  m.sensor_count = s.sensor_count;
  copy_array(s.raw, m.raw);
  m.has_status = s.has_status;
  m.status = s.status;
  m.records = s.records;
  m.dropped_frames = s.dropped_frames;
  m.resyncs = s.resyncs;
  m.reconnects = s.reconnects;
}

// joint_names are set once at construction and left in place.
inline void to_msg(const HandStateSample& s, HandStateMsg& m) noexcept {
  m.seq = s.seq;
  m.sample_time_ns = s.sample_time_ns;
  m.tick_time_ns = s.tick_time_ns;
  m.stale = s.stale;
  m.calibrated = s.calibrated;
  m.sensor_count = s.sensor_count;
  copy_array(s.sensor_angles_rad, m.sensor_angles_rad);
  copy_array(s.projected_angles_rad, m.projected_angles_rad);
  m.projection_distance_rad = s.projection_distance_rad;
  m.active_constraints = s.active_constraints;
  copy_array(s.joint_angles_rad, m.joint_angles_rad);
  for (std::size_t i = 0; i < kPhalanges; ++i) {
    to_msg(s.phalanges[i].a_m, m.phalanges[i].a_m);
    to_msg(s.phalanges[i].b_m, m.phalanges[i].b_m);
    m.phalanges[i].radius_m = s.phalanges[i].radius_m;
  }
  for (std::size_t i = 0; i < kFingers; ++i)
    to_msg(s.fingertips_m[i], m.fingertips_m[i]);
  to_msg(s.wrist_position_m, m.wrist_pose.position_m);
  m.wrist_pose.orientation.x = s.wrist_orientation_xyzw[0];
  m.wrist_pose.orientation.y = s.wrist_orientation_xyzw[1];
  m.wrist_pose.orientation.z = s.wrist_orientation_xyzw[2];
  m.wrist_pose.orientation.w = s.wrist_orientation_xyzw[3];
}

inline void to_msg(const ForceCommandSample& s, ForceCommandMsg& m) noexcept {
  m.seq = s.seq;
  m.tick_time_ns = s.tick_time_ns;
  to_msg(s.wrist_force_n, m.wrist_force_n);
  copy_array(s.finger_tension_n, m.finger_tension_n);
  m.wrist_saturated = s.wrist_saturated;
  copy_array(s.finger_saturated, m.finger_saturated);
  m.enabled = s.enabled;
  m.ramp = s.ramp;
}

inline void to_msg(const ContactsSample& s, ContactsMsg& m) noexcept {
  m.seq = s.seq;
  m.tick_time_ns = s.tick_time_ns;
  for (std::size_t i = 0; i < kFingers; ++i) {
    const FingerContactSample& f = s.fingers[i];
    hapticd_msg_FingerContact& o = m.fingers[i];
    o.in_contact = f.in_contact;
    to_msg(f.proxy_m, o.proxy_m);
    to_msg(f.tracked_m, o.tracked_m);
    to_msg(f.point_m, o.point_m);
    to_msg(f.normal, o.normal);
    o.depth_m = f.depth_m;
    o.object_index = f.object_index;
    o.segment = f.segment;
    o.stiffness_n_per_m = f.stiffness_n_per_m;
    o.damping_n_s_per_m = f.damping_n_s_per_m;
  }
}

inline void to_msg(const HistogramSample& s, hapticd_msg_Histogram& m) noexcept {
  copy_array(s.upper_edge_ns, m.upper_edge_ns);
  copy_array(s.counts, m.counts);
  m.samples = s.samples;
  m.min_ns = s.min_ns;
  m.max_ns = s.max_ns;
  m.mean_ns = s.mean_ns;
  m.p50_ns = s.p50_ns;
  m.p99_ns = s.p99_ns;
}

inline void to_msg(const LoopDiagnosticsSample& s, LoopDiagnosticsMsg& m) noexcept {
  m.seq = s.seq;
  m.window_ns = s.window_ns;
  m.rate_hz = s.rate_hz;
  m.ticks = s.ticks;
  m.overruns = s.overruns;
  m.ticks_total = s.ticks_total;
  m.overruns_total = s.overruns_total;
  to_msg(s.period, m.period);
  to_msg(s.wakeup_latency, m.wakeup_latency);
  to_msg(s.compute_time, m.compute_time);
  m.rt_sched_fifo = s.rt_sched_fifo;
  m.rt_priority = s.rt_priority;
  m.rt_memory_locked = s.rt_memory_locked;
  m.rt_cpu_mask = s.rt_cpu_mask;
  m.rt_enforced = s.rt_enforced;
}

/// A message's string field pointing at `text` (no copy: the message lives only while it is
/// written).
inline char* text_view(const std::string& text) noexcept {
  return const_cast<char*>(text.c_str());
}

// The control thread's messages (seq and publish_time_ns are the writer's): their strings point
// into `s`.
inline void to_msg(const DaemonStatus& s, DaemonStatusMsg& m) noexcept {
  m.state = text_view(s.state);
  m.version = text_view(s.version);
  m.calibrated = s.calibrated;
  m.calibration_file = text_view(s.calibration_file);
  m.scene_file = text_view(s.scene_file);
  m.forces_enabled = s.forces_enabled;
  m.stale = s.stale;
  m.glove_sensor_count = s.glove_sensor_count;
  m.uptime_ns = s.uptime_ns;
  m.glove_hand = text_view(s.glove_hand);
  m.glove_info = text_view(s.glove_info);
  m.glove_version = text_view(s.glove_version);
  m.announcement = text_view(s.announcement);
}

inline void to_msg(const FaultEvent& e, FaultEventMsg& m) noexcept {
  m.reason = text_view(e.reason);
  m.input = text_view(e.input);
  m.last_input_time_ns = e.last_input_time_ns;
  m.fault_time_ns = e.fault_time_ns;
  m.latch_tick_ns = e.latch_tick_ns;
  m.zero_tick_ns = e.zero_tick_ns;
  m.last_record_to_zero_ms = e.last_record_to_zero_ms;
  m.latch_to_zero_ms = e.latch_to_zero_ms;
  m.bound_ms = e.bound_ms;
  m.within_bound = e.within_bound;
  m.force_before_n = e.force_before_n;
  m.dropped = e.dropped;
  m.hand = text_view(e.hand);
}

/// ROS 2 Time_ from nanoseconds since the Unix epoch.
inline builtin_interfaces_msg_dds__Time_ ros_time(std::uint64_t realtime_ns) noexcept {
  return {static_cast<std::int32_t>(realtime_ns / 1'000'000'000ULL),
          static_cast<std::uint32_t>(realtime_ns % 1'000'000'000ULL)};
}

/// The ROS mirror samples; their sequences and strings point into this struct's own arrays and
/// the publisher's strings (no allocation per write).
struct RosViews {
  RosJointStateMsg joints{};
  RosPoseStampedMsg pose{};
  RosWrenchStampedMsg wrench{};
  std::array<double, kJoints> positions{};
  char empty_frame[1] = {0};

  static void init(RosViews& v, std::array<char*, kJoints>& names, const std::string& world) {
    v.joints.header.frame_id = v.empty_frame;
    v.joints.name = {kJoints, kJoints, names.data(), false};
    v.joints.position = {kJoints, kJoints, v.positions.data(), false};
    v.joints.velocity = {0, 0, nullptr, false};
    v.joints.effort = {0, 0, nullptr, false};
    v.pose.header.frame_id = const_cast<char*>(world.c_str());
    v.wrench.header.frame_id = const_cast<char*>(world.c_str());
  }

  static void fill(RosViews& v, const HandStateSample& s, std::uint64_t stamp_ns) noexcept {
    v.joints.header.stamp = ros_time(stamp_ns);
    v.positions = s.joint_angles_rad;
    v.pose.header.stamp = ros_time(stamp_ns);
    v.pose.pose.position = {s.wrist_position_m[0], s.wrist_position_m[1], s.wrist_position_m[2]};
    v.pose.pose.orientation = {s.wrist_orientation_xyzw[0], s.wrist_orientation_xyzw[1],
                               s.wrist_orientation_xyzw[2], s.wrist_orientation_xyzw[3]};
  }

  static void fill(RosViews& v, const ForceCommandSample& s, std::uint64_t stamp_ns) noexcept {
    v.wrench.header.stamp = ros_time(stamp_ns);
    v.wrench.wrench.force = {s.wrist_force_n[0], s.wrist_force_n[1], s.wrist_force_n[2]};
    v.wrench.wrench.torque = {0.0, 0.0, 0.0};
  }
};

}  // namespace hapticd::daemon::dds
