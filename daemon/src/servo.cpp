#include "servo.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "periodic.hpp"

namespace hapticd::daemon {
namespace {

bool finite_force(const ForceOutput& f) noexcept {
  if (!f.command.wrist_force_n.allFinite()) return false;
  for (double v : f.command.finger_tension_n) {
    if (!std::isfinite(v) || v < 0.0) return false;
  }
  return true;
}

bool all_zero(const ForceOutput& f) noexcept {
  if (!(f.command.wrist_force_n.array() == 0.0).all()) return false;
  for (double v : f.command.finger_tension_n) {
    if (v != 0.0) return false;
  }
  return true;
}

void zero(ForceOutput& f) noexcept {
  f.command.wrist_force_n.setZero();
  f.command.finger_tension_n.fill(0.0);
}

}  // namespace

Servo::Servo(ServoStages stages, TripleBuffer<GloveInput>& glove, const ServoParams& params,
             std::uint64_t period_ns)
    : params_(params), period_ns_(period_ns) {
  lanes_[0].stages = std::move(stages);
  lanes_[0].glove = &glove;
}

Servo::Servo(std::array<ServoHand, 2> hands, FaultScope fault_zeroes, const ServoParams& params,
             std::uint64_t period_ns)
    : hand_count_(hands.size()),
      fault_zeroes_(fault_zeroes),
      params_(params),
      period_ns_(period_ns) {
  for (std::size_t i = 0; i < hands.size(); ++i) {
    if (hands[i].glove == nullptr)
      throw std::invalid_argument("Servo: hand without a glove buffer");
    lanes_[i].stages = std::move(hands[i].stages);
    lanes_[i].glove = hands[i].glove;
  }
}

Servo::~Servo() = default;

bool Servo::offer_sensor_stage(std::unique_ptr<SensorStage>& stage, std::size_t hand) noexcept {
  return hand < hand_count_ && lanes_[hand].sensor_slot.offer(stage);
}

bool Servo::sensor_swap_done(std::size_t hand) const noexcept {
  return hand < hand_count_ && lanes_[hand].sensor_slot.done();
}

bool Servo::offer_touch_stage(std::unique_ptr<TouchStage>& stage, std::size_t hand) noexcept {
  return hand < hand_count_ && lanes_[hand].touch_slot.offer(stage);
}

bool Servo::touch_swap_done(std::size_t hand) const noexcept {
  return hand < hand_count_ && lanes_[hand].touch_slot.done();
}

bool Servo::offer_guidance(std::unique_ptr<force::Guidance>& g, std::size_t hand) noexcept {
  return hand < hand_count_ && lanes_[hand].guide_slot.offer(g);
}

bool Servo::guidance_swap_done(std::size_t hand) const noexcept {
  return hand < hand_count_ && lanes_[hand].guide_slot.done();
}

void Servo::collect_retired() noexcept {
  for (std::size_t i = 0; i < hand_count_; ++i) {
    lanes_[i].sensor_slot.collect();
    lanes_[i].touch_slot.collect();
    lanes_[i].guide_slot.collect();
  }
}

void Servo::request_forces(bool enabled) noexcept {
  force_request_.store(enabled ? 1 : 0, std::memory_order_release);
}

std::uint64_t Servo::hard_stop_ns() const noexcept {
  return static_cast<std::uint64_t>(params_.fault_ramp_s * 1e9) + period_ns_;
}

void Servo::take_swaps() noexcept {
  for (std::size_t i = 0; i < hand_count_; ++i) {
    Lane& lane = lanes_[i];
    auto& stages = lane.stages;
    // The retired slot must be empty first: the servo thread never frees anything.
    // The stages stay owned by stages; the slot hands the replaced one back for collect().
    SensorStage* sensor = stages.sensor.release();
    const bool new_calibration = lane.sensor_slot.swap(sensor);
    stages.sensor.reset(sensor);
    if (new_calibration) {
      lane.last_glove_seq = 0;  // re-apply the current record with the new calibration
      log_.log(LogLevel::kNotice, "new calibration in force");
    }
    TouchStage* touch = stages.touch.release();
    bool continued = false;
    const bool new_scene =
        lane.touch_slot.swap(touch, [&continued](TouchStage& next, TouchStage* old) {
          continued = old != nullptr && next.continue_from(*old);
        });
    stages.touch.reset(touch);  // nothing to delete: released above, the old one went to the slot
    if (new_scene && continued) {
      // Another level or scale of the same scene: the proxies were re-seated outside the new
      // surfaces; the force follows them within the force stage's rate limits.
      log_.log(LogLevel::kNotice, "new view of the scene in force (proxies re-seated, forces %lld)",
               forces_enabled_ ? 1 : 0);
    } else if (new_scene) {
      // The new world starts its proxies on the tracked fingertips (no force jump); enabled
      // forces ramp to zero, re-arm (output zero until every spring is near zero) and ramp back in.
      if (forces_enabled_ && !lane.held && stages.force) {
        stages.force->set_enabled(false);
        stages.force->set_enabled(true);
      }
      log_.log(LogLevel::kNotice, "new scene in force (forces re-arming: %lld)",
               forces_enabled_ ? 1 : 0);
    }
  }
  // A new guidance: the hand's force stage points at it before the old one is handed back.
  for (std::size_t i = 0; i < hand_count_; ++i) {
    Lane& lane = lanes_[i];
    ForceStage* guided = lane.stages.force.get();
    force::Guidance* guide = lane.guide.release();
    const bool new_guide =
        lane.guide_slot.swap(guide, [guided](force::Guidance& next, force::Guidance*) {
          if (guided != nullptr) guided->set_guidance(&next);
        });
    lane.guide.reset(guide);
    if (new_guide) {
      log_.log(LogLevel::kNotice, "guidance %lld (1 = on) for hand %lld",
               lane.guide && lane.guide->on ? 1 : 0, static_cast<long long>(i));
    }
  }
  (void)params_in_.read(params_);
  const int req = force_request_.exchange(-1, std::memory_order_acq_rel);
  if (req >= 0) {
    forces_enabled_ = req == 1;
    for (std::size_t i = 0; i < hand_count_; ++i) {
      // A hand held by the other hand's fault stays off until couple_hands releases it.
      auto& force = lanes_[i].stages.force;
      if (force && !(lanes_[i].held && forces_enabled_)) force->set_enabled(forces_enabled_);
    }
    log_.log(LogLevel::kNotice, "forces %lld (1 = enabled)", req);
  }
}

void Servo::tick(std::uint64_t now_ns, std::uint32_t overrun_streak) noexcept {
  take_swaps();
  for (std::size_t i = 0; i < hand_count_; ++i)
    compute_hand(lanes_[i], now_ns, overrun_streak);
  couple_hands(now_ns);
  for (std::size_t i = 0; i < hand_count_; ++i)
    output_hand(lanes_[i], i, now_ns);
  stats_.ticks.store(lanes_[0].state.seq, std::memory_order_relaxed);
}

void Servo::compute_hand(Lane& lane, std::uint64_t now_ns, std::uint32_t overrun_streak) noexcept {
  const auto& stages = lane.stages;
  auto& st = lane.state;
  auto& glove_in = lane.glove_in;
  st.seq += 1;
  st.tick_time_ns = now_ns;

  // 1. The latest glove record (never waits: the previous one stays if nothing new arrived).
  (void)lane.glove->read(glove_in);
  const bool fresh_record = glove_in.seq != 0 && glove_in.seq != lane.last_glove_seq;
  bool glove_stale = glove_in.health != DeviceHealth::kOk || glove_in.seq == 0;
  if (!glove_stale && now_ns > glove_in.host_time_ns) {
    glove_stale = now_ns - glove_in.host_time_ns > params_.stale_timeout_ns;
  }

  // 2. Calibration of the deadband hold (filtered on acquisition), once per new record.
  if (fresh_record) {
    lane.last_glove_seq = glove_in.seq;
    st.glove_seq = glove_in.seq;
    st.sample_time_ns = glove_in.host_time_ns;
    st.sensor_count = glove_in.sensor_count;
    st.raw = glove_in.raw;
    lane.calibrated = stages.sensor && stages.sensor->apply(glove_in, st.measured_rad);
  }
  st.calibrated = lane.calibrated;

  // 3. Wrist pose from the force device, with its sample time. A failed read keeps the last good
  // sample (whose time then ages); a non-finite pose goes to the force stage as it came (its
  // non-finite check) but not into the hand.
  ForceSignals sig;
  sig.now_ns = now_ns;
  sig.overrun_streak = overrun_streak;
  Eigen::Isometry3d wrist = Eigen::Isometry3d::Identity();
  lane.wrist_fault = false;
  if (stages.wrist != nullptr) {
    WristSample ws;
    const bool read_ok = stages.wrist->read_pose(ws) == DeviceStatus::kOk;
    const bool finite = ws.pose.matrix().allFinite();
    if (read_ok) {
      lane.wrist_time_ns = ws.time_ns;
      lane.wrist_position_m = ws.pose.translation();
    }
    lane.wrist_fault = !read_ok || !finite;
    if (!lane.wrist_fault) wrist = ws.pose;
    sig.wrist_tracked = true;
    sig.wrist_time_ns = lane.wrist_time_ns;
    sig.wrist_position_m = lane.wrist_position_m;
    sig.wrist_ok =
        read_ok && !lane.wrist_write_fault && stages.wrist->health() == DeviceHealth::kOk;
  }
  if (stages.fingers != nullptr) {
    sig.fingers_ok = !lane.fingers_write_fault && stages.fingers->health() == DeviceHealth::kOk;
  }
  st.wrist_position_m = wrist.translation();
  st.wrist_orientation = Eigen::Quaterniond(wrist.rotation());

  // 4. Mapping, projection, forward kinematics.
  if (stages.hand) {
    stages.hand->update(st.measured_rad, wrist, st.hand);
  } else {
    st.hand.projected_rad = st.measured_rad;
  }

  // ---- stage boundary: everything above is the hand, everything below is touch and force ----
  // 5. Touch.
  if (stages.touch) {
    stages.touch->update(st.hand, st.touch);
  } else {
    st.touch = TouchOutput{};
  }

  // 6. Force. The force stage decides on faults from the signals and ramps to zero; the tick's
  // hard stop (second line) zeroes the output one period after the stage's fault ramp is over.
  const bool stale =
      glove_stale || lane.wrist_fault || lane.wrist_write_fault || lane.fingers_write_fault;
  if (stale != lane.was_stale) {
    log_.log(stale ? LogLevel::kWarning : LogLevel::kNotice,
             "hand state %lld (1 = stale: glove %lld, wrist %lld)", stale ? 1 : 0,
             glove_stale ? 1 : 0, lane.wrist_fault ? 1 : 0);
    lane.was_stale = stale;
  }
  lane.stale = stale;
  st.stale = stale;
  sig.glove_time_ns = glove_in.seq != 0 ? glove_in.host_time_ns : 0;
  sig.glove_ok = glove_in.seq != 0 && glove_in.health == DeviceHealth::kOk && lane.calibrated;
  if (stages.force) {
    stages.force->compute(st.hand, st.touch, sig, st.force);
  } else {
    st.force = ForceOutput{};
  }
  if (st.force.fault_reason != lane.force_fault) {
    log_.log(st.force.fault ? LogLevel::kWarning : LogLevel::kNotice,
             "force fault %lld (force_control FaultReason; 0 = none), %lld ns after its start",
             static_cast<long long>(st.force.fault_reason),
             st.force.fault ? static_cast<long long>(now_ns - st.force.fault_time_ns) : 0);
    lane.force_fault = st.force.fault_reason;
  }
  const bool past_ramp = st.force.fault && now_ns >= st.force.fault_time_ns &&
                         now_ns - st.force.fault_time_ns >= hard_stop_ns();
  if (!finite_force(st.force) || past_ramp || !forces_enabled_ || !stages.force) {
    zero(st.force);
  }
  st.force.enabled = forces_enabled_;
}

void Servo::couple_hands(std::uint64_t now_ns) noexcept {
  if (hand_count_ < 2 || fault_zeroes_ != FaultScope::kBoth) return;
  for (std::size_t i = 0; i < hand_count_; ++i) {
    Lane& lane = lanes_[i];
    // The other hands' latched fault that began first, if any.
    const ForceOutput* other = nullptr;
    std::size_t other_index = 0;
    for (std::size_t k = 0; k < hand_count_; ++k) {
      const ForceOutput& f = lanes_[k].state.force;
      if (k == i || !f.fault) continue;
      if (other == nullptr || f.fault_time_ns < other->fault_time_ns) {
        other = &f;
        other_index = k;
      }
    }
    const bool hold = other != nullptr;
    if (hold != lane.held) {
      lane.held = hold;
      // Off while the other hand is in fault; once it clears, on again as requested (the force
      // stage re-arms: zero until its springs are near zero, then its ramp). Held, it still
      // faults on its own bad input (ForceStage::set_held).
      if (lane.stages.force) {
        lane.stages.force->set_held(hold);
        lane.stages.force->set_enabled(hold ? false : forces_enabled_);
      }
      log_.log(hold ? LogLevel::kWarning : LogLevel::kNotice,
               "hand %lld forces %lld by hand %lld's fault (force.fault_zeroes = both; 1 = held)",
               static_cast<long long>(i), hold ? 1 : 0, static_cast<long long>(other_index));
    }
    if (!hold) continue;
    // Under the faulted hand's ramp, then zero from the same hard stop on.
    const std::uint64_t since = now_ns > other->fault_time_ns ? now_ns - other->fault_time_ns : 0;
    ForceOutput& f = lane.state.force;
    if (since >= hard_stop_ns() || params_.fault_ramp_s <= 0.0) {
      zero(f);
    } else {
      const double k =
          std::max(0.0, 1.0 - static_cast<double>(since) * 1e-9 / params_.fault_ramp_s);
      f.command.wrist_force_n *= k;
      for (double& t : f.command.finger_tension_n)
        t *= k;
    }
  }
}

void Servo::output_hand(Lane& lane, std::size_t index, std::uint64_t now_ns) noexcept {
  const auto& stages = lane.stages;
  auto& st = lane.state;
  time_fault(lane, index, now_ns);

  // 7. Devices.
  lane.wrist_write_fault =
      stages.wrist != nullptr &&
      stages.wrist->write_force(st.force.command.wrist_force_n) == DeviceStatus::kError;
  lane.fingers_write_fault =
      stages.fingers != nullptr &&
      stages.fingers->write_tensions(st.force.command.finger_tension_n) == DeviceStatus::kError;

  // 8. Hand state out (non-blocking ring) and the status summary.
  if (stages.sink != nullptr) stages.sink->push(st);
  ServoStatus s;
  s.ticks = st.seq;
  s.glove_records = lane.glove_in.records;
  s.glove = lane.glove_in.health;
  s.stale = lane.stale;
  s.calibrated = lane.calibrated;
  s.device_fault = lane.wrist_fault || lane.wrist_write_fault || lane.fingers_write_fault;
  s.forces_enabled = forces_enabled_;
  s.force_fault = force::fault_name(st.force.fault_reason);
  s.contacts = st.touch.contacts;
  const Eigen::Vector3d& w = st.force.command.wrist_force_n;
  s.wrist_force_n = {w.x(), w.y(), w.z()};
  s.finger_tension_n = st.force.command.finger_tension_n;
  s.guide_ramp = st.force.guide_ramp;
  s.guide_distance_m = st.force.guide_distance_m;
  s.guide_inside = st.force.guide_inside;
  s.guide_arc_m = st.force.guide_arc_m;
  s.guide_length_m = st.force.guide_length_m;
  s.held_by_other_hand = lane.held;
  if (stages.touch) {
    const auto& fingers = st.touch.fingers;
    const collision::ProxyState* touching = nullptr;
    for (const auto& p : fingers) {
      if (p.in_contact && touching == nullptr) touching = &p;
    }
    const Eigen::Vector3d at = touching != nullptr ? touching->contact.point_m : fingers[1].proxy_m;
    s.exploring = (touching != nullptr || fingers[1].radius_m > 0.0) && at.allFinite();
    s.explore_point_m = {at.x(), at.y(), at.z()};
  }
  lane.status_out.write(s);
}

void Servo::time_fault(Lane& lane, std::size_t index, std::uint64_t now_ns) noexcept {
  const ForceOutput& f = lane.state.force;
  auto& episode = lane.episode;
  if (f.fault && f.fault_seq != 0 && f.fault_seq != episode.seq) {
    if (lane.episode_open) (void)faults_.try_push(episode);  // superseded before its zero
    episode = FaultEpisode{f.fault_seq,
                           f.fault_reason,
                           f.fault_time_ns,
                           f.fault_latch_ns,
                           f.fault_input_ns,
                           f.fault_bound_ns,
                           0,
                           f.fault_force_n,
                           static_cast<std::uint8_t>(index)};
    lane.episode_open = true;
  }
  if (!lane.episode_open || !all_zero(f)) return;
  // This tick's command to the devices (after the hard stop) is the first all-zero one.
  episode.zero_ns = now_ns;
  lane.episode_open = false;
  if (!faults_.try_push(episode)) {
    log_.log(LogLevel::kWarning, "fault episode %lld not reported: its ring is full",
             static_cast<long long>(episode.seq));
  }
}

void Servo::run(const std::atomic<bool>& stop) noexcept {
  PeriodicSchedule sched(monotonic_ns() + period_ns_, period_ns_);
  std::uint64_t last_wake = 0;
  std::uint32_t overrun_streak = 0;  // consecutive ticks that missed their next deadline
  while (!stop.load(std::memory_order_acquire)) {
    sleep_until_ns(sched.deadline_ns());
    const std::uint64_t wake = monotonic_ns();
    stats_.wakeup_latency.add(static_cast<std::int64_t>(wake - sched.deadline_ns()));
    if (last_wake != 0) stats_.period.add(static_cast<std::int64_t>(wake - last_wake));
    last_wake = wake;
    tick(wake, overrun_streak);
    const std::uint64_t done = monotonic_ns();
    stats_.compute.add(static_cast<std::int64_t>(done - wake));
    const std::uint64_t late_by =
        done > sched.deadline_ns() + period_ns_ ? done - sched.deadline_ns() - period_ns_ : 0;
    const std::uint64_t skipped = sched.advance(done);
    overrun_streak = skipped != 0 ? overrun_streak + (overrun_streak < UINT32_MAX ? 1 : 0) : 0;
    if (skipped != 0) {
      const auto n = stats_.overruns.load(std::memory_order_relaxed) + 1;
      stats_.overruns.store(n, std::memory_order_relaxed);
      stats_.skipped_periods.store(stats_.skipped_periods.load(std::memory_order_relaxed) + skipped,
                                   std::memory_order_relaxed);
      if (n == 1 || n % 1000 == 0) {
        log_.log(LogLevel::kWarning, "overrun %lld: %lld ns late, %lld periods skipped",
                 static_cast<long long>(n), static_cast<long long>(late_by),
                 static_cast<long long>(skipped));
      }
    }
  }
}

void Servo::zero_outputs() noexcept {
  for (std::size_t i = 0; i < hand_count_; ++i) {
    const auto& stages = lanes_[i].stages;
    if (stages.force) stages.force->set_enabled(false);
    if (stages.wrist != nullptr) (void)stages.wrist->write_force(Eigen::Vector3d::Zero());
    if (stages.fingers != nullptr) (void)stages.fingers->write_tensions({0, 0, 0, 0, 0});
  }
}

}  // namespace hapticd::daemon
