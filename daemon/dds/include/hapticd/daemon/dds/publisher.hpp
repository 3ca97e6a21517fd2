// The DDS publisher: a thread that owns every hapticd writer (and the ROS 2 mirrors) and drains
// the preallocated rings the daemon's threads try-push into. The real-time side never waits,
// never allocates, never touches DDS: try_publish() copies into a ring and rings a doorbell.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/samples.hpp"
#include "hapticd/hand_model/links.hpp"

namespace hapticd::daemon::dds {

struct PublisherConfig {
  /// Names of the kJoints joints in hand_model order (hand::joint_name()), sent in every
  /// hand_state and joint_states sample. Empty names are rejected.
  std::array<std::string, kJoints> joint_names;
  /// frame_id of the ROS mirrors' headers.
  std::string world_frame = "world";
  /// Also publish rt/hapticd/joint_states, wrist_pose, wrist_wrench, markers, scene_markers and,
  /// with hand_links below, rt/robot_description, rt/tf and rt/tf_static.
  bool ros_mirrors = true;
  /// The hand's link tree (hand::hand_links of the geometry the daemon poses) and its URDF. With
  /// links: rt/robot_description (the URDF, latched), rt/tf_static (the fixed links, latched,
  /// written once at construction) and rt/tf (the wrist in world_frame from the hand sample's
  /// wrist pose, and every moving link from its joint angles). Its joint names must be the
  /// joint_names above (checked: DdsError otherwise). The robot description only with
  /// shared_topics; a two-hand daemon's second hand has its own rt/tf and rt/tf_static writers
  /// for its own (side-prefixed) frames, and the first hand's robot_description is both hands'.
  hand::HandLinks hand_links;
  std::string robot_description;
  /// rt/tf at most once per tf_period of the hand samples' tick times (100 Hz).
  std::chrono::milliseconds tf_period{10};
  /// rt/hapticd/markers at most once per markers_period of the contacts' tick times (30 Hz).
  std::chrono::milliseconds markers_period{33};
  /// The publisher thread wakes at least this often even without data (status of stop()).
  std::chrono::milliseconds idle_wakeup{50};
  /// A two-hand daemon's hand ("left" or "right"): its per-hand topics (glove_raw, hand_state,
  /// force_command, contacts, joint_states, wrist_pose, wrist_wrench, markers) are keyed by it
  /// (side_topic: hapticd/left/hand_state, rt/hapticd/left/joint_states). Empty: the one-hand
  /// names.
  std::string side;
  /// Also the daemon's shared topics (diagnostics, status, scene, fault, scene_markers, and with
  /// hand_links the robot description): false for the second hand's publisher of a
  /// two-hand daemon, whose first publisher has them (publish_status and the like then return
  /// false, and diagnostics samples are not taken).
  bool shared_topics = true;
  /// SCHED_FIFO priority for the publisher thread (below the servo's), 0 = normal scheduling.
  /// On a loaded machine a normal-priority publisher can be starved long enough for the 64-slot
  /// rings to fill (docs/BENCHMARKS.md, "DDS"). Refusal is not an error: see start().
  int sched_fifo_priority = 0;
};

/// The daemon's current state for hapticd/status (control thread, on change).
struct DaemonStatus {
  std::string state;  ///< "starting", "running", "stale", "stopping"
  std::string version;
  bool calibrated = false;
  std::string calibration_file;
  std::string scene_file;
  bool forces_enabled = false;
  bool stale = false;
  std::uint8_t glove_sensor_count = 0;
  std::uint64_t uptime_ns = 0;
  std::string glove_hand;     ///< "right", "left" or "" (not connected yet, or it did not say)
  std::string glove_info;     ///< the glove's ?i reply
  std::string glove_version;  ///< its ?V reply
  std::string announcement;   ///< the last change of level, scale or scene, in words
};

/// One fault episode for hapticd/fault (idl: hapticd::msg::FaultEvent), control thread.
struct FaultEvent {
  std::uint64_t seq = 0;
  std::string reason;
  std::string input;  ///< "glove", "wrist" or "tick"
  std::uint64_t last_input_time_ns = 0;
  std::uint64_t fault_time_ns = 0;
  std::uint64_t latch_tick_ns = 0;
  std::uint64_t zero_tick_ns = 0;
  double last_record_to_zero_ms = 0.0;
  double latch_to_zero_ms = 0.0;
  double bound_ms = 0.0;
  bool within_bound = false;
  double force_before_n = 0.0;
  std::uint64_t dropped = 0;
  std::string hand;  ///< "right" / "left" with two hands, "" with one
};

/// One object of hapticd/scene (idl: hapticd::msg::SceneObject), as the control thread fills it.
struct SceneObjectView {
  std::int32_t id = 0;  ///< object_index in hapticd/contacts
  std::string name;
  Vec3 position_m{};
  std::array<double, 4> orientation_xyzw{0.0, 0.0, 0.0, 1.0};
  double stiffness_n_per_m = 0.0;
  double damping_n_s_per_m = 0.0;
  double friction = 0.0;
  std::array<float, 4> colour_rgba{1.0F, 1.0F, 1.0F, 1.0F};
  Vec3 world_min_m{};
  Vec3 world_max_m{};
  std::vector<float> vertices_m;         ///< x, y, z per vertex, object frame
  std::vector<std::uint32_t> triangles;  ///< three indices per triangle
  std::uint32_t touch_triangles = 0;     ///< of the touch world's mesh
  bool decimated = false;
};

/// The scene in force for hapticd/scene: no objects = no scene.
struct SceneDescription {
  std::string name;
  std::string source_file;
  std::uint32_t triangle_budget = 0;
  std::vector<SceneObjectView> objects;
};

/// Counters of one topic's path (ring -> writer).
struct TopicCounters {
  std::uint64_t pushed = 0;        ///< accepted by try_publish
  std::uint64_t dropped = 0;       ///< refused: ring full (drop-newest)
  std::uint64_t written = 0;       ///< written to DDS
  std::uint64_t write_errors = 0;  ///< dds_write failed
};

struct PublisherStats {
  TopicCounters glove_raw, hand_state, force_command, contacts, diagnostics;
  std::uint64_t tf_written = 0;       ///< rt/tf samples written
  std::uint64_t markers_written = 0;  ///< rt/hapticd/markers samples written
};

class Publisher {
 public:
  // Ring sizes (power of two): 64 ticks = 64 ms of backlog at 1 kHz.
  static constexpr std::size_t kStateRing = 64;
  static constexpr std::size_t kGloveRing = 32;
  static constexpr std::size_t kDiagnosticsRing = 4;

