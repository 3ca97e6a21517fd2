#include "servo.hpp"

#include <cmath>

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
    : stages_(std::move(stages)), glove_(glove), params_(params), period_ns_(period_ns) {}

Servo::~Servo() = default;

bool Servo::offer_sensor_stage(std::unique_ptr<SensorStage>& stage) noexcept {
  return sensor_slot_.offer(stage);
}

bool Servo::sensor_swap_done() const noexcept {
  return sensor_slot_.done();
}

bool Servo::offer_touch_stage(std::unique_ptr<TouchStage>& stage) noexcept {
  return touch_slot_.offer(stage);
}

bool Servo::touch_swap_done() const noexcept {
  return touch_slot_.done();
}

bool Servo::offer_guidance(std::unique_ptr<force::Guidance>& g) noexcept {
  return guide_slot_.offer(g);
}

bool Servo::guidance_swap_done() const noexcept {
  return guide_slot_.done();
}

void Servo::collect_retired() noexcept {
  sensor_slot_.collect();
  touch_slot_.collect();
  guide_slot_.collect();
}

void Servo::request_forces(bool enabled) noexcept {
  force_request_.store(enabled ? 1 : 0, std::memory_order_release);
}

void Servo::take_swaps() noexcept {
  // The retired slot must be empty first: the servo thread never frees anything.
  // The stages stay owned by stages_; the slot hands the replaced one back for collect().
  SensorStage* sensor = stages_.sensor.release();
  const bool new_calibration = sensor_slot_.swap(sensor);
  stages_.sensor.reset(sensor);
  if (new_calibration) {
    last_glove_seq_ = 0;  // re-apply the current record with the new calibration
    log_.log(LogLevel::kNotice, "new calibration in force");
  }
  TouchStage* touch = stages_.touch.release();
  bool continued = false;
  const bool new_scene = touch_slot_.swap(touch, [&continued](TouchStage& next, TouchStage* old) {
    continued = old != nullptr && next.continue_from(*old);
  });
  stages_.touch.reset(touch);  // nothing to delete: released above, the old one went to the slot
  if (new_scene && continued) {
    // Another level or scale of the same scene: the proxies were re-seated outside the new
    // surfaces; the force follows them within the force stage's rate limits.
    log_.log(LogLevel::kNotice, "new view of the scene in force (proxies re-seated, forces %lld)",
             forces_enabled_ ? 1 : 0);
  } else if (new_scene) {
    // The new world starts its proxies on the tracked fingertips (no force jump); enabled forces
    // ramp to zero, re-arm (output zero until every spring is near zero) and ramp back in.
    if (forces_enabled_ && stages_.force) {
      stages_.force->set_enabled(false);
      stages_.force->set_enabled(true);
    }
    log_.log(LogLevel::kNotice, "new scene in force (forces re-arming: %lld)",
             forces_enabled_ ? 1 : 0);
  }
  // A new guidance: the force stage points at it before the old one is handed back.
  force::Guidance* guide = guide_.release();
  const bool new_guide = guide_slot_.swap(guide, [this](force::Guidance& next, force::Guidance*) {
    if (stages_.force) stages_.force->set_guidance(&next);
  });
  guide_.reset(guide);
  if (new_guide) {
    log_.log(LogLevel::kNotice, "guidance %lld (1 = on)", guide_ && guide_->on ? 1 : 0);
  }
  (void)params_in_.read(params_);
  const int req = force_request_.exchange(-1, std::memory_order_acq_rel);
  if (req >= 0) {
    forces_enabled_ = req == 1;
    if (stages_.force) stages_.force->set_enabled(forces_enabled_);
    log_.log(LogLevel::kNotice, "forces %lld (1 = enabled)", req);
  }
}

