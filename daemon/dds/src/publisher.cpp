#include "hapticd/daemon/dds/publisher.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <condition_variable>
#include <cstring>
#include <limits>
#include <mutex>
#include <optional>
#include <semaphore>
#include <thread>
#include <vector>

#include "convert.hpp"
#include "hapticd/daemon/dds/spsc_ring.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "rviz.hpp"

namespace hapticd::daemon::dds {

std::uint64_t monotonic_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

namespace {

std::uint64_t realtime_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

struct AtomicCounters {
  std::atomic<std::uint64_t> written{0};
  std::atomic<std::uint64_t> write_errors{0};
  void count(dds_return_t rc) noexcept {
    auto& c = rc == DDS_RETCODE_OK ? written : write_errors;
    c.store(c.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
};

/// Lets one sample through per period of the samples' own tick times (the first at once).
struct RateGate {
  explicit RateGate(std::chrono::milliseconds period)
      : period_ns(static_cast<std::uint64_t>(
            std::chrono::duration_cast<std::chrono::nanoseconds>(period).count())) {}
  bool due(std::uint64_t tick_ns) noexcept {
    if (passed && tick_ns - last_ns < period_ns) return false;
    passed = true;
    last_ns = tick_ns;
    return true;
  }
  std::uint64_t period_ns;
  std::uint64_t last_ns = 0;
  bool passed = false;
};

/// A topic and the publisher's one writer on it, both with the topic's QoS (qos_for_topic).
template <class Msg>
struct TopicWriter {
  TopicWriter(const Participant& p, std::string_view name)
      : topic(make_topic<Msg>(p, name)), writer(p, topic, qos_for_topic(name)) {}
  dds_return_t write(const Msg& sample) noexcept { return writer.write(sample); }
  [[nodiscard]] std::uint32_t matched() const noexcept { return writer.matched(); }
  Topic topic;
  Writer<Msg> writer;
};

template <class Ring>
TopicCounters counters(const Ring& ring, const AtomicCounters& c) noexcept {
  return {ring.pushed(), ring.dropped(), c.written.load(std::memory_order_relaxed),
          c.write_errors.load(std::memory_order_relaxed)};
}

}  // namespace

struct Publisher::Impl {
  Impl(const Participant& p, PublisherConfig cfg)
      : config(std::move(cfg)),
        glove_writer(p, side_topic(kGloveRawTopic, config.side)),
        hand_writer(p, side_topic(kHandStateTopic, config.side)),
        force_writer(p, side_topic(kForceCommandTopic, config.side)),
        contacts_writer(p, side_topic(kContactsTopic, config.side)) {
    if (config.side != "" && config.side != "left" && config.side != "right") {
      throw DdsError("dds publisher: side = '" + config.side + "': must be left, right or empty");
    }
    for (std::size_t i = 0; i < kJoints; ++i) {
      const std::string& n = config.joint_names[i];
      if (n.empty() || n.size() >= sizeof(hand_msg.joint_names[0])) {
        throw DdsError("dds publisher: joint_names[" + std::to_string(i) + "] = '" + n +
                       "': must be 1.." + std::to_string(sizeof(hand_msg.joint_names[0]) - 1) +
                       " characters");
      }
      std::memcpy(hand_msg.joint_names[i], n.c_str(), n.size() + 1);
      joint_name_ptrs[i] = text_view(config.joint_names[i]);
    }
    if (config.shared_topics) {
      diagnostics_writer.emplace(p, kDiagnosticsTopic);
      status_writer.emplace(p, kStatusTopic);
      scene_writer.emplace(p, kSceneTopic);
      fault_writer.emplace(p, kFaultTopic);
    }
    if (config.ros_mirrors) {
      ros_joints_writer.emplace(p, side_topic(kRosJointStatesTopic, config.side));
      ros_pose_writer.emplace(p, side_topic(kRosWristPoseTopic, config.side));
      ros_wrench_writer.emplace(p, side_topic(kRosWristWrenchTopic, config.side));
    }
    RosViews::init(ros, joint_name_ptrs, config.world_frame);
    if (config.ros_mirrors) {
      markers_writer.emplace(p, side_topic(kRosMarkersTopic, config.side));
      marker_views = std::make_unique<MarkerViews>(config.world_frame);
    }
    if (config.ros_mirrors && config.shared_topics)
      scene_markers_writer.emplace(p, kRosSceneMarkersTopic);
    if (config.ros_mirrors && !config.hand_links.links.empty()) {
      // Each hand's publisher its own hand's frames on rt/tf and rt/tf_static (a two-hand
      // daemon's are side-prefixed, so the two never write one child frame); the one
      // robot_description (both hands' URDF with two hands) from the shared topics' publisher.
      tf_views =
          std::make_unique<TfViews>(config.hand_links, config.joint_names, config.world_frame);
      tf_writer.emplace(p, kRosTfTopic);
      tf_static_writer.emplace(p, kRosTfStaticTopic);
      // Latched: written once, a late joiner (RViz started later) gets both at once.
      if (config.shared_topics) {
        robot_writer.emplace(p, kRosRobotDescriptionTopic);
        RosStringMsg description{text_view(config.robot_description)};
        if (robot_writer->write(description) != DDS_RETCODE_OK)
          throw DdsError("dds: write rt/robot_description failed");
      }
      if (tf_static_writer->write(tf_views->fixed(ros_time(realtime_now_ns()))) != DDS_RETCODE_OK)
        throw DdsError("dds: write rt/tf_static failed");
    }
  }

