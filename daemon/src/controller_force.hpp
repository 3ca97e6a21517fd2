// The daemon's force stage (a ForceStage over force::ForceController), used by build_modules
// (modules.cpp) only: internal to the daemon library.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "hapticd/collision/hand_input.hpp"
#include "hapticd/force_control/controller.hpp"
#include "stages.hpp"

namespace hapticd::daemon {

// Translates the tick's signals into the controller's input; decides nothing: every fault verdict
// (stale glove or wrist, device health, overruns, bad values) is the controller's.
class ControllerForce final : public ForceStage {
  static constexpr double kVelocityFilter_s = 0.010;  ///< fingertip velocity low-pass

 public:
  ControllerForce(const force::Limits& limits, const force::Settings& settings, double rate_hz)
      : ctl_(limits, settings, rate_hz), period_s_(1.0 / rate_hz) {}
  /// Set-up only (force::ForceController::set_wrist_device_fault_bound_ns).
  void set_wrist_device_fault_bound_ns(std::uint64_t bound_ns) noexcept {
    ctl_.set_wrist_device_fault_bound_ns(bound_ns);
  }
  void set_enabled(bool on) noexcept override {
    wanted_ = on;
    if (on) {
      // A latched fault whose input is still bad stays latched (compute() clears it, and enables,
      // once the check passes): cleared here, the stage would arm with its glove still gone and
      // no longer read as faulted, so with fault_zeroes = both the other hand, held only while
      // this one is faulted, would be let go and ramp in. That happened when an overrun streak
      // latched the other hand too: releasing it re-enabled this one.
      if (ctl_.state() == force::State::kFaulted) {
        if (ctl_.diagnostics().input_fault != force::FaultReason::kNone) return;
        (void)ctl_.clear_fault();
      }
      (void)ctl_.enable();
    } else {
      ctl_.disable();
    }
  }
  void set_held(bool held) noexcept override { held_ = held; }
  void set_guidance(const force::Guidance* guidance) noexcept override {
    ctl_.set_guidance(guidance);
  }
  void compute(const HandOutput& hand, const TouchOutput& touch, const ForceSignals& sig,
               ForceOutput& out) noexcept override {
    const double dt_s = last_now_ns_ != 0 && sig.now_ns > last_now_ns_
                            ? std::min(static_cast<double>(sig.now_ns - last_now_ns_) * 1e-9, 0.1)
                            : period_s_;
    last_now_ns_ = sig.now_ns;
    in_.now_ns = sig.now_ns;
    in_.glove_time_ns = sig.glove_time_ns;
    in_.glove_ok = sig.glove_ok;
    in_.wrist_tracked = sig.wrist_tracked;
    in_.wrist_time_ns = sig.wrist_time_ns;
    in_.wrist_device_ok = sig.wrist_ok;
    in_.finger_device_ok = sig.fingers_ok;
    in_.overrun_streak = sig.overrun_streak;
    in_.wrist_velocity_m_s = wrist_velocity(sig);
    for (std::size_t f = 0; f < kFingerCount; ++f) {
      const collision::ProxyState& c = touch.fingers[f];
      auto& fi = in_.fingertips[f];
      const Eigen::Vector3d& tracked = c.tracked_m;
      // The fingertips move in steps, one per glove record (about 100 Hz), not per tick: a raw
      // per-tick difference spikes to ten times the real speed (and trips the force stage's speed
      // check). A first-order low-pass over about one record period gives the mean speed.
      if (primed_) {
        const double a = dt_s / (kVelocityFilter_s + dt_s);
        fi.tracked_velocity_m_s += a * ((tracked - fi.tracked_m) / dt_s - fi.tracked_velocity_m_s);
      } else {
        fi.tracked_velocity_m_s.setZero();
      }
      fi.proxy_m = c.proxy_m;
      fi.tracked_m = tracked;
      fi.stiffness_n_per_m = c.stiffness_n_per_m;
      fi.damping_n_s_per_m = c.damping_n_s_per_m;
      fi.in_contact = c.in_contact;
      // The CyberGrasp pulls each fingertip toward the back of the finger: the ideal force's part
      // along that direction is what it can render (force_control drops the pushing part).
      fi.tendon_direction = hand.pose.fingertip_dorsal_world[f];
    }
    primed_ = true;
    // A latched fault clears once the controller's own check passes again, forces wanted or not
    // (with two hands, a hand whose forces the other hand's fault switched off must still leave
    // its own fault: two hands faulted at once, by one overrun streak, held each other off for
    // good). Forces still wanted then come back: arming holds the output at zero until every
    // fingertip spring is near zero, then ramps in, so a finger left inside an object is not
    // kicked out of it.
    if (ctl_.state() == force::State::kFaulted &&
        ctl_.diagnostics().input_fault == force::FaultReason::kNone && ctl_.clear_fault() &&
        wanted_) {
      (void)ctl_.enable();
    }
    (void)ctl_.step(in_, out.command);
    // Held off by the other hand's fault, the controller is disabled and so latches nothing on a
    // bad input (it has no force to stop). This hand's own bad input must still read as its
    // fault: with the glove unplugged while held (the other hand in an overrun streak's fault),
    // nothing held the other hand once its fault cleared, and it ramped in with this glove gone.
    if (held_ && ctl_.diagnostics().input_fault != force::FaultReason::kNone) {
      ctl_.trip(ctl_.diagnostics().input_fault);  // no-op when a fault is latched already
    }
    const force::Diagnostics& d = ctl_.diagnostics();
    out.ramp = d.ramp_fraction;
    out.fault = d.state == force::State::kFaultStopping || d.state == force::State::kFaulted;
    out.fault_reason = out.fault ? d.fault : force::FaultReason::kNone;
    out.fault_time_ns = out.fault ? d.fault_time_ns : 0;
    out.guide_ramp = d.guide_fraction;
    out.guide_distance_m = d.guide_distance_m;
    out.guide_inside = d.guide_inside;
    out.guide_arc_m = d.guide_arc_m;
    out.guide_length_m = d.guide_length_m;
    out.fault_seq = d.fault_count;
    out.fault_latch_ns = d.fault_latch_ns;
    out.fault_input_ns = d.fault_input_ns;
    out.fault_bound_ns = d.fault_bound_ns;
    out.fault_force_n = d.fault_force_n;
  }

