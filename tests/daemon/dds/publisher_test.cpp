// The publisher end to end: samples try-pushed on the "RT" side arrive, converted, on every
// hapticd topic and on the ROS 2 mirrors with the standard type names; status is latched.
#include "hapticd/daemon/dds/publisher.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>

#include "alloc_counter.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "test_domain.hpp"

namespace hapticd::daemon::dds {
namespace {

using namespace std::chrono_literals;

PublisherConfig test_config() {
  PublisherConfig c;
  for (std::size_t i = 0; i < kJoints; ++i)
    c.joint_names[i] = "joint_" + std::to_string(i);
  return c;
}

// Waits for the reader to match a writer, so best-effort volatile samples are not written
// before anyone listens.
template <class T>
bool wait_matched(const Reader<T>& r, std::chrono::milliseconds timeout = 5s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (r.matched() == 0) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

// Takes the first sample that arrives within the timeout.
template <class T, class F>
bool take_one(Reader<T>& r, F&& f, std::chrono::milliseconds timeout = 5s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (r.wait(50ms) && r.take([&](const T& s, const dds_sample_info_t&) { f(s); }, 1) > 0) {
      return true;
    }
  }
  return false;
}

class PublisherTest : public ::testing::Test {
 protected:
  PublisherTest() : participant_({test::test_domain_id(), test::loopback_config(), "pub-test"}) {}
  template <class T>
  Reader<T> reader(std::string_view topic) {
    const Topic t = make_topic<T>(participant_, topic);
    return Reader<T>(participant_, t, qos_for_topic(topic));
  }
  Participant participant_;
};

TEST_F(PublisherTest, RosMirrorsUseTheStandardTypeNames) {
  EXPECT_STREQ(descriptor<RosJointStateMsg>()->m_typename, "sensor_msgs::msg::dds_::JointState_");
  EXPECT_STREQ(descriptor<RosPoseStampedMsg>()->m_typename,
               "geometry_msgs::msg::dds_::PoseStamped_");
  EXPECT_STREQ(descriptor<RosWrenchStampedMsg>()->m_typename,
               "geometry_msgs::msg::dds_::WrenchStamped_");
  EXPECT_STREQ(descriptor<RosStringMsg>()->m_typename, "std_msgs::msg::dds_::String_");
  EXPECT_STREQ(descriptor<RosTfMsg>()->m_typename, "tf2_msgs::msg::dds_::TFMessage_");
  EXPECT_STREQ(descriptor<RosMarkerArrayMsg>()->m_typename,
               "visualization_msgs::msg::dds_::MarkerArray_");
  EXPECT_EQ(descriptor<RosTfMsg>()->m_nkeys, 0U);
  EXPECT_EQ(descriptor<RosMarkerArrayMsg>()->m_nkeys, 0U);
  EXPECT_EQ(descriptor<RosJointStateMsg>()->m_nkeys, 0U);
  EXPECT_EQ(descriptor<RosPoseStampedMsg>()->m_nkeys, 0U);
  EXPECT_EQ(descriptor<RosWrenchStampedMsg>()->m_nkeys, 0U);
  // The high-rate hapticd types are flat (no pointers): fixed-size in Cyclone's sense, except
  // hand_state whose bounded joint-name strings are inline char arrays.
  EXPECT_TRUE(descriptor<GloveRawMsg>()->m_flagset & DDS_TOPIC_FIXED_SIZE);
  EXPECT_TRUE(descriptor<ForceCommandMsg>()->m_flagset & DDS_TOPIC_FIXED_SIZE);
  EXPECT_TRUE(descriptor<ContactsMsg>()->m_flagset & DDS_TOPIC_FIXED_SIZE);
  EXPECT_TRUE(descriptor<LoopDiagnosticsMsg>()->m_flagset & DDS_TOPIC_FIXED_SIZE);
  EXPECT_THROW(qos_for_topic("hapticd/nope"), DdsError);
}

TEST_F(PublisherTest, EveryTopicArrivesConverted) {
  Publisher pub(participant_, test_config());
  auto hand_r = reader<HandStateMsg>(kHandStateTopic);
  auto glove_r = reader<GloveRawMsg>(kGloveRawTopic);
  auto force_r = reader<ForceCommandMsg>(kForceCommandTopic);
  auto contacts_r = reader<ContactsMsg>(kContactsTopic);
  auto diag_r = reader<LoopDiagnosticsMsg>(kDiagnosticsTopic);
  auto joints_r = reader<RosJointStateMsg>(kRosJointStatesTopic);
  auto pose_r = reader<RosPoseStampedMsg>(kRosWristPoseTopic);
  auto wrench_r = reader<RosWrenchStampedMsg>(kRosWristWrenchTopic);
  ASSERT_TRUE(wait_matched(hand_r) && wait_matched(glove_r) && wait_matched(force_r) &&
              wait_matched(contacts_r) && wait_matched(diag_r) && wait_matched(joints_r) &&
              wait_matched(pose_r) && wait_matched(wrench_r));
  pub.start();

  HandStateSample hand{};
  hand.seq = 42;
  hand.tick_time_ns = monotonic_now_ns();
  hand.sample_time_ns = hand.tick_time_ns - 1000;
  hand.calibrated = true;
  hand.sensor_count = 18;
  for (std::size_t i = 0; i < kJoints; ++i)
    hand.joint_angles_rad[i] = 0.01 * double(i + 1);
  hand.sensor_angles_rad[5] = 0.5;
  hand.projected_angles_rad[5] = 0.4;
  hand.projection_distance_rad = 0.1;
  hand.active_constraints = 0b101;
  hand.phalanges[14] = {{1, 2, 3}, {4, 5, 6}, 0.008};
  hand.fingertips_m[4] = {0.1, 0.2, 0.3};
  hand.wrist_position_m = {0.5, -0.25, 1.0};
  hand.wrist_orientation_xyzw = {0.0, 0.0, std::sqrt(0.5), std::sqrt(0.5)};
  GloveRawSample glove{};
  glove.seq = 7;
  glove.sensor_count = 22;
  glove.raw[21] = 4000;
  glove.dropped_frames = 3;
  ForceCommandSample force{};
  force.seq = 43;
  force.tick_time_ns = hand.tick_time_ns;
  force.wrist_force_n = {1.5, -2.0, 0.25};
  force.finger_tension_n = {0.1, 0.2, 0.3, 0.4, 0.5};
  force.finger_saturated[2] = true;
  force.enabled = true;
  force.ramp = 0.5;
  ContactsSample contacts{};
  contacts.seq = 44;
  contacts.fingers[1].in_contact = true;
  contacts.fingers[1].depth_m = 0.002;
  contacts.fingers[1].object_index = 3;
  contacts.fingers[1].normal = {0, 0, 1};
  LoopDiagnosticsSample diag{};
  diag.seq = 1;
  diag.rate_hz = 1000;
  diag.overruns_total = 2;
  diag.wakeup_latency.p99_ns = 270'000;
  diag.rt_priority = 80;

  {
    const hapticd::test::ThreadAllocationScope no_alloc;
    EXPECT_TRUE(pub.try_publish(hand));
    EXPECT_TRUE(pub.try_publish(glove));
    EXPECT_TRUE(pub.try_publish(force));
    EXPECT_TRUE(pub.try_publish(contacts));
    EXPECT_TRUE(pub.try_publish(diag));
    EXPECT_EQ(no_alloc.count(), 0U) << "try_publish allocated";
  }

  EXPECT_TRUE(take_one(hand_r, [&](const HandStateMsg& m) {
    EXPECT_EQ(m.seq, 42U);
    EXPECT_EQ(m.sample_time_ns, hand.sample_time_ns);
    EXPECT_GE(m.publish_time_ns, hand.tick_time_ns);
    EXPECT_TRUE(m.calibrated);
    EXPECT_FALSE(m.stale);
    EXPECT_EQ(m.sensor_count, 18);
    EXPECT_STREQ(m.joint_names[0], "joint_0");
    EXPECT_STREQ(m.joint_names[22], "joint_22");
    EXPECT_DOUBLE_EQ(m.joint_angles_rad[22], 0.23);
    EXPECT_DOUBLE_EQ(m.sensor_angles_rad[5], 0.5);
    EXPECT_DOUBLE_EQ(m.projected_angles_rad[5], 0.4);
    EXPECT_DOUBLE_EQ(m.projection_distance_rad, 0.1);
    EXPECT_EQ(m.active_constraints, 0b101U);
    EXPECT_DOUBLE_EQ(m.phalanges[14].b_m.z, 6.0);
    EXPECT_DOUBLE_EQ(m.phalanges[14].radius_m, 0.008);
    EXPECT_DOUBLE_EQ(m.fingertips_m[4].y, 0.2);
    EXPECT_DOUBLE_EQ(m.wrist_pose.position_m.y, -0.25);
    EXPECT_DOUBLE_EQ(m.wrist_pose.orientation.w, std::sqrt(0.5));
  }));
  EXPECT_TRUE(take_one(glove_r, [&](const GloveRawMsg& m) {
    EXPECT_EQ(m.seq, 7U);
    EXPECT_EQ(m.sensor_count, 22);
    EXPECT_EQ(m.raw[21], 4000);
    EXPECT_EQ(m.dropped_frames, 3U);
  }));
  EXPECT_TRUE(take_one(force_r, [&](const ForceCommandMsg& m) {
    EXPECT_EQ(m.seq, 43U);
    EXPECT_DOUBLE_EQ(m.wrist_force_n.y, -2.0);
    EXPECT_DOUBLE_EQ(m.finger_tension_n[4], 0.5);
    EXPECT_TRUE(m.finger_saturated[2]);
    EXPECT_FALSE(m.finger_saturated[1]);
    EXPECT_TRUE(m.enabled);
    EXPECT_DOUBLE_EQ(m.ramp, 0.5);
  }));
  EXPECT_TRUE(take_one(contacts_r, [&](const ContactsMsg& m) {
    EXPECT_EQ(m.seq, 44U);
    EXPECT_TRUE(m.fingers[1].in_contact);
    EXPECT_FALSE(m.fingers[0].in_contact);
    EXPECT_EQ(m.fingers[1].object_index, 3);
    EXPECT_DOUBLE_EQ(m.fingers[1].normal.z, 1.0);
  }));
  EXPECT_TRUE(take_one(diag_r, [&](const LoopDiagnosticsMsg& m) {
    EXPECT_EQ(m.seq, 1U);
    EXPECT_DOUBLE_EQ(m.rate_hz, 1000.0);
    EXPECT_EQ(m.overruns_total, 2U);
    EXPECT_EQ(m.wakeup_latency.p99_ns, 270'000U);
    EXPECT_EQ(m.rt_priority, 80);
    EXPECT_EQ(m.publish_drops, 0U);
  }));
  EXPECT_TRUE(take_one(joints_r, [&](const RosJointStateMsg& m) {
    ASSERT_EQ(m.name._length, kJoints);
    ASSERT_EQ(m.position._length, kJoints);
    EXPECT_EQ(m.velocity._length, 0U);
    EXPECT_EQ(m.effort._length, 0U);
    EXPECT_STREQ(m.name._buffer[3], "joint_3");
    EXPECT_DOUBLE_EQ(m.position._buffer[3], 0.04);
    // Stamp in wall-clock time, within a minute of now.
    const auto now_s = std::chrono::duration_cast<std::chrono::seconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count();
    EXPECT_NEAR(static_cast<double>(m.header.stamp.sec), static_cast<double>(now_s), 60.0);
    EXPECT_LT(m.header.stamp.nanosec, 1'000'000'000U);
  }));
  EXPECT_TRUE(take_one(pose_r, [&](const RosPoseStampedMsg& m) {
    EXPECT_STREQ(m.header.frame_id, "world");
    EXPECT_DOUBLE_EQ(m.pose.position.x, 0.5);
    EXPECT_DOUBLE_EQ(m.pose.orientation.z, std::sqrt(0.5));
    EXPECT_DOUBLE_EQ(m.pose.orientation.w, std::sqrt(0.5));
  }));
  EXPECT_TRUE(take_one(wrench_r, [&](const RosWrenchStampedMsg& m) {
    EXPECT_STREQ(m.header.frame_id, "world");
    EXPECT_DOUBLE_EQ(m.wrench.force.x, 1.5);
    EXPECT_DOUBLE_EQ(m.wrench.force.z, 0.25);
    EXPECT_DOUBLE_EQ(m.wrench.torque.x, 0.0);
  }));
  pub.stop();
  const PublisherStats st = pub.stats();
  EXPECT_EQ(st.hand_state.pushed, 1U);
  EXPECT_EQ(st.hand_state.written, 1U);
  EXPECT_EQ(st.hand_state.write_errors, 0U);
  EXPECT_EQ(st.glove_raw.written, 1U);
  EXPECT_EQ(st.diagnostics.written, 1U);
}

TEST_F(PublisherTest, FullRingDropsNewestAndCountsIt) {
  Publisher pub(participant_, test_config());  // not started: nothing drains
  HandStateSample s{};
  for (std::size_t i = 0; i < Publisher::kStateRing; ++i) {
    s.seq = i;
    EXPECT_TRUE(pub.try_publish(s));
  }
  EXPECT_FALSE(pub.try_publish(s));
  EXPECT_EQ(pub.stats().hand_state.dropped, 1U);
  // The drop count reaches subscribers through diagnostics.publish_drops.
  auto diag_r = reader<LoopDiagnosticsMsg>(kDiagnosticsTopic);
  ASSERT_TRUE(wait_matched(diag_r));
  pub.try_publish(LoopDiagnosticsSample{});
  pub.start();
  EXPECT_TRUE(
      take_one(diag_r, [&](const LoopDiagnosticsMsg& m) { EXPECT_EQ(m.publish_drops, 1U); }));
  pub.stop();
  EXPECT_EQ(pub.stats().hand_state.written, Publisher::kStateRing);
}

TEST_F(PublisherTest, StatusIsLatchedForLateJoiners) {
  Publisher pub(participant_, test_config());
  DaemonStatus st;
  st.state = "running";
  st.calibration_file = "/etc/hapticd/glove.cal";
  st.calibrated = true;
  st.forces_enabled = true;
  st.glove_sensor_count = 22;
  st.glove_hand = "left";
  st.glove_info = "CyberGlove II";
  st.glove_version = "2.1";
  ASSERT_TRUE(pub.publish_status(st));
  st.state = "stale";  // the second one is the current value
  ASSERT_TRUE(pub.publish_status(st));
  auto status_r = reader<DaemonStatusMsg>(kStatusTopic);  // joins after both writes
  EXPECT_TRUE(take_one(status_r, [&](const DaemonStatusMsg& m) {
    EXPECT_STREQ(m.state, "stale");
    EXPECT_EQ(m.seq, 2U);
    EXPECT_STREQ(m.calibration_file, "/etc/hapticd/glove.cal");
    EXPECT_TRUE(m.forces_enabled);
    EXPECT_EQ(m.glove_sensor_count, 22);
    EXPECT_STREQ(m.glove_hand, "left");
    EXPECT_STREQ(m.glove_info, "CyberGlove II");
    EXPECT_STREQ(m.glove_version, "2.1");
  }));
}

TEST_F(PublisherTest, RefusedRealtimePriorityIsReportedNotFatal) {
  PublisherConfig c = test_config();
  c.sched_fifo_priority = 200;  // above SCHED_FIFO's maximum (99): always refused
  Publisher pub(participant_, c);
  const std::string why = pub.start();
  EXPECT_NE(why.find("SCHED_FIFO priority 200 not granted"), std::string::npos) << why;
  HandStateSample s{};
  EXPECT_TRUE(pub.try_publish(s));  // and it still publishes
  pub.stop();
  EXPECT_EQ(pub.stats().hand_state.written, 1U);
}

TEST_F(PublisherTest, BadJointNameIsRejectedAtSetUp) {
  PublisherConfig c = test_config();
  c.joint_names[4] = std::string(40, 'x');
  try {
    Publisher pub(participant_, c);
    FAIL() << "no exception";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("joint_names[4]"), std::string::npos) << e.what();
  }
}

PublisherConfig hand_config() {
  PublisherConfig c;
  for (std::size_t i = 0; i < kJoints; ++i)
    c.joint_names[i] =
        hand::ros_name(hand::joint_name(static_cast<hand::Joint>(i)), hand::Side::kRight);
  c.hand_links = hand::hand_links(hand::HandGeometry::from_hand_size(0.19, 0.085));
  c.robot_description = "<robot name=\"t\"/>";
  return c;
}

TEST_F(PublisherTest, HandLinksWhoseJointsAreNotTheJointStatesAreRefused) {
  PublisherConfig c = hand_config();
  c.joint_names[6] = "index_pip";
  try {
    Publisher pub(participant_, c);
    FAIL() << "no exception";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("joint 6 is 'index_pip' in joint_states but "
                                         "'index_pip_flexion' in the link tree"),
              std::string::npos)
        << e.what();
  }
}

// rt/tf and rt/hapticd/markers follow the samples' tick times (100 Hz, 30 Hz), not the wall
// clock: 40 ticks of 1 ms give tf at 0, 10, 20, 30 ms and markers at 0 and 33 ms.
TEST_F(PublisherTest, TfAndMarkersAtTheirRatesWithEveryMovingLink) {
  const PublisherConfig c = hand_config();
  auto tf_r = reader<RosTfMsg>(kRosTfTopic);
  auto desc_r = reader<RosStringMsg>(kRosRobotDescriptionTopic);
  Publisher pub(participant_, c);
  ASSERT_TRUE(wait_matched(tf_r));
  pub.start();
  for (std::uint64_t t = 0; t < 40; ++t) {
    HandStateSample h{};
    h.tick_time_ns = 1'000'000'000ULL + t * 1'000'000ULL;
    h.wrist_orientation_xyzw = {0.0, 0.0, 0.0, 1.0};
    h.wrist_position_m = {0.1, 0.2, 0.3};
    ContactsSample k{};
    k.tick_time_ns = h.tick_time_ns;
    while (!pub.try_publish(h))
      std::this_thread::sleep_for(1ms);
    while (!pub.try_publish(k))
      std::this_thread::sleep_for(1ms);
  }
  pub.stop();
  EXPECT_EQ(pub.stats().tf_written, 4U);
  EXPECT_EQ(pub.stats().markers_written, 2U);
  std::size_t moving = 0;
  for (const auto& l : c.hand_links.links)
    moving += l.parent >= 0 && l.type != hand::LinkJointType::kFixed ? 1 : 0;
  ASSERT_TRUE(take_one(tf_r, [&](const RosTfMsg& m) {
    ASSERT_EQ(m.transforms._length, moving + 1);  // world -> wrist, then the moving links
    EXPECT_STREQ(m.transforms._buffer[0].header.frame_id, "world");
    EXPECT_STREQ(m.transforms._buffer[0].child_frame_id, "wrist");
    EXPECT_DOUBLE_EQ(m.transforms._buffer[0].transform.translation.z, 0.3);
  }));
  ASSERT_TRUE(take_one(desc_r, [&](const RosStringMsg& m) {
    EXPECT_STREQ(m.data, "<robot name=\"t\"/>");  // latched: read after it was written
  }));
}

}  // namespace
}  // namespace hapticd::daemon::dds
