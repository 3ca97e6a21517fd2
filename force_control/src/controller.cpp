#include "hapticd/force_control/controller.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "hapticd/common/names.hpp"
#include "hapticd/force_control/fault_bounds.hpp"

namespace hapticd::force {
namespace {

bool forces_flow(State s) noexcept {
  return s == State::kRampingIn || s == State::kActive;
}

bool finite3(const Eigen::Vector3d& v) noexcept {
  return v.allFinite();
}

bool within_box(const Eigen::Vector3d& v, double bound) noexcept {
  return v.cwiseAbs().maxCoeff() <= bound;
}

std::uint64_t ns_for(double seconds) noexcept {
  return static_cast<std::uint64_t>(std::llround(std::clamp(seconds, 0.0, 1.0e6) * 1e9));
}

/// Whether a sample stamped `sample_ns` is older than `max_age_ns` at `now_ns`, or stamped further
/// in the future than the slack allows.
bool too_old(std::uint64_t sample_ns, std::uint64_t now_ns, std::uint64_t max_age_ns) noexcept {
  if (sample_ns > now_ns) return sample_ns - now_ns > kSampleTimeSlack_ns;
  return now_ns - sample_ns > max_age_ns;
}

std::uint32_t ticks_for(double seconds, double rate_hz) noexcept {
  // Round to the nearest tick, but a positive time is at least one tick.
  const double t = std::round(seconds * rate_hz);
  if (seconds > 0.0 && t < 1.0) return 1;
  return static_cast<std::uint32_t>(std::clamp(t, 0.0, 4.0e9));
}

}  // namespace

namespace {
// Index-ordered like State and FaultReason (both numbered from 0). Every name is a string
// literal, so .data() below is NUL-terminated, as the const char* these return promises.
constexpr std::array<std::string_view, 7> kStateNames = {
    "disabled", "arming", "ramping_in", "active", "stopping", "fault_stopping", "faulted",
};
static_assert(kStateNames.size() == static_cast<std::size_t>(State::kFaulted) + 1);

constexpr std::array<std::string_view, 11> kFaultNames = {
    "none",           "non_finite_input",   "input_out_of_range",  "stale_input",
    "overrun_streak", "wrist_device_error", "finger_device_error", "output_check_failed",
    "external",       "glove_error",        "stale_wrist",
};
static_assert(kFaultNames.size() == static_cast<std::size_t>(FaultReason::kStaleWrist) + 1);
}  // namespace

const char* state_name(State s) noexcept {
  return common::name_at(kStateNames, s).data();
}

const char* fault_name(FaultReason f) noexcept {
  return common::name_at(kFaultNames, f).data();
}

bool within_limits(const ForceCommand& cmd, const Limits& limits) noexcept {
  // A relative slack of 1e-12 for the rounding of a clamped vector's norm.
  constexpr double kSlack = 1.0 + 1e-12;
  if (!cmd.wrist_force_n.allFinite()) return false;
  if (!(cmd.wrist_force_n.norm() <= limits.wrist_max_force_n * kSlack)) return false;
  for (double t : cmd.finger_tension_n) {
    if (!std::isfinite(t) || t < 0.0 || t > limits.finger_max_tension_n * kSlack) return false;
  }
  return true;
}

ForceController::ForceController(const Limits& limits, const Settings& settings,
                                 double loop_rate_hz)
    : settings_(settings),
      adapter_(limits, loop_rate_hz, settings.adaptation),
      wrist_port_(settings.passivity.energy_cap_j),
      ramp_in_ticks_(0),
      fault_ramp_ticks_(0),
      stale_ns_(0),
      wrist_stale_ns_(0),
      wrist_device_bound_ns_(device_fault_bound_ns({.link = DeviceLink::kInProcess})),
      ramp_in_ns_(0),
      fault_ramp_ns_(0) {
  validate_settings(settings, "force_control settings");
  for (PassivityPort& p : finger_ports_)
    p = PassivityPort(settings.passivity.energy_cap_j);
  ramp_in_ticks_ = std::max<std::uint32_t>(1, ticks_for(settings.ramp_in_s, loop_rate_hz));
  fault_ramp_ticks_ = ticks_for(settings.fault_ramp_s, loop_rate_hz);
  stale_ns_ = ns_for(settings.stale_input_s);
  wrist_stale_ns_ = ns_for(settings.wrist_stale_input_s);
  ramp_in_ns_ = std::max<std::uint64_t>(1, ns_for(settings.ramp_in_s));
  fault_ramp_ns_ = ns_for(settings.fault_ramp_s);
  update_diagnostics();
}

FaultReason ForceController::check_input(const ForceInput& in) const noexcept {
  // Non-finite anywhere first: it is the most specific diagnosis.
  bool finite = finite3(in.wrist_velocity_m_s);
  for (const FingertipInput& t : in.fingertips) {
    finite = finite && finite3(t.proxy_m) && finite3(t.tracked_m) &&
             finite3(t.tracked_velocity_m_s) && finite3(t.tendon_direction) &&
             std::isfinite(t.stiffness_n_per_m) && std::isfinite(t.damping_n_s_per_m);
  }
  if (!finite) return FaultReason::kNonFiniteInput;
  if (!in.glove_ok) return FaultReason::kGloveError;
  if (!in.wrist_device_ok) return FaultReason::kWristDeviceError;
  if (!in.finger_device_ok) return FaultReason::kFingerDeviceError;
  if (in.overrun_streak >= settings_.overrun_streak_limit) return FaultReason::kOverrunStreak;
  if (too_old(in.glove_time_ns, in.now_ns, stale_ns_)) return FaultReason::kStaleInput;
  if (in.wrist_tracked && too_old(in.wrist_time_ns, in.now_ns, wrist_stale_ns_)) {
    return FaultReason::kStaleWrist;
  }
  const double max_speed2 = settings_.max_speed_m_s * settings_.max_speed_m_s;
  if (in.wrist_velocity_m_s.squaredNorm() > max_speed2) return FaultReason::kInputOutOfRange;
  for (const FingertipInput& t : in.fingertips) {
    if (!within_box(t.proxy_m, settings_.max_position_m) ||
        !within_box(t.tracked_m, settings_.max_position_m) ||
        t.tracked_velocity_m_s.squaredNorm() > max_speed2 || t.stiffness_n_per_m < 0.0 ||
        t.damping_n_s_per_m < 0.0) {
      return FaultReason::kInputOutOfRange;
    }
    const double d2 = t.tendon_direction.squaredNorm();
    if (!(d2 >= 0.25 && d2 <= 4.0)) return FaultReason::kInputOutOfRange;
  }
  return FaultReason::kNone;
}

void ForceController::start_ramp_down() noexcept {
  // From the last command sent, as it left at the previous step: the ramp's time zero is then.
  down_start_ = adapter_.last();
  down_origin_ns_ = last_now_ns_;
  diag_.ramp_fraction = 1.0;
}

void ForceController::enter_fault(FaultReason reason, std::uint64_t now_ns) noexcept {
  diag_.fault = reason;
  diag_.last_fault = reason;
  ++diag_.fault_count;
  enable_pending_ = false;
  diag_.fault_time_ns = last_now_ns_;
  diag_.fault_latch_ns = now_ns;
  switch (reason) {
    case FaultReason::kStaleInput:
    case FaultReason::kGloveError:
      diag_.fault_input_ns = diag_.last_good_glove_ns;
      diag_.fault_bound_ns = stale_ns_ + kFaultToZero_ns;
      break;
    case FaultReason::kStaleWrist:
    case FaultReason::kWristDeviceError:
      diag_.fault_input_ns = diag_.last_good_wrist_ns;
      // A device error: the bound of where the device is (fault_bounds.hpp: in process, or
      // with a bridge's link detection time; set_wrist_device_fault_bound_ns).
      diag_.fault_bound_ns = reason == FaultReason::kStaleWrist ? wrist_stale_ns_ + kFaultToZero_ns
                                                                : wrist_device_bound_ns_;
      break;
    default:
      diag_.fault_input_ns = diag_.fault_time_ns;
      diag_.fault_bound_ns = kFaultToZero_ns;
      break;
  }
  // None good yet (a fault before any good input): from the fault's time zero.
  if (diag_.fault_input_ns == 0) diag_.fault_input_ns = diag_.fault_time_ns;
  // From whatever is being sent now (a stop ramp in progress restarts from its current value).
  start_ramp_down();
  double force_n = down_start_.wrist_force_n.norm();
  for (double t : down_start_.finger_tension_n)
    force_n = std::max(force_n, t);
  diag_.fault_force_n = force_n;
  diag_.state = fault_ramp_ticks_ == 0 ? State::kFaulted : State::kFaultStopping;
}

void ForceController::ramp_down(std::uint64_t now_ns, ForceCommand& out) noexcept {
  ForceCommand cmd;
  // Timed by the clock: a late tick sends what the ramp is at its time, zero once it is over.
  // Never up again (a clock that steps back holds the ramp where it is).
  const std::uint64_t elapsed = now_ns > down_origin_ns_ ? now_ns - down_origin_ns_ : 0;
  double left = 0.0;
  if (fault_ramp_ns_ != 0 && elapsed < fault_ramp_ns_) {
    left = static_cast<double>(fault_ramp_ns_ - elapsed) / static_cast<double>(fault_ramp_ns_);
  }
  left = std::min(left, diag_.ramp_fraction);
  cmd.wrist_force_n = down_start_.wrist_force_n * left;
  cmd.wrist_flags = kSatRamp;
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    cmd.finger_tension_n[i] = down_start_.finger_tension_n[i] * left;
    cmd.finger_flags[i] = kSatRamp;
  }
  diag_.ramp_fraction = left;
  if (left <= 0.0) {
    cmd = ForceCommand{};  // exactly zero
    if (diag_.state == State::kFaultStopping) {
      diag_.state = State::kFaulted;
    } else if (diag_.state == State::kStopping) {
      diag_.state = enable_pending_ ? State::kArming : State::kDisabled;
      enable_pending_ = false;
      diag_.near_zero_count = 0;
    }
  }
  send(cmd, out);
}