 private:
  /// The wrist port's velocity: the backward difference of the tracked positions over their sample
  /// times, held between samples. Not low-passed: the passivity observer is exact only with the
  /// displacement over the period the last force was held, and a 2 ms low-pass already let a
  /// delayed wall give the user 54 mJ (ForceSafety.WristPassivityKeeps...). A non-finite position
  /// gives a non-finite velocity (the controller's non-finite check) and is not kept.
  Eigen::Vector3d wrist_velocity(const ForceSignals& sig) noexcept {
    if (!sig.wrist_tracked) return Eigen::Vector3d::Zero();
    if (!sig.wrist_position_m.allFinite()) {
      return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    }
    if (wrist_time_ns_ != 0 && sig.wrist_time_ns > wrist_time_ns_) {
      const double dt = static_cast<double>(sig.wrist_time_ns - wrist_time_ns_) * 1e-9;
      wrist_velocity_m_s_ = (sig.wrist_position_m - wrist_position_m_) / dt;
    }
    if (wrist_time_ns_ == 0 || sig.wrist_time_ns > wrist_time_ns_) {
      wrist_position_m_ = sig.wrist_position_m;
      wrist_time_ns_ = sig.wrist_time_ns;
    }
    return wrist_velocity_m_s_;
  }

  force::ForceController ctl_;
  bool held_ = false;  ///< set_held: the other hand's fault holds this one off
  double period_s_;
  force::ForceInput in_{};
  std::uint64_t last_now_ns_ = 0;
  Eigen::Vector3d wrist_position_m_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d wrist_velocity_m_s_{Eigen::Vector3d::Zero()};
  std::uint64_t wrist_time_ns_ = 0;
  bool primed_ = false;
  bool wanted_ = false;  ///< forces requested on (kept through faults)
};

}  // namespace hapticd::daemon
