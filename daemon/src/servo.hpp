// The servo thread's loop and its tick: latest glove sample (its deadband hold) -> calibration ->
// mapping, projection, FK with the wrist pose -> touch -> force -> devices -> hand state to the
// publisher, for one hand or for two in the same tick (each hand its own stages and devices; the
// cross-hand fault rule, force.fault_zeroes, in one place: Servo::couple_hands).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>

#include "hand_state.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/daemon/dds/spsc_ring.hpp"
#include "log.hpp"
#include "loop_stats.hpp"
#include "stages.hpp"
#include "triple_buffer.hpp"

namespace hapticd::daemon {

/// One object handed from a set-up thread to the servo thread, and the one it replaces handed
/// back: the servo thread never allocates or frees. offer(), done() and collect() on the set-up
/// side; swap() on the servo thread, between ticks. Lock-free: two atomic pointers.
template <typename T>
class HandoverSlot {
 public:
  HandoverSlot() = default;
  HandoverSlot(const HandoverSlot&) = delete;
  HandoverSlot& operator=(const HandoverSlot&) = delete;
  ~HandoverSlot() {
    delete pending_.load();
    delete retired_.load();
  }
  /// Frees the object the servo thread gave back, if any.
  void collect() noexcept { delete retired_.exchange(nullptr, std::memory_order_acq_rel); }
  /// Offers `next` (ownership moves on success). False while an earlier offer is still pending
  /// or the object it replaced is still in the servo thread's hands.
  bool offer(std::unique_ptr<T>& next) noexcept {
    collect();
    if (retired_.load(std::memory_order_acquire) != nullptr) return false;
    T* expected = nullptr;
    if (!pending_.compare_exchange_strong(expected, next.get(), std::memory_order_acq_rel)) {
      return false;
    }
    (void)next.release();
    return true;
  }
  /// The last offer has been taken by the servo thread.
  [[nodiscard]] bool done() const noexcept {
    return pending_.load(std::memory_order_acquire) == nullptr;
  }
  /// Servo thread: puts a pending object in `current` and hands the old one back; false (and
  /// `current` untouched) when nothing is pending or the retired slot is still full.
  bool swap(T*& current) noexcept {
    return swap(current, [](T& /*next*/, T* /*current*/) noexcept {});
  }
  /// The same, calling `before(next, current)` (noexcept) first, while `current` is still the
  /// servo thread's own (once retired, the set-up side may free it at any time).
  template <typename Before>
  bool swap(T*& current, Before&& before) noexcept {
    T* next = pending_.load(std::memory_order_acquire);
    if (next == nullptr || retired_.load(std::memory_order_acquire) != nullptr) return false;
    before(*next, current);
    retired_.store(current, std::memory_order_release);
    current = next;
    pending_.store(nullptr, std::memory_order_release);
    return true;
  }