  /// Creates the topics and writers (throws DdsError naming what failed). Does not start the
  /// thread: call start().
  Publisher(const Participant& participant, PublisherConfig config);
  ~Publisher();  ///< stop()s
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  /// Starts the publisher thread (idempotent). Returns an empty string, or why the requested
  /// SCHED_FIFO priority was not granted (the thread then runs with normal scheduling).
  std::string start();
  /// Drains what is queued, then joins the thread (idempotent).
  void stop();

  // ---- real-time side: wait-free, no allocation, noexcept; one producer thread per kind ----
  bool try_publish(const HandStateSample& sample) noexcept;        ///< servo thread
  bool try_publish(const ForceCommandSample& sample) noexcept;     ///< servo thread
  bool try_publish(const ContactsSample& sample) noexcept;         ///< servo thread
  bool try_publish(const LoopDiagnosticsSample& sample) noexcept;  ///< one thread, ~1 Hz
  bool try_publish(const GloveRawSample& sample) noexcept;         ///< acquisition thread

  // ---- non-real-time side --------------------------------------------------------------------
  /// Writes hapticd/status now (reliable, transient-local). Control thread; may block up to the
  /// reliable max-blocking time. Returns false when the write failed.
  bool publish_status(const DaemonStatus& status);

  /// Writes hapticd/scene now (reliable, transient-local, keep-last 1: a late joiner gets it at
  /// once). Control thread, never the servo thread; may block up to the reliable max-blocking
  /// time. Returns false when the write failed (or the scene is too large for the wire types).
  bool publish_scene(const SceneDescription& scene);

  /// Writes one hapticd/fault event now (reliable, keep-last 256). Control thread, never the
  /// servo thread; may block up to the reliable max-blocking time. False when the write failed.
  bool publish_fault(const FaultEvent& event);

  /// Counters (any thread; each counter is read atomically, the set is not a snapshot).
  [[nodiscard]] PublisherStats stats() const noexcept;

 private:
  struct Impl;
  void run() noexcept;
  std::size_t drain() noexcept;

  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

/// CLOCK_MONOTONIC now, ns (the clock of every *_time_ns field).
std::uint64_t monotonic_now_ns() noexcept;

}  // namespace hapticd::daemon::dds