  PublisherConfig config;
  TopicWriter<GloveRawMsg> glove_writer;
  TopicWriter<HandStateMsg> hand_writer;
  TopicWriter<ForceCommandMsg> force_writer;
  TopicWriter<ContactsMsg> contacts_writer;
  // The shared topics (config.shared_topics).
  std::optional<TopicWriter<LoopDiagnosticsMsg>> diagnostics_writer;
  std::optional<TopicWriter<DaemonStatusMsg>> status_writer;
  std::optional<TopicWriter<SceneMsg>> scene_writer;
  std::optional<TopicWriter<FaultEventMsg>> fault_writer;
  // The ROS 2 mirrors (config.ros_mirrors).
  std::optional<TopicWriter<RosJointStateMsg>> ros_joints_writer;
  std::optional<TopicWriter<RosPoseStampedMsg>> ros_pose_writer;
  std::optional<TopicWriter<RosWrenchStampedMsg>> ros_wrench_writer;
  std::optional<TopicWriter<RosStringMsg>> robot_writer;
  std::optional<TopicWriter<RosTfMsg>> tf_writer, tf_static_writer;
  std::optional<TopicWriter<RosMarkerArrayMsg>> markers_writer, scene_markers_writer;
  std::unique_ptr<TfViews> tf_views;
  std::unique_ptr<MarkerViews> marker_views;
  // The latest hand and force samples (publisher thread), for the markers.
  HandStateSample last_hand{};
  ForceCommandSample last_force{};
  std::array<Vec3, kFingers> dorsal{};
  RateGate tf_gate{config.tf_period}, markers_gate{config.markers_period};
  AtomicCounters tf_written, markers_written;

  SpscRing<GloveRawSample, kGloveRing> glove_ring;
  SpscRing<HandStateSample, kStateRing> hand_ring;
  SpscRing<ForceCommandSample, kStateRing> force_ring;
  SpscRing<ContactsSample, kStateRing> contacts_ring;
  SpscRing<LoopDiagnosticsSample, kDiagnosticsRing> diagnostics_ring;
  AtomicCounters glove_c, hand_c, force_c, contacts_c, diagnostics_c;

  std::atomic<bool> doorbell{false};
  std::binary_semaphore bell{0};

  void ring_doorbell() noexcept {
    // At most one release per acquire: only the false -> true transition releases, and only the
    // consumer, after acquiring, resets the flag (so the binary semaphore never exceeds 1).
    if (!doorbell.exchange(true, std::memory_order_acq_rel)) bell.release();
  }
  /// The real-time side of every try_publish: `s` copied into `ring` (wait-free, no allocation)
  /// and, when it went in, the doorbell rung; false when the ring was full (counted as dropped).
  template <class T, std::size_t C>
  bool push(SpscRing<T, C>& ring, const T& s) noexcept {
    const bool ok = ring.try_push(s);
    if (ok) ring_doorbell();
    return ok;
  }

  // Publisher-thread scratch: the DDS samples, filled in place (no allocation per write).
  std::array<char*, kJoints> joint_name_ptrs{};
  GloveRawMsg glove_msg{};
  HandStateMsg hand_msg{};
  ForceCommandMsg force_msg{};
  ContactsMsg contacts_msg{};
  LoopDiagnosticsMsg diagnostics_msg{};
  RosViews ros{};
  std::uint64_t status_seq = 0;
  std::uint64_t scene_seq = 0;

