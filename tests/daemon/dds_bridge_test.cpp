// The daemon's conversions into the DDS layer's samples.
#include "dds_bridge.hpp"

#include <dds/dds.h>
#include <gtest/gtest.h>

#include "hapticd/daemon/dds/topics.hpp"

namespace hapticd::daemon {
namespace {

TEST(DdsBridge, TickRecordMapsOntoTheSamples) {
  HandStateRecord r;
  r.seq = 7;
  r.sample_time_ns = 100;
  r.tick_time_ns = 200;
  r.stale = false;
  r.calibrated = true;
  r.sensor_count = 18;
  r.measured_rad[3] = 0.3;
  r.hand.projected_rad[3] = 0.25;
  r.hand.projection_distance_rad = 0.05;
  r.hand.active_constraints = 0b1010;
  r.hand.joints_rad[22] = -0.1;
  r.hand.pose.phalanges_world[14].b_m = {1, 2, 3};
  r.hand.pose.phalanges_world[14].radius_m = 0.008;
  r.hand.pose.phalanges_wrist[14].b_m = {7, 8, 9};  // the wrist frame is not published
  r.hand.pose.fingertips_world_m[4] = {0.1, 0.2, 0.3};
  r.wrist_position_m = {4, 5, 6};
  r.wrist_orientation = Eigen::Quaterniond(0, 0, 0, 1);  // w, x, y, z: 180 degrees about z
  r.force.command.wrist_force_n = {1, -1, 0.5};
  r.force.command.finger_tension_n = {0, 1, 2, 3, 4};
  // Saturated: an actuator's own limit (force::kSatActuator); a ramp or a dropped push is not.
  r.force.command.wrist_flags = force::kSatPassivity;
  r.force.command.finger_flags[2] = force::kSatPeak;
  r.force.command.finger_flags[3] = force::kSatContinuous | force::kSatRamp;
  r.force.command.finger_flags[1] = force::kSatRamp | force::kSatPushDropped;
  r.force.command.finger_flags[4] = force::kSatStiffness;
  r.force.enabled = true;
  r.force.ramp = 0.5;
  r.touch.fingers[1].in_contact = true;
  r.touch.fingers[1].proxy_m = {0.01, 0.02, 0.03};
  r.touch.fingers[1].tracked_m = {0.01, 0.02, 0.028};
  r.touch.fingers[1].contact.point_m = {0.01, 0.02, 0.025};
  r.touch.fingers[1].contact.normal = {0, 0, 1};
  r.touch.fingers[1].contact.object = 3;
  r.touch.fingers[1].contact.segment = 16;
  r.touch.fingers[1].contact.depth_m = 0.002;
  r.touch.fingers[1].stiffness_n_per_m = 400;
  r.touch.fingers[1].damping_n_s_per_m = 0.5;
  r.touch.fingers[0].contact.object = 2;  // a stale contact of a free proxy: no object
  dds::HandStateSample h;
  dds::ForceCommandSample f;
  dds::ContactsSample c;
  to_samples(r, h, f, c);
  EXPECT_EQ(h.seq, 7u);
  EXPECT_EQ(h.sample_time_ns, 100u);
  EXPECT_EQ(h.tick_time_ns, 200u);
  EXPECT_FALSE(h.stale);
  EXPECT_TRUE(h.calibrated);
  EXPECT_EQ(h.sensor_count, 18);
  EXPECT_DOUBLE_EQ(h.sensor_angles_rad[3], 0.3);
  EXPECT_DOUBLE_EQ(h.projected_angles_rad[3], 0.25);
  EXPECT_DOUBLE_EQ(h.projection_distance_rad, 0.05);
  EXPECT_EQ(h.active_constraints, 0b1010u);
  EXPECT_DOUBLE_EQ(h.joint_angles_rad[22], -0.1);
  EXPECT_DOUBLE_EQ(h.phalanges[14].b_m[2], 3.0);
  EXPECT_DOUBLE_EQ(h.phalanges[14].radius_m, 0.008);
  EXPECT_DOUBLE_EQ(h.fingertips_m[4][1], 0.2);
  EXPECT_DOUBLE_EQ(h.wrist_position_m[2], 6.0);
  EXPECT_DOUBLE_EQ(h.wrist_orientation_xyzw[0], 0.0);
  EXPECT_DOUBLE_EQ(h.wrist_orientation_xyzw[2], 1.0);
  EXPECT_DOUBLE_EQ(h.wrist_orientation_xyzw[3], 0.0);
  EXPECT_EQ(f.seq, 7u);
  EXPECT_DOUBLE_EQ(f.wrist_force_n[1], -1.0);
  EXPECT_DOUBLE_EQ(f.finger_tension_n[4], 4.0);
  EXPECT_TRUE(f.wrist_saturated);
  EXPECT_TRUE(f.finger_saturated[2]);
  EXPECT_TRUE(f.finger_saturated[3]);
  EXPECT_FALSE(f.finger_saturated[0]);
  EXPECT_FALSE(f.finger_saturated[1]);
  EXPECT_FALSE(f.finger_saturated[4]);
  EXPECT_TRUE(f.enabled);
  EXPECT_DOUBLE_EQ(f.ramp, 0.5);
  EXPECT_TRUE(c.fingers[1].in_contact);
  EXPECT_FALSE(c.fingers[0].in_contact);
  EXPECT_EQ(c.fingers[1].object_index, 3);
  EXPECT_EQ(c.fingers[0].object_index, -1);
  EXPECT_EQ(c.fingers[1].segment, 16);
  EXPECT_DOUBLE_EQ(c.fingers[1].proxy_m[2], 0.03);
  EXPECT_DOUBLE_EQ(c.fingers[1].tracked_m[2], 0.028);
  EXPECT_DOUBLE_EQ(c.fingers[1].point_m[2], 0.025);
  EXPECT_DOUBLE_EQ(c.fingers[1].normal[2], 1.0);
  EXPECT_DOUBLE_EQ(c.fingers[1].depth_m, 0.002);
  EXPECT_DOUBLE_EQ(c.fingers[1].stiffness_n_per_m, 400.0);
  EXPECT_DOUBLE_EQ(c.fingers[1].damping_n_s_per_m, 0.5);
}

TEST(DdsBridge, DiagnosticsRebinTheLoopHistograms) {
  LoopStats st;
  for (int i = 0; i < 90; ++i)
    st.wakeup_latency.add(42'000);  // 42 us
  for (int i = 0; i < 10; ++i)
    st.wakeup_latency.add(700'000);  // 700 us
  st.compute.add(3'500);
  st.ticks.store(100);
  st.overruns.store(2);
  RtGrant g;
  g.fifo = true;
  g.priority = 80;
  g.memory_locked = true;
  g.cpus = {1, 3};
  const auto d = make_diagnostics(st, g, true, 1'000'000'000, 1000, 1);
  EXPECT_DOUBLE_EQ(d.rate_hz, 1000.0);
  EXPECT_EQ(d.ticks_total, 100u);
  EXPECT_EQ(d.overruns_total, 2u);
  EXPECT_EQ(d.overruns, 1u);
  EXPECT_EQ(d.wakeup_latency.samples, 100u);
  EXPECT_EQ(d.wakeup_latency.p50_ns, 43'000u);
  EXPECT_EQ(d.wakeup_latency.max_ns, 700'000u);
  EXPECT_EQ(d.wakeup_latency.min_ns, 42'000u);
  // 42..43 us falls into the (40, 50] us bin, 700..701 us into (600, 800].
  std::uint64_t in_50 = 0, in_800 = 0;
  for (std::size_t i = 0; i < 32; ++i) {
    if (d.wakeup_latency.upper_edge_ns[i] == 50'000) in_50 = d.wakeup_latency.counts[i];
    if (d.wakeup_latency.upper_edge_ns[i] == 800'000) in_800 = d.wakeup_latency.counts[i];
  }
  EXPECT_EQ(in_50, 90u);
  EXPECT_EQ(in_800, 10u);
  EXPECT_EQ(d.compute_time.samples, 1u);
  EXPECT_TRUE(d.rt_sched_fifo);
  EXPECT_EQ(d.rt_priority, 80);
  EXPECT_TRUE(d.rt_memory_locked);
  EXPECT_EQ(d.rt_cpu_mask, 0b1010u);
  EXPECT_TRUE(d.rt_enforced);
}

}  // namespace
}  // namespace hapticd::daemon

// A two-hand daemon's per-hand topics: the side after "hapticd/", each with the QoS of the topic
// it keys; a one-hand daemon's names as they are.
TEST(DdsBridge, SideKeyedTopicsKeepTheirQos) {
  using namespace hapticd::daemon::dds;
  EXPECT_EQ(side_topic(kRosJointStatesTopic, "left"), "rt/hapticd/left/joint_states");
  EXPECT_EQ(side_topic(kRosJointStatesTopic, "right"), "rt/hapticd/right/joint_states");
  EXPECT_EQ(side_topic(kHandStateTopic, "left"), "hapticd/left/hand_state");
  EXPECT_EQ(side_topic(kContactsTopic, "right"), "hapticd/right/contacts");
  EXPECT_EQ(side_topic(kHandStateTopic, ""), "hapticd/hand_state");
  EXPECT_THROW((void)side_topic("rt/tf", "left"), DdsError);
  for (const auto base :
       {kGloveRawTopic, kHandStateTopic, kForceCommandTopic, kContactsTopic, kRosJointStatesTopic,
        kRosWristPoseTopic, kRosWristWrenchTopic, kRosMarkersTopic}) {
    for (const char* side : {"left", "right"}) {
      const Qos keyed = qos_for_topic(side_topic(base, side));
      const Qos plain = qos_for_topic(base);
      EXPECT_TRUE(dds_qos_equal(keyed.get(), plain.get())) << base << " " << side;
    }
  }
  EXPECT_THROW((void)qos_for_topic("hapticd/left/no_such_topic"), DdsError);
}