void ForceController::send(const ForceCommand& cmd, ForceCommand& out) noexcept {
  if (within_limits(cmd, adapter_.limits())) {
    out = cmd;
  } else {
    out = ForceCommand{};
    if (diag_.state != State::kFaulted) {
      diag_.fault_time_ns = last_now_ns_;
      diag_.fault_latch_ns = step_now_ns_;
      diag_.fault_input_ns = last_now_ns_;
      diag_.fault_bound_ns = kFaultToZero_ns;
      diag_.fault_force_n = 0.0;  // the failed command is never sent
      diag_.fault = FaultReason::kOutputCheckFailed;
      diag_.last_fault = FaultReason::kOutputCheckFailed;
      ++diag_.fault_count;
      enable_pending_ = false;
    }
    diag_.state = State::kFaulted;  // zero now, not ramped: the value itself is wrong
  }
  out.tick = diag_.tick;
  adapter_.commit(out);
  wrist_port_.sent(out.wrist_force_n);
  for (std::size_t i = 0; i < kFingerCount; ++i)
    finger_ports_[i].sent(out.finger_tension_n[i]);
}

void ForceController::send_zero(ForceCommand& out) noexcept {
  send(ForceCommand{}, out);
}

StepStatus ForceController::step(const ForceInput& in, ForceCommand& out) noexcept {
  ++diag_.tick;
  advance_guide_ramp(in.now_ns);
  // Measured only on a tick that computes the guidance (forces flowing): otherwise none, not the
  // last tick's that did.
  diag_.guide_distance_m = 0.0;
  diag_.guide_inside = false;
  diag_.guide_force_n = 0.0;
  diag_.guide_arc_m = 0.0;
  diag_.guide_length_m = 0.0;
  step_now_ns_ = in.now_ns;
  const FaultReason input_fault = check_input(in);
  diag_.input_fault = input_fault;
  if (input_fault == FaultReason::kNone) {
    diag_.last_good_glove_ns = in.glove_time_ns;
    if (in.wrist_tracked) diag_.last_good_wrist_ns = in.wrist_time_ns;
  }

  if (diag_.state == State::kFaultStopping || diag_.state == State::kFaulted) {
    ramp_down(in.now_ns, out);
    finish_step(in.now_ns);
    return StepStatus::kFault;
  }
  if (input_fault != FaultReason::kNone) {
    if (forces_flow(diag_.state) || diag_.state == State::kStopping) {
      enter_fault(input_fault, in.now_ns);
      ramp_down(in.now_ns, out);
      finish_step(in.now_ns);
      return StepStatus::kFault;
    }
    // Forces are off: nothing to stop; the fault is reported, and arming starts over.
    diag_.near_zero_count = 0;
    diag_.max_fingertip_force_n = 0.0;
    diag_.ramp_fraction = 0.0;
    send_zero(out);
    finish_step(in.now_ns);
    return StepStatus::kBadInput;
  }

  std::array<Eigen::Vector3d, kFingerCount> forces;
  std::array<std::uint16_t, kFingerCount> tip_flags{};
  adapter_.fingertip_forces(in.fingertips, forces, tip_flags);
  double max_tip_n = 0.0;
  for (const Eigen::Vector3d& f : forces)
    max_tip_n = std::max(max_tip_n, f.norm());
  diag_.max_fingertip_force_n = max_tip_n;
  if (max_tip_n < settings_.near_zero_force_n) {
    if (diag_.near_zero_count < UINT32_MAX) ++diag_.near_zero_count;
  } else {
    diag_.near_zero_count = 0;
  }

  switch (diag_.state) {
    case State::kStopping:
      ramp_down(in.now_ns, out);
      finish_step(in.now_ns);
      return StepStatus::kOff;
    case State::kArming:
      if (diag_.near_zero_count >= settings_.near_zero_ticks) {
        diag_.state = State::kRampingIn;
        // Time zero of the ramp: the previous step, whose zero command is the ramp's start.
        ramp_origin_ns_ =
            last_now_ns_ != 0 && last_now_ns_ < in.now_ns
                ? last_now_ns_
                : in.now_ns - std::min<std::uint64_t>(in.now_ns, ns_for(adapter_.period_s()));
        wrist_port_.reset();
        for (PassivityPort& p : finger_ports_)
          p.reset();
        break;
      }
      [[fallthrough]];
    case State::kDisabled:
      diag_.ramp_fraction = 0.0;
      send_zero(out);
      finish_step(in.now_ns);
      return StepStatus::kOff;
    default:
      break;
  }

  double fraction = 1.0;
  if (diag_.state == State::kRampingIn) {
    // Timed by the clock (a late tick is where the ramp is at its time); never down again.
    const std::uint64_t elapsed = in.now_ns > ramp_origin_ns_ ? in.now_ns - ramp_origin_ns_ : 0;
    fraction = std::max(diag_.ramp_fraction,
                        static_cast<double>(elapsed) / static_cast<double>(ramp_in_ns_));
    if (elapsed >= ramp_in_ns_) {
      fraction = 1.0;
      diag_.state = State::kActive;
    }
  }
  diag_.ramp_fraction = fraction;

  std::array<Eigen::Vector3d, kFingerCount> tendons;
  for (std::size_t i = 0; i < kFingerCount; ++i)
    tendons[i] = in.fingertips[i].tendon_direction;
  std::uint16_t guide_flags = 0;
  const Eigen::Vector3d guide = guidance_force(in, forces, guide_flags);
  ForceCommand cmd;
  adapter_.command(forces, tendons, fraction, tip_flags, cmd, guide);
  cmd.wrist_flags |= guide_flags;

  if (settings_.passivity.enabled) {
    const double T = adapter_.period_s();
    bool reduced = false;
    cmd.wrist_force_n = wrist_port_.apply(cmd.wrist_force_n, in.wrist_velocity_m_s, T, reduced);
    if (reduced) cmd.wrist_flags |= kSatPassivity;
    for (std::size_t i = 0; i < kFingerCount; ++i) {
      const Eigen::Vector3d d = tendons[i].normalized();
      const double v_along = in.fingertips[i].tracked_velocity_m_s.dot(d);
      cmd.finger_tension_n[i] =
          finger_ports_[i].apply(cmd.finger_tension_n[i], v_along, T, reduced);
      if (reduced) cmd.finger_flags[i] |= kSatPassivity;
    }
  }
  send(cmd, out);
  finish_step(in.now_ns);
  if (diag_.state == State::kFaulted) return StepStatus::kFault;
  return StepStatus::kActive;
}