void Servo::tick(std::uint64_t now_ns, std::uint32_t overrun_streak) noexcept {
  take_swaps();
  auto& st = state_;
  st.seq += 1;
  st.tick_time_ns = now_ns;

  // 1. The latest glove record (never waits: the previous one stays if nothing new arrived).
  (void)glove_.read(glove_in_);
  const bool fresh_record = glove_in_.seq != 0 && glove_in_.seq != last_glove_seq_;
  bool glove_stale = glove_in_.health != DeviceHealth::kOk || glove_in_.seq == 0;
  if (!glove_stale && now_ns > glove_in_.host_time_ns) {
    glove_stale = now_ns - glove_in_.host_time_ns > params_.stale_timeout_ns;
  }

  // 2. Calibration of the deadband hold (filtered on acquisition), once per new record.
  if (fresh_record) {
    last_glove_seq_ = glove_in_.seq;
    st.glove_seq = glove_in_.seq;
    st.sample_time_ns = glove_in_.host_time_ns;
    st.sensor_count = glove_in_.sensor_count;
    st.raw = glove_in_.raw;
    calibrated_ = stages_.sensor && stages_.sensor->apply(glove_in_, st.measured_rad);
  }
  st.calibrated = calibrated_;

  // 3. Wrist pose from the force device, with its sample time. A failed read keeps the last good
  // sample (whose time then ages); a non-finite pose goes to the force stage as it came (its
  // non-finite check) but not into the hand.
  ForceSignals sig;
  sig.now_ns = now_ns;
  sig.overrun_streak = overrun_streak;
  Eigen::Isometry3d wrist = Eigen::Isometry3d::Identity();
  bool wrist_fault = false;
  if (stages_.wrist != nullptr) {
    WristSample ws;
    const bool read_ok = stages_.wrist->read_pose(ws) == DeviceStatus::kOk;
    const bool finite = ws.pose.matrix().allFinite();
    if (read_ok) {
      wrist_time_ns_ = ws.time_ns;
      wrist_position_m_ = ws.pose.translation();
    }
    wrist_fault = !read_ok || !finite;
    if (!wrist_fault) wrist = ws.pose;
    sig.wrist_tracked = true;
    sig.wrist_time_ns = wrist_time_ns_;
    sig.wrist_position_m = wrist_position_m_;
    sig.wrist_ok = read_ok && !wrist_write_fault_ && stages_.wrist->health() == DeviceHealth::kOk;
  }
  if (stages_.fingers != nullptr) {
    sig.fingers_ok = !fingers_write_fault_ && stages_.fingers->health() == DeviceHealth::kOk;
  }
  st.wrist_position_m = wrist.translation();
  st.wrist_orientation = Eigen::Quaterniond(wrist.rotation());

  // 4. Mapping, projection, forward kinematics.
  if (stages_.hand) {
    stages_.hand->update(st.measured_rad, wrist, st.hand);
  } else {
    st.hand.projected_rad = st.measured_rad;
  }

  // ---- stage boundary: everything above is the hand, everything below is touch and force ----
  // 5. Touch.
  if (stages_.touch) {
    stages_.touch->update(st.hand, st.touch);
  } else {
    st.touch = TouchOutput{};
  }

  // 6. Force. The force stage decides on faults from the signals and ramps to zero; the tick's
  // hard stop (second line) zeroes the output one period after the stage's fault ramp is over.
  const bool stale = glove_stale || wrist_fault || wrist_write_fault_ || fingers_write_fault_;
  if (stale != was_stale_) {
    log_.log(stale ? LogLevel::kWarning : LogLevel::kNotice,
             "hand state %lld (1 = stale: glove %lld, wrist %lld)", stale ? 1 : 0,
             glove_stale ? 1 : 0, wrist_fault ? 1 : 0);
    was_stale_ = stale;
  }
  st.stale = stale;
  sig.glove_time_ns = glove_in_.seq != 0 ? glove_in_.host_time_ns : 0;
  sig.glove_ok = glove_in_.seq != 0 && glove_in_.health == DeviceHealth::kOk && calibrated_;
  if (stages_.force) {
    stages_.force->compute(st.hand, st.touch, sig, st.force);
  } else {
    st.force = ForceOutput{};
  }
  if (st.force.fault_reason != force_fault_) {
    log_.log(st.force.fault ? LogLevel::kWarning : LogLevel::kNotice,
             "force fault %lld (force_control FaultReason; 0 = none), %lld ns after its start",
             static_cast<long long>(st.force.fault_reason),
             st.force.fault ? static_cast<long long>(now_ns - st.force.fault_time_ns) : 0);
    force_fault_ = st.force.fault_reason;
  }
  const auto hard_stop_ns = static_cast<std::uint64_t>(params_.fault_ramp_s * 1e9) + period_ns_;
  const bool past_ramp = st.force.fault && now_ns >= st.force.fault_time_ns &&
                         now_ns - st.force.fault_time_ns >= hard_stop_ns;
  if (!finite_force(st.force) || past_ramp || !forces_enabled_ || !stages_.force) {
    zero(st.force);
  }
  st.force.enabled = forces_enabled_;
  time_fault(now_ns);

  // 7. Devices.
  wrist_write_fault_ =
      stages_.wrist != nullptr &&
      stages_.wrist->write_force(st.force.command.wrist_force_n) == DeviceStatus::kError;
  fingers_write_fault_ =
      stages_.fingers != nullptr &&
      stages_.fingers->write_tensions(st.force.command.finger_tension_n) == DeviceStatus::kError;

  // 8. Hand state out (non-blocking ring) and the status summary.
  if (stages_.sink != nullptr) stages_.sink->push(st);
  ServoStatus s;
  s.ticks = st.seq;
  s.glove_records = glove_in_.records;
  s.glove = glove_in_.health;
  s.stale = stale;
  s.calibrated = calibrated_;
  s.device_fault = wrist_fault || wrist_write_fault_ || fingers_write_fault_;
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
  if (stages_.touch) {
    const auto& fingers = st.touch.fingers;
    const collision::ProxyState* touching = nullptr;
    for (const auto& p : fingers) {
      if (p.in_contact && touching == nullptr) touching = &p;
    }
    const Eigen::Vector3d at = touching != nullptr ? touching->contact.point_m : fingers[1].proxy_m;
    s.exploring = (touching != nullptr || fingers[1].radius_m > 0.0) && at.allFinite();
    s.explore_point_m = {at.x(), at.y(), at.z()};
  }
  status_out_.write(s);
  stats_.ticks.store(st.seq, std::memory_order_relaxed);
}