 private:
  std::atomic<T*> pending_{nullptr};
  std::atomic<T*> retired_{nullptr};
};

/// Parameters the control thread may change at run time (swapped in whole, between ticks).
struct ServoParams {
  std::uint64_t stale_timeout_ns = 100'000'000;
  double fault_ramp_s = 0.02;  ///< after this long in fault the tick forces exact zero itself
};

/// The modules the tick calls. Any may be null (not configured / not built): the tick then does
/// without (no glove: always stale; no sensor stage: uncalibrated; no force stage: zero force).
struct ServoStages {
  std::unique_ptr<SensorStage> sensor;
  std::unique_ptr<HandStage> hand;
  std::unique_ptr<TouchStage> touch;
  std::unique_ptr<ForceStage> force;
  WristLink* wrist = nullptr;     ///< not owned
  FingerLink* fingers = nullptr;  ///< not owned
  StateSink* sink = nullptr;      ///< not owned
};

/// One hand of a servo: its stages and the glove buffer its acquisition thread writes (not owned).
struct ServoHand {
  ServoStages stages;
  TripleBuffer<GloveInput>* glove = nullptr;
};

/// A small summary for the control thread (status line, status command, watchdog decisions).
struct ServoStatus {
  std::uint64_t ticks = 0;
  std::uint64_t glove_records = 0;
  DeviceHealth glove = DeviceHealth::kAbsent;
  bool stale = true;
  bool calibrated = false;
  bool device_fault = false;
  bool forces_enabled = false;
  const char* force_fault = "none";  ///< the force stage's latched fault (a static string)
  std::uint32_t contacts = 0;
  /// Plain arrays: the status crosses to the control thread through a TripleBuffer, which takes
  /// trivially copyable data only (an Eigen vector is not).
  std::array<double, 3> wrist_force_n{};
  std::array<double, kFingerCount> finger_tension_n{};
  /// Guidance: its ramp (0 off .. 1 on), the index fingertip's distance from the path, inside the
  /// corridor, how far along the path, the path's length (ForceOutput's guide_*).
  double guide_ramp = 0.0;
  double guide_distance_m = 0.0;
  bool guide_inside = false;
  double guide_arc_m = 0.0;
  double guide_length_m = 0.0;
  /// The point the hand explores (a scale change keeps it in place): the contact point of the
  /// first fingertip in contact, else the index fingertip's proxy; `exploring` false when there
  /// is neither (no touch stage, no hand yet).
  bool exploring = false;
  std::array<double, 3> explore_point_m{};
  /// Two hands, force.fault_zeroes = both: this hand's forces are held at zero because the other
  /// hand's force stage has latched a fault (they re-arm once it clears).
  bool held_by_other_hand = false;
};

class Servo {
 public:
  /// One hand.
  Servo(ServoStages stages, TripleBuffer<GloveInput>& glove, const ServoParams& params,
        std::uint64_t period_ns);
  /// Two hands (kMaxHands) in one tick, in this order (hand index 0 and 1 below): each its own
  /// glove, calibration, pose, touch, force stage and devices; `fault_zeroes` says whether a fault
  /// latched by one hand's force stage zeroes the other hand's forces too.
  Servo(std::array<ServoHand, 2> hands, FaultScope fault_zeroes, const ServoParams& params,
        std::uint64_t period_ns);
  static constexpr std::size_t kMaxHands = 2;
  [[nodiscard]] std::size_t hand_count() const noexcept { return hand_count_; }
  ~Servo();
  Servo(const Servo&) = delete;
  Servo& operator=(const Servo&) = delete;

  // ---- servo thread ----------------------------------------------------------------------------
  /// One tick at `now_ns` (CLOCK_MONOTONIC), after `overrun_streak` consecutive ticks that each
  /// missed their next deadline (run() counts them). Never blocks, allocates, throws or does I/O.
  void tick(std::uint64_t now_ns, std::uint32_t overrun_streak = 0) noexcept;
  /// The fixed-rate loop: absolute deadlines, overruns counted and skipped. Returns after `stop`.
  void run(const std::atomic<bool>& stop) noexcept;
  /// Commands zero force to the devices (at shutdown, after the loop has stopped).
  void zero_outputs() noexcept;

  // ---- control thread (any one non-RT thread) -------------------------------------------------
  /// Offers a prepared sensor stage (a new calibration). The servo thread takes it at its next
  /// tick. Returns false (and hands the stage back) while a previous offer is still pending.
  /// `hand`: which hand's (0 with one hand), below too.
  bool offer_sensor_stage(std::unique_ptr<SensorStage>& stage, std::size_t hand = 0) noexcept;
  /// True once the last offered stage is in force (nothing pending).
  [[nodiscard]] bool sensor_swap_done(std::size_t hand = 0) const noexcept;
  /// Offers a prepared touch stage (a new scene). The servo thread takes it at its next tick:
  /// the new world's proxies start on the tracked fingertips (no force jump) and enabled forces
  /// ramp down, re-arm and ramp back in. A stage that continues the one in force
  /// (TouchStage::continue_from: another level or scale of the same scene) keeps its proxies,
  /// re-seated, and the forces on, changing no faster than the force stage's rate limits. Returns
  /// false (and hands the stage back) while a previous offer is pending or the previous stage is
  /// not collected yet.
  bool offer_touch_stage(std::unique_ptr<TouchStage>& stage, std::size_t hand = 0) noexcept;
  /// True once the last offered touch stage is in force (nothing pending).
  [[nodiscard]] bool touch_swap_done(std::size_t hand = 0) const noexcept;
  /// Offers a guidance (a path and its settings, or one that is off) for the force stage of
  /// `hand`; the servo thread takes it at its next tick and keeps it until the next one. False
  /// (and `g` handed back) while a previous offer is pending.
  bool offer_guidance(std::unique_ptr<force::Guidance>& g, std::size_t hand = 0) noexcept;
  /// True once the last offered guidance of `hand` is in force.
  [[nodiscard]] bool guidance_swap_done(std::size_t hand = 0) const noexcept;
  /// Frees the stages the servo thread swapped out, if any (never on the servo thread).
  void collect_retired() noexcept;
  void set_params(const ServoParams& p) noexcept { params_in_.write(p); }
  /// Every hand's forces.
  void request_forces(bool enabled) noexcept;
  /// Latest status of `hand` (false: nothing new since the last call).
  bool status(ServoStatus& out, std::size_t hand = 0) noexcept {
    return hand < hand_count_ && lanes_[hand].status_out.read(out);
  }
  /// The oldest fault episode (of either hand: FaultEpisode::hand) whose force has reached zero
  /// and that was not taken yet (false: none). The servo thread queues them in a lock-free ring of
  /// kFaultRing; one more than that untaken is dropped and counted (faults_dropped()).
  bool take_fault(FaultEpisode& out) noexcept { return faults_.try_pop(out); }
  [[nodiscard]] std::uint64_t faults_dropped() const noexcept { return faults_.dropped(); }
  static constexpr std::size_t kFaultRing = 64;