EnableResult ForceController::enable() noexcept {
  switch (diag_.state) {
    case State::kFaultStopping:
    case State::kFaulted:
      return EnableResult::kRefusedFault;
    case State::kArming:
    case State::kRampingIn:
    case State::kActive:
      return EnableResult::kAlreadyEnabled;
    case State::kStopping:
      enable_pending_ = true;
      return EnableResult::kAccepted;
    case State::kDisabled:
      diag_.state = State::kArming;
      diag_.near_zero_count = 0;
      update_diagnostics();
      return EnableResult::kAccepted;
  }
  return EnableResult::kRefusedFault;
}

void ForceController::disable() noexcept {
  switch (diag_.state) {
    case State::kArming:
      diag_.state = State::kDisabled;
      break;
    case State::kRampingIn:
    case State::kActive:
      diag_.state = State::kStopping;
      start_ramp_down();
      break;
    case State::kStopping:
      enable_pending_ = false;
      break;
    default:
      break;
  }
  update_diagnostics();
}

bool ForceController::clear_fault() noexcept {
  if (diag_.state == State::kFaultStopping) return false;
  if (diag_.state == State::kFaulted) {
    diag_.state = State::kDisabled;
    diag_.fault = FaultReason::kNone;
    diag_.fault_time_ns = 0;
    diag_.near_zero_count = 0;
    update_diagnostics();
  }
  return true;
}