void Servo::time_fault(std::uint64_t now_ns) noexcept {
  const ForceOutput& f = state_.force;
  if (f.fault && f.fault_seq != 0 && f.fault_seq != episode_.seq) {
    if (episode_open_) (void)faults_.try_push(episode_);  // superseded before its zero (zero_ns 0)
    episode_ = FaultEpisode{f.fault_seq,
                            f.fault_reason,
                            f.fault_time_ns,
                            f.fault_latch_ns,
                            f.fault_input_ns,
                            f.fault_bound_ns,
                            0,
                            f.fault_force_n};
    episode_open_ = true;
  }
  if (!episode_open_ || !all_zero(f)) return;
  // This tick's command to the devices (after the hard stop) is the first all-zero one.
  episode_.zero_ns = now_ns;
  episode_open_ = false;
  if (!faults_.try_push(episode_)) {
    log_.log(LogLevel::kWarning, "fault episode %lld not reported: its ring is full",
             static_cast<long long>(episode_.seq));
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
  if (stages_.force) stages_.force->set_enabled(false);
  if (stages_.wrist != nullptr) (void)stages_.wrist->write_force(Eigen::Vector3d::Zero());
  if (stages_.fingers != nullptr) (void)stages_.fingers->write_tensions({0, 0, 0, 0, 0});
}

}  // namespace hapticd::daemon
