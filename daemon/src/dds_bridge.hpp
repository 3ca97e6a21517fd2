// The daemon's side of the DDS layer (daemon/dds): a participant, the publisher thread that owns
// the writers, and the adapters the servo and acquisition threads push into (never blocking).
#pragma once

#include <array>
#include <memory>
#include <string>

#include "acquisition.hpp"
#include "hand_state.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/publisher.hpp"
#include "hapticd/hand_model/side.hpp"
#include "loop_stats.hpp"
#include "rt.hpp"

namespace hapticd::daemon {

/// Why the daemon must not start with `cfg`'s DDS settings: with dds.security = off and
/// dds.allow_insecure_network = false, a Cyclone config that may reach beyond this host
/// (dds::network_exposure) gives the message naming the interface and the keys; "" otherwise.
/// The start (DdsBridge) and hapticd --check (main.cpp, after check_modules) apply it alike.
std::string insecure_network_refusal(const DdsConfig& cfg);

/// Converts one servo tick into the DDS samples (hand state, force command, contacts).
void to_samples(const HandStateRecord& s, dds::HandStateSample& hand,
                dds::ForceCommandSample& force, dds::ContactsSample& contacts) noexcept;

/// Converts one fault episode the servo timed into its hapticd/fault event (`dropped`: episodes
/// the servo's ring lost so far). An episode that never reached zero (zero_ns 0) is over its bound.
dds::FaultEvent to_fault_event(const FaultEpisode& e, std::uint64_t dropped);

/// Re-bins a loop histogram into the 32 edges of the diagnostics message.
template <std::uint32_t W, std::size_t N>
void to_histogram(const Histogram<W, N>& h, const std::array<std::uint64_t, 32>& edges_ns,
                  dds::HistogramSample& out) noexcept;

/// Diagnostics sample from the loop statistics (ticks/overruns of the window since the last one).
dds::LoopDiagnosticsSample make_diagnostics(const LoopStats& stats, const RtGrant& grant,
                                            bool enforced, std::uint64_t window_ns,
                                            std::uint64_t window_ticks,
                                            std::uint64_t window_overruns);

/// One hand's topics of a two-hand daemon: its side keys them (dds::side_topic), its joint names
/// carry its prefix (rh_, lh_).
struct HandTopics {
  hand::Side side = hand::Side::kRight;
  std::array<std::string, kJointCount> joint_names;
  /// The hand's side-prefixed link tree for its rt/tf and rt/tf_static (none: no TF).
  hand::HandLinks links;
};

/// The second hand's sink of a two-hand daemon: its hand states and glove records onto its own
/// publisher (its side-keyed topics). Servo and acquisition threads, never blocking.
class HandSink final : public StateSink, public RawSink {
 public:
  explicit HandSink(dds::Publisher& publisher) : publisher_(publisher) {}
  void push(const HandStateRecord& state) noexcept override;
  void push(const GloveInput& in) noexcept override;

 private:
  dds::Publisher& publisher_;
  dds::HandStateSample hand_{};
  dds::ForceCommandSample force_{};
  dds::ContactsSample contacts_{};
};

class DdsBridge final : public StateSink, public RawSink {
 public:
  /// Joins the domain and creates the writers (throws DdsError / std::runtime_error).
  /// publisher_priority: SCHED_FIFO priority of the publisher thread, 0 = normal scheduling.
  /// robot: the hand's links and URDF for rt/robot_description and TF (none: no links).
  DdsBridge(const DdsConfig& cfg, const std::array<std::string, kJointCount>& joint_names,
            int publisher_priority, hand::HandLinks links = {}, std::string urdf = {});
  /// A two-hand daemon: each hand's per-hand topics keyed by its side (this object is the first
  /// hand's sink and has the shared topics; second_hand() the second's). Each hand's publisher
  /// writes its own hand's frames on rt/tf and rt/tf_static; the first writes `urdf` (both
  /// hands' URDF) on rt/robot_description (docs/DDS.md, "Two hands").
  DdsBridge(const DdsConfig& cfg, std::array<HandTopics, 2> hands, int publisher_priority,
            std::string urdf = {});
  ~DdsBridge() override;

  /// Starts the publisher threads; returns what real-time request was refused, or "".
  std::string start() {
    std::string refused = publisher_->start();
    if (second_publisher_) {
      const std::string r = second_publisher_->start();
      if (refused.empty()) refused = r;
    }
    return refused;
  }
  void stop() {
    publisher_->stop();
    if (second_publisher_) second_publisher_->stop();
  }
  /// The second hand's sink (null with one hand).
  [[nodiscard]] HandSink* second_hand() noexcept { return second_.get(); }

  /// Servo thread.
  void push(const HandStateRecord& state) noexcept override;
  /// Acquisition thread.
  void push(const GloveInput& in) noexcept override;
  /// Control thread.
  void publish(const dds::LoopDiagnosticsSample& d) noexcept { (void)publisher_->try_publish(d); }
  bool publish_status(const dds::DaemonStatus& s) { return publisher_->publish_status(s); }
  bool publish_scene(const dds::SceneDescription& s) { return publisher_->publish_scene(s); }
  bool publish_fault(const dds::FaultEvent& e) { return publisher_->publish_fault(e); }

  [[nodiscard]] const dds::Participant& participant() const noexcept { return *participant_; }
  [[nodiscard]] dds::PublisherStats stats() const noexcept { return publisher_->stats(); }

 private:
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Publisher> publisher_;
  std::unique_ptr<dds::Publisher> second_publisher_;  ///< two hands: the second hand's topics
  std::unique_ptr<HandSink> second_;
  // Servo-thread scratch (filled in place: no allocation, little stack).
  dds::HandStateSample hand_{};
  dds::ForceCommandSample force_{};
  dds::ContactsSample contacts_{};
};

}  // namespace hapticd::daemon