void ForceController::trip(FaultReason reason) noexcept {
  if (diag_.state == State::kFaultStopping || diag_.state == State::kFaulted) return;
  if (reason == FaultReason::kNone) reason = FaultReason::kExternal;
  const bool output_on = forces_flow(diag_.state) || diag_.state == State::kStopping;
  enter_fault(reason, step_now_ns_);
  if (!output_on) diag_.state = State::kFaulted;  // nothing to ramp
  update_diagnostics();
}

void ForceController::advance_guide_ramp(std::uint64_t now_ns) noexcept {
  // Timed by the clock like the enable ramp: up to 1 over ramp_in_s while on, down to 0 off.
  if (guide_ == nullptr) return;
  const double dt_s =
      last_now_ns_ != 0 && now_ns > last_now_ns_
          ? std::min(static_cast<double>(now_ns - last_now_ns_) * 1e-9, settings_.ramp_in_s)
          : adapter_.period_s();
  const double step = settings_.ramp_in_s > 0.0 ? dt_s / settings_.ramp_in_s : 1.0;
  diag_.guide_fraction =
      std::clamp(diag_.guide_fraction + (diag_.guide_on ? step : -step), 0.0, 1.0);
}

void ForceController::set_guidance(const Guidance* guidance) noexcept {
  const bool continues =
      guidance != nullptr && guidance->on && guidance->continues && diag_.guide_on;
  guide_ = guidance;
  guide_segment_ = 0;
  diag_.guide_on = guidance != nullptr && guidance->on;
  if (diag_.guide_on && !continues) diag_.guide_fraction = 0.0;
  if (guidance == nullptr) diag_.guide_fraction = 0.0;
  if (guidance != nullptr) {
    guide_limited_ = guidance->settings;
    const double k_max = adapter_.max_stiffness_n_per_m();
    const double b_max = adapter_.limits().max_damping_n_s_per_m;
    guide_stiffness_limited_ =
        guide_limited_.stiffness_n_per_m > k_max || guide_limited_.damping_n_s_per_m > b_max;
    guide_limited_.stiffness_n_per_m = std::min(guide_limited_.stiffness_n_per_m, k_max);
    guide_limited_.damping_n_s_per_m = std::min(guide_limited_.damping_n_s_per_m, b_max);
  }
}