  // The scene's meshes for RViz (rt/hapticd/scene_markers) are written by a thread of their own:
  // the MarkerArray of a 100k-triangle scene is megabytes, which Cyclone serialises by growing its
  // buffer step by step (seconds under a sanitizer). Neither the daemon's start nor a load_scene
  // command waits for it; a newer scene replaces one not yet written; and it is written only once
  // a reader has matched (transient-local keeps it for later ones).
  std::mutex scene_markers_mu;
  std::condition_variable scene_markers_cv;
  std::optional<SceneDescription> scene_markers_pending;
  bool scene_markers_stop = false;
  std::thread scene_markers_thread;

  ~Impl() {
    {
      const std::lock_guard lock(scene_markers_mu);
      scene_markers_stop = true;
    }
    scene_markers_cv.notify_all();
    if (scene_markers_thread.joinable()) scene_markers_thread.join();
  }
  void write_scene_markers(const SceneDescription& s) {
    {
      const std::lock_guard lock(scene_markers_mu);
      scene_markers_pending = s;
    }
    scene_markers_cv.notify_all();
    if (!scene_markers_thread.joinable()) {
      scene_markers_thread = std::thread([this] { scene_markers_loop(); });
      pthread_setname_np(scene_markers_thread.native_handle(), "hapticd-meshes");
    }
  }
  void scene_markers_loop() {
    for (;;) {
      SceneDescription s;
      {
        std::unique_lock lock(scene_markers_mu);
        scene_markers_cv.wait(lock, [this] { return scene_markers_stop || scene_markers_pending; });
        if (scene_markers_stop) return;
        // Serialised only once someone reads it (RViz): a scene no one displays costs nothing,
        // and stopping never waits for a write nobody asked for. A newer scene replaces it.
        while (!scene_markers_stop && scene_markers_writer->matched() == 0)
          scene_markers_cv.wait_for(lock, std::chrono::milliseconds(100));
        if (scene_markers_stop) return;
        s = std::move(*scene_markers_pending);
        scene_markers_pending.reset();
      }
      SceneMarkers markers;
      scene_markers(s, config.world_frame, ros_time(realtime_now_ns()), markers);
      (void)scene_markers_writer->write(markers.msg);
    }
  }
};

Publisher::Publisher(const Participant& participant, PublisherConfig config)
    : impl_(std::make_unique<Impl>(participant, std::move(config))) {}

Publisher::~Publisher() {
  stop();
}

std::string Publisher::start() {
  if (thread_.joinable()) return {};
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
  pthread_setname_np(thread_.native_handle(), "hapticd-pub");
  const int prio = impl_->config.sched_fifo_priority;
  if (prio <= 0) return {};
  sched_param sp{};
  sp.sched_priority = prio;
  const int rc = pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &sp);
  if (rc == 0) return {};
  return "dds publisher: SCHED_FIFO priority " + std::to_string(prio) +
         " not granted: " + std::strerror(rc);
}

void Publisher::stop() {
  if (!thread_.joinable()) return;
  stop_.store(true);
  impl_->ring_doorbell();
  thread_.join();
}

bool Publisher::try_publish(const HandStateSample& s) noexcept {
  return impl_->push(impl_->hand_ring, s);
}
bool Publisher::try_publish(const ForceCommandSample& s) noexcept {
  return impl_->push(impl_->force_ring, s);
}
bool Publisher::try_publish(const ContactsSample& s) noexcept {
  return impl_->push(impl_->contacts_ring, s);
}
bool Publisher::try_publish(const LoopDiagnosticsSample& s) noexcept {
  return impl_->diagnostics_writer && impl_->push(impl_->diagnostics_ring, s);
}
bool Publisher::try_publish(const GloveRawSample& s) noexcept {
  return impl_->push(impl_->glove_ring, s);
}

void Publisher::run() noexcept {
  Impl& m = *impl_;
  while (!stop_.load(std::memory_order_acquire)) {
    if (m.bell.try_acquire_for(m.config.idle_wakeup)) {
      m.doorbell.exchange(false, std::memory_order_acq_rel);
    }
    drain();
  }
  drain();
}

namespace {

/// Takes every sample out of `ring` and writes it: converted into `msg`, stamped, written, the
/// write counted; then `mirror(sample)` (the ROS 2 views of it, if any).
template <class T, std::size_t C, class Msg, class Writer, class Counter, class Mirror>
std::size_t drain_ring(SpscRing<T, C>& ring, Msg& msg, Writer& writer, Counter& counter,
                       Mirror&& mirror) {
  std::size_t n = 0;
  T sample;
  while (ring.try_pop(sample)) {
    to_msg(sample, msg);
    msg.publish_time_ns = monotonic_now_ns();
    counter.count(writer.write(msg));
    mirror(sample);
    ++n;
  }
  return n;
}

/// The control thread's writes (status, fault): `s` converted into a message of its own, stamped
/// with `seq` and now, written at once; true when DDS took it.
template <class Msg, class Sample>
bool write_now(TopicWriter<Msg>& writer, const Sample& s, std::uint64_t seq) {
  Msg msg{};
  to_msg(s, msg);
  msg.seq = seq;
  msg.publish_time_ns = monotonic_now_ns();
  return writer.write(msg) == DDS_RETCODE_OK;
}

/// rt/tf from a hand sample, at most once per tf_period of tick time.
template <class Impl>
void publish_tf(Impl& m, const HandStateSample& hand,
                builtin_interfaces_msg_dds__Time_ stamp) noexcept {
  if (!m.tf_views || !m.tf_gate.due(hand.tick_time_ns)) return;
  m.tf_written.count(m.tf_writer->write(m.tf_views->moving(hand, stamp)));
  // The back of each distal phalanx in the world: where a tension arrow points.
  const auto& poses = m.tf_views->world_poses();
  for (std::size_t f = 0; f < kFingers; ++f) {
    const Eigen::Vector3d d = poses[m.config.hand_links.phalanx_link[f * 3 + 2]].linear() *
                              Eigen::Vector3d(0.0, 0.0, -1.0);
    m.dorsal[f] = {d.x(), d.y(), d.z()};
  }
}

/// rt/hapticd/markers from a contacts sample and the latest hand and force, at most once per
/// markers_period of tick time.
template <class Impl>
void publish_markers(Impl& m, const ContactsSample& contacts,
                     builtin_interfaces_msg_dds__Time_ stamp) noexcept {
  if (!m.marker_views || !m.markers_gate.due(contacts.tick_time_ns)) return;
  m.markers_written.count(m.markers_writer->write(
      m.marker_views->fill(contacts, m.last_hand, m.last_force, m.dorsal, stamp)));
}

}  // namespace

std::size_t Publisher::drain() noexcept {
  Impl& m = *impl_;
  std::size_t n = 0;
  const std::uint64_t mono_now = monotonic_now_ns();
  const std::uint64_t real_now = realtime_now_ns();
  // ROS stamps are wall-clock time: the monotonic tick time moved to CLOCK_REALTIME.
  const auto ros_time = [&](std::uint64_t mono_ns) {
    return real_now - (mono_now > mono_ns ? mono_now - mono_ns : 0);
  };

  const auto none = [](const auto&) {};
  n += drain_ring(m.glove_ring, m.glove_msg, m.glove_writer, m.glove_c, none);
  n += drain_ring(m.hand_ring, m.hand_msg, m.hand_writer, m.hand_c,
                  [&](const HandStateSample& hand) {
                    if (m.ros_joints_writer) {
                      RosViews::fill(m.ros, hand, ros_time(hand.tick_time_ns));
                      m.ros_joints_writer->write(m.ros.joints);
                      m.ros_pose_writer->write(m.ros.pose);
                    }
                    m.last_hand = hand;
                    publish_tf(m, hand, dds::ros_time(ros_time(hand.tick_time_ns)));
                  });
  n += drain_ring(m.force_ring, m.force_msg, m.force_writer, m.force_c,
                  [&](const ForceCommandSample& force) {
                    if (m.ros_wrench_writer) {
                      RosViews::fill(m.ros, force, ros_time(force.tick_time_ns));
                      m.ros_wrench_writer->write(m.ros.wrench);
                    }
                    m.last_force = force;
                  });
  n += drain_ring(m.contacts_ring, m.contacts_msg, m.contacts_writer, m.contacts_c,
                  [&](const ContactsSample& contacts) {
                    publish_markers(m, contacts, dds::ros_time(ros_time(contacts.tick_time_ns)));
                  });
  LoopDiagnosticsSample diagnostics;
  while (m.diagnostics_ring.try_pop(diagnostics)) {
    to_msg(diagnostics, m.diagnostics_msg);
    m.diagnostics_msg.publish_time_ns = monotonic_now_ns();
    m.diagnostics_msg.publish_drops = m.glove_ring.dropped() + m.hand_ring.dropped() +
                                      m.force_ring.dropped() + m.contacts_ring.dropped() +
                                      m.diagnostics_ring.dropped();
    m.diagnostics_c.count(m.diagnostics_writer->write(m.diagnostics_msg));
    ++n;
  }
  return n;
}

bool Publisher::publish_status(const DaemonStatus& s) {
  Impl& m = *impl_;
  return m.status_writer && write_now(*m.status_writer, s, ++m.status_seq);
}

bool Publisher::publish_scene(const SceneDescription& s) {
  Impl& m = *impl_;
  if (!m.scene_writer) return false;
  constexpr std::size_t kMaxSeq = std::numeric_limits<std::uint32_t>::max() / 4;
  if (s.objects.size() > kMaxSeq) return false;
  // The sequences point into `s` (no copy): the message lives only for the write below.
  std::vector<hapticd_msg_SceneObject> objects(s.objects.size());
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    const SceneObjectView& o = s.objects[i];
    if (o.vertices_m.size() > kMaxSeq || o.triangles.size() > kMaxSeq) return false;
    hapticd_msg_SceneObject& w = objects[i];
    w.id = o.id;
    w.name = text_view(o.name);
    w.pose.position_m = {o.position_m[0], o.position_m[1], o.position_m[2]};
    w.pose.orientation = {o.orientation_xyzw[0], o.orientation_xyzw[1], o.orientation_xyzw[2],
                          o.orientation_xyzw[3]};
    w.material.stiffness_n_per_m = o.stiffness_n_per_m;
    w.material.damping_n_s_per_m = o.damping_n_s_per_m;
    w.material.friction = o.friction;
    std::copy(o.colour_rgba.begin(), o.colour_rgba.end(), w.material.colour_rgba);
    w.world_min_m = {o.world_min_m[0], o.world_min_m[1], o.world_min_m[2]};
    w.world_max_m = {o.world_max_m[0], o.world_max_m[1], o.world_max_m[2]};
    w.mesh.vertices_m._length = w.mesh.vertices_m._maximum =
        static_cast<std::uint32_t>(o.vertices_m.size());
    w.mesh.vertices_m._buffer = const_cast<float*>(o.vertices_m.data());
    w.mesh.vertices_m._release = false;
    w.mesh.triangles._length = w.mesh.triangles._maximum =
        static_cast<std::uint32_t>(o.triangles.size());
    w.mesh.triangles._buffer = const_cast<std::uint32_t*>(o.triangles.data());
    w.mesh.triangles._release = false;
    w.mesh.touch_triangles = o.touch_triangles;
    w.mesh.decimated = o.decimated;
  }
  SceneMsg msg{};
  msg.seq = ++m.scene_seq;
  msg.publish_time_ns = monotonic_now_ns();
  msg.name = text_view(s.name);
  msg.source_file = text_view(s.source_file);
  msg.triangle_budget = s.triangle_budget;
  msg.objects._length = msg.objects._maximum = static_cast<std::uint32_t>(objects.size());
  msg.objects._buffer = objects.data();
  msg.objects._release = false;
  const bool ok = m.scene_writer->write(msg) == DDS_RETCODE_OK;
  // The same meshes for RViz (latched, like the scene), written off this thread (Impl).
  if (m.scene_markers_writer) m.write_scene_markers(s);
  return ok;
}

bool Publisher::publish_fault(const FaultEvent& e) {
  Impl& m = *impl_;
  return m.fault_writer && write_now(*m.fault_writer, e, e.seq);
}

PublisherStats Publisher::stats() const noexcept {
  const Impl& m = *impl_;
  return {counters(m.glove_ring, m.glove_c),
          counters(m.hand_ring, m.hand_c),
          counters(m.force_ring, m.force_c),
          counters(m.contacts_ring, m.contacts_c),
          counters(m.diagnostics_ring, m.diagnostics_c),
          m.tf_written.written.load(std::memory_order_relaxed),
          m.markers_written.written.load(std::memory_order_relaxed)};
}

}  // namespace hapticd::daemon::dds
