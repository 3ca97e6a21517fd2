// What the soak's own DDS readers see of the daemon: the sequence counters, the recent hand and
// force history and the latest diagnostics and status (Observations, filled by Subscribers' reader
// threads), and the extra clients a fault adds (ExtraSubscriber).
#pragma once

#include <time.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "soak.hpp"

namespace hapticd::soak::detail {
namespace dds = hapticd::daemon::dds;

/// The monotonic clock (the daemon's tick and sample times are on it too).
inline std::uint64_t now_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

struct SeqCounter {
  bool any = false;
  std::uint64_t last = 0;
  TopicReport r;
  void see(std::uint64_t seq) {
    ++r.received;
    if (any) {
      if (seq > last + 1) {
        ++r.gaps;
        r.lost += seq - last - 1;
      } else if (seq <= last) {
        ++r.out_of_order;
      }
    }
    if (!any || seq > last) last = seq;
    any = true;
  }
};

struct ForcePoint {
  std::uint64_t tick_ns;
  double magnitude_n;  // max of |wrist force| and the finger tensions
  std::uint64_t seq = 0;
  double ramp = 1.0;    // the force stage's enable ramp or what is left of a stop (0..1)
  bool enabled = true;  // forces enabled by command
};

struct HandPoint {
  std::uint64_t tick_ns;
  std::uint64_t sample_ns;  // the glove record in use at that tick
  bool stale;
  std::uint64_t seq = 0;
};

/// One hapticd/fault event: the daemon's own timing of a fault episode.
struct DaemonFault {
  std::uint64_t seq = 0;
  std::string reason, input;
  std::uint64_t last_input_ns = 0, latch_ns = 0, zero_ns = 0;
  double last_record_to_zero_ms = 0.0, latch_to_zero_ms = 0.0, bound_ms = 0.0;
  bool within_bound = false;
  double force_before_n = 0.0;
  std::uint64_t dropped = 0;
};

struct StaleEpisode {
  std::uint64_t start_tick_ns = 0;
  bool evaluated = false;
};

/// What the reader threads record of one hand (its hand_state, force_command and glove_raw; a
/// two-hand daemon's side-keyed topics, docs/DDS.md "Two hands").
struct HandObservations {
  // hand_state
  SeqCounter hand_seq;
  std::uint64_t last_hand_arrival_ns = 0;
  bool stale = false;
  bool calibrated = false;
  std::uint64_t uncalibrated_since_ns = 0;  // last time an uncalibrated state arrived
  std::vector<StaleEpisode> episodes;
  std::uint64_t watch_after_ns = 0;  // recovery watch: first fresh state sampled after this
  std::uint64_t watch_hit_tick_ns = 0;
  std::uint64_t nan_samples = 0;
  // The daemon's hand_state writer (the first one seen), and samples from any other: a second
  // hapticd on the soak's domain, whose states must not count as this daemon's.
  dds_instance_handle_t hand_writer = 0;
  std::uint64_t foreign_hand_samples = 0;
  std::deque<HandPoint> hands;  // recent history for the last-record-to-zero measurement
  // force_command
  SeqCounter force_seq;
  std::deque<ForcePoint> forces;  // recent history for the stale-to-zero measurement
  std::uint64_t force_over_limit = 0;
  std::uint64_t nonzero = 0;
  double max_wrist_n = 0.0;
  double max_finger_n = 0.0;
  std::string first_violation;
  // glove_raw
  SeqCounter glove_seq;
  std::uint64_t dropped_frames = 0, resyncs = 0, reconnects = 0;
};

/// The most hands a daemon serves (hapticd-sim-2hands.ini: right and left).
inline constexpr std::size_t kMaxHands = 2;

/// Everything the reader threads record, under one mutex (the soak is not real-time).
struct Observations {
  std::mutex mu;
  /// Per hand, in the order of Subscribers' sides (one hand: [0] only).
  std::array<HandObservations, kMaxHands> hand;
  // fault (reliable: every episode the daemon timed, in order)
  std::vector<DaemonFault> daemon_faults;
  // diagnostics / status
  SeqCounter diag_seq;
  std::uint64_t ticks_total = 0, overruns_total = 0, publish_drops = 0;
  double wakeup_p99_max_us = 0.0;
  double wakeup_max_us = 0.0;
  bool status_seen = false;
  bool status_calibrated = false;
  bool status_forces = false;
  std::string status_state;
};

constexpr std::size_t kForceHistory = 30'000;  // 30 s at 1 kHz

class Subscribers {
 public:
  /// Readers of the topics of each side in `sides` (one hand: {""}, the unkeyed names; two
  /// hands: {"right", "left"}, hapticd/<side>/...), into obs.hand[i] for sides[i].
  Subscribers(const dds::Participant& p, Observations& obs, const std::vector<std::string>& sides,
              double wrist_limit_n, double finger_limit_n);
  ~Subscribers() { stop(); }
  Subscribers(const Subscribers&) = delete;
  Subscribers& operator=(const Subscribers&) = delete;

  void stop();

 private:
  /// One hand's readers.
  struct HandReaders {
    HandReaders(const dds::Participant& p, const std::string& side);
    dds::Topic hand_topic, force_topic, glove_topic;
    dds::Reader<dds::HandStateMsg> hand;
    dds::Reader<dds::ForceCommandMsg> force;
    dds::Reader<dds::GloveRawMsg> glove;
  };
  void loop_hand(std::size_t i);
  void loop_force(std::size_t i);
  void loop_other();

  Observations& obs_;
  double wrist_limit_n_;
  double finger_limit_n_;
  std::vector<std::unique_ptr<HandReaders>> hands_;
  dds::Topic diag_topic_, status_topic_, fault_topic_;
  dds::Reader<dds::LoopDiagnosticsMsg> diag_;
  dds::Reader<dds::DaemonStatusMsg> status_;
  dds::Reader<dds::FaultEventMsg> fault_;
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

/// Clients that come and go: a participant with readers on the state topics, taking one sample
/// of each per take_one() (called rarely, a subscriber that cannot keep up).
class ExtraSubscriber {
 public:
  /// `side`: the hand whose topics it reads ("" one hand, else "right" or "left").
  ExtraSubscriber(const dds::ParticipantConfig& cfg, int index, const std::string& side = "");

  /// Takes at most one sample of each topic; returns how many arrived.
  int take_one();
  [[nodiscard]] bool matched() const { return hand_.matched() > 0 && force_.matched() > 0; }

 private:
  dds::Participant participant_;
  dds::Topic hand_topic_, force_topic_, status_topic_;
  dds::Reader<dds::HandStateMsg> hand_;
  dds::Reader<dds::ForceCommandMsg> force_;
  dds::Reader<dds::DaemonStatusMsg> status_;
};

}  // namespace hapticd::soak::detail