Eigen::Vector3d ForceController::guidance_force(
    const ForceInput& in, const std::array<Eigen::Vector3d, kFingerCount>& tip_forces,
    std::uint16_t& wrist_flags) noexcept {
  diag_.guide_distance_m = 0.0;
  diag_.guide_inside = false;
  diag_.guide_force_n = 0.0;
  diag_.guide_arc_m = 0.0;
  diag_.guide_length_m = guide_ != nullptr ? guide_->path.length_m() : 0.0;
  if (guide_ == nullptr) return Eigen::Vector3d::Zero();
  const FingertipInput& tip = in.fingertips[kGuidedFinger];
  const GuideForce g = guide_force(guide_->path, guide_limited_, tip.tracked_m,
                                   tip.tracked_velocity_m_s, guide_segment_);
  guide_segment_ = g.segment;
  diag_.guide_distance_m = g.distance_m;
  diag_.guide_inside = g.inside;
  diag_.guide_arc_m = std::isfinite(g.arc_m) ? g.arc_m : 0.0;
  if (diag_.guide_fraction <= 0.0) return Eigen::Vector3d::Zero();
  if (guide_stiffness_limited_) wrist_flags |= kSatStiffness;
  if (diag_.guide_fraction < 1.0) wrist_flags |= kSatRamp;
  // Contact wins: no part of the guidance may press the hand into a surface it touches (the
  // direction each surface pushes is its contact force's).
  std::array<Eigen::Vector3d, kFingerCount> normals;
  std::size_t count = 0;
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    const double n = tip_forces[i].norm();
    if (in.fingertips[i].in_contact && n > 1e-9 && std::isfinite(n)) {
      normals[count++] = tip_forces[i] / n;
    }
  }
  const Eigen::Vector3d f =
      without_push_into(g.force_n * diag_.guide_fraction, normals.data(), count);
  diag_.guide_force_n = f.norm();
  return f;
}

void ForceController::finish_step(std::uint64_t now_ns) noexcept {
  last_now_ns_ = std::max(last_now_ns_, now_ns);
  update_diagnostics();
}

void ForceController::update_diagnostics() noexcept {
  diag_.wrist_energy_j = wrist_port_.energy_j();
  diag_.wrist_heat_fraction = adapter_.wrist_heat_fraction();
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    diag_.finger_energy_j[i] = finger_ports_[i].energy_j();
    diag_.finger_heat_fraction[i] = adapter_.finger_heat_fraction(i);
  }
}

}  // namespace hapticd::force