  // ---- any thread -----------------------------------------------------------------------------
  [[nodiscard]] const LoopStats& stats() const noexcept { return stats_; }
  [[nodiscard]] RtLog& log() noexcept { return log_; }
  [[nodiscard]] std::uint64_t period_ns() const noexcept { return period_ns_; }

 private:
  /// One hand's part of the servo: its stages, slots and tick state.
  struct Lane {
    ServoStages stages;
    TripleBuffer<GloveInput>* glove = nullptr;
    HandoverSlot<SensorStage> sensor_slot;  // stages.sensor is the one in force
    HandoverSlot<TouchStage> touch_slot;    // stages.touch is the one in force
    HandoverSlot<force::Guidance> guide_slot;
    std::unique_ptr<force::Guidance> guide;  // in force (the force stage points at it)
    TripleBuffer<ServoStatus> status_out;
    // Tick state (servo thread only).
    GloveInput glove_in{};
    std::uint64_t last_glove_seq = 0;
    std::uint64_t wrist_time_ns = 0;  ///< sample time of the last good wrist reading
    Eigen::Vector3d wrist_position_m{Eigen::Vector3d::Zero()};  ///< and its position
    force::FaultReason force_fault = force::FaultReason::kNone;
    bool was_stale = true;
    bool stale = true;  ///< this tick's verdict
    bool wrist_fault = false;
    bool wrist_write_fault = false;
    bool fingers_write_fault = false;
    bool calibrated = false;
    bool held = false;  ///< its forces held at zero by the other hand's fault (couple_hands)
    HandStateRecord state{};
    FaultEpisode episode{};     ///< the fault episode being timed (episode_open)
    bool episode_open = false;  ///< latched, its zero not sent yet
  };

  void take_swaps() noexcept;
  /// Steps 1 to 6 of the tick for one hand: glove, calibration, wrist, pose, touch, force (with
  /// its own hard stop).
  void compute_hand(Lane& lane, std::uint64_t now_ns, std::uint32_t overrun_streak) noexcept;
  /// The cross-hand rule (force.fault_zeroes = both), the one place that reads both force stages'
  /// fault latches: while one hand's stage has a fault latched, the other hand's forces are
  /// switched off in its force stage (so that they re-arm and ramp in once the fault clears) and
  /// its command is held under the faulted hand's fault ramp (1 at the fault's time zero, 0 at
  /// fault_ramp_s), then zero from the same hard stop on. The force stages alone decide faults.
  void couple_hands(std::uint64_t now_ns) noexcept;
  /// Steps 7 and 8 for one hand: the fault timing, the devices, the hand state and status out.
  void output_hand(Lane& lane, std::size_t index, std::uint64_t now_ns) noexcept;
  void time_fault(Lane& lane, std::size_t index, std::uint64_t now_ns) noexcept;
  [[nodiscard]] std::uint64_t hard_stop_ns() const noexcept;

  std::array<Lane, kMaxHands> lanes_;
  std::size_t hand_count_ = 1;
  FaultScope fault_zeroes_ = FaultScope::kBoth;
  TripleBuffer<ServoParams> params_in_;
  std::atomic<int> force_request_{-1};  // -1 none, 0 disable, 1 enable
  ServoParams params_;
  std::uint64_t period_ns_;
  LoopStats stats_;
  RtLog log_;
  dds::SpscRing<FaultEpisode, kFaultRing> faults_;
  bool forces_enabled_ = false;  // servo thread only
};

}  // namespace hapticd::daemon
