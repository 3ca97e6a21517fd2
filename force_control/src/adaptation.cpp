#include "hapticd/force_control/adaptation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hapticd::force {
namespace {

void require_rate(const char* name, double v) {
  if (!std::isfinite(v) || v <= 0.0) {
    std::ostringstream os;
    os << "adaptation setting '" << name << "' = " << v << ": must be a finite number > 0";
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

double thermal_allowance(double heat_n2, double continuous_n, double peak_n,
                         double foldback_start) noexcept {
  const double budget = continuous_n * continuous_n;
  if (!(budget > 0.0) || !std::isfinite(heat_n2)) return 0.0;
  const double u = std::max(heat_n2, 0.0) / budget;
  if (u <= foldback_start) return peak_n;
  if (u <= 1.0) {
    return continuous_n + (peak_n - continuous_n) * (1.0 - u) / (1.0 - foldback_start);
  }
  return continuous_n * std::clamp(2.0 - u, 0.0, 1.0);
}

Adapter::Adapter(const Limits& limits, double loop_rate_hz, const AdaptationSettings& settings)
    : limits_(limits), settings_(settings), period_s_(0.0), max_stiffness_(0.0) {
  validate_limits(limits, "force limits");
  if (!std::isfinite(loop_rate_hz) || loop_rate_hz <= 0.0 || loop_rate_hz > 1.0e5) {
    std::ostringstream os;
    os << "loop rate " << loop_rate_hz << " Hz: must be in (0, 100000]";
    throw std::invalid_argument(os.str());
  }
  require_rate("wrist_rate_limit_n_per_s", settings.wrist_rate_limit_n_per_s);
  require_rate("finger_rate_limit_n_per_s", settings.finger_rate_limit_n_per_s);
  if (!std::isfinite(settings.thermal_foldback_start) || settings.thermal_foldback_start < 0.0 ||
      settings.thermal_foldback_start >= 1.0) {
    std::ostringstream os;
    os << "adaptation setting 'thermal_foldback_start' = " << settings.thermal_foldback_start
       << ": must be in [0, 1)";
    throw std::invalid_argument(os.str());
  }
  period_s_ = 1.0 / loop_rate_hz;
  max_stiffness_ = max_stiffness_at(limits, loop_rate_hz);
  wrist_rate_ = std::min(limits.wrist_max_force_rate_n_per_s, settings.wrist_rate_limit_n_per_s);
  finger_rate_ =
      std::min(limits.finger_max_tension_rate_n_per_s, settings.finger_rate_limit_n_per_s);
}

void Adapter::fingertip_forces(const std::array<FingertipInput, kFingerCount>& tips,
                               std::array<Eigen::Vector3d, kFingerCount>& forces_n,
                               std::array<std::uint16_t, kFingerCount>& flags) const noexcept {
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    FingertipInput tip = tips[i];
    std::uint16_t f = 0;
    if (tip.in_contact) {
      if (tip.stiffness_n_per_m > max_stiffness_) {
        tip.stiffness_n_per_m = max_stiffness_;
        f |= kSatStiffness;
      }
      if (tip.damping_n_s_per_m > limits_.max_damping_n_s_per_m) {
        tip.damping_n_s_per_m = limits_.max_damping_n_s_per_m;
        f |= kSatDamping;
      }
    }
    forces_n[i] = ideal_force(tip);
    flags[i] = f;
  }
}

void Adapter::command(const std::array<Eigen::Vector3d, kFingerCount>& forces_n,
                      const std::array<Eigen::Vector3d, kFingerCount>& tendon_directions,
                      double scale, const std::array<std::uint16_t, kFingerCount>& tip_flags,
                      ForceCommand& out, const Eigen::Vector3d& wrist_extra_n) const noexcept {
  if (!std::isfinite(scale)) scale = 0.0;
  scale = std::clamp(scale, 0.0, 1.0);
  const std::uint16_t ramp_flag = scale < 1.0 ? kSatRamp : 0;

  // ---- wrist: the arm carries the whole hand, so it gets the sum of the contact forces.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::uint16_t wflags = ramp_flag;
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    if (forces_n[i].allFinite()) sum += forces_n[i];
    wflags |= tip_flags[i] & (kSatStiffness | kSatDamping);
  }
  if (wrist_extra_n.allFinite()) sum += wrist_extra_n;
  if (!sum.allFinite()) sum.setZero();
  const double wrist_allow =
      thermal_allowance(wrist_heat_n2_, limits_.wrist_continuous_force_n, limits_.wrist_max_force_n,
                        settings_.thermal_foldback_start);
  const double sum_n = sum.norm();
  const double cap_n = std::min(limits_.wrist_max_force_n, wrist_allow);
  if (sum_n > cap_n) {
    wflags |= sum_n > limits_.wrist_max_force_n ? kSatPeak : 0;
    wflags |= wrist_allow < sum_n && wrist_allow < limits_.wrist_max_force_n ? kSatContinuous : 0;
    sum *= cap_n / sum_n;
  }
  Eigen::Vector3d target = scale * sum;
  const double wstep_n = wrist_rate_ * period_s_;
  const Eigen::Vector3d delta = target - last_.wrist_force_n;
  const double delta_n = delta.norm();
  if (delta_n > wstep_n) {
    target = last_.wrist_force_n + delta * (wstep_n / delta_n);
    wflags |= kSatRate;
  }
  out.wrist_force_n = target;
  out.wrist_flags = wflags;

  // ---- fingers: pull-only tendons; project on the tendon, drop the push.
  const double fstep_n = finger_rate_ * period_s_;
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    std::uint16_t ff = ramp_flag | tip_flags[i];
    double t = 0.0;
    const Eigen::Vector3d& d = tendon_directions[i];
    const double d_norm = d.norm();
    if (std::isfinite(d_norm) && d_norm > 1e-9 && forces_n[i].allFinite()) {
      t = forces_n[i].dot(d) / d_norm;
      if (!std::isfinite(t)) t = 0.0;
    }
    if (t < 0.0) {
      t = 0.0;
      ff |= kSatPushDropped;
    }
    const double allow =
        thermal_allowance(finger_heat_n2_[i], limits_.finger_continuous_tension_n,
                          limits_.finger_max_tension_n, settings_.thermal_foldback_start);
    const double cap = std::min(limits_.finger_max_tension_n, allow);
    if (t > cap) {
      ff |= t > limits_.finger_max_tension_n ? kSatPeak : 0;
      ff |= allow < t && allow < limits_.finger_max_tension_n ? kSatContinuous : 0;
      t = cap;
    }
    t *= scale;
    const double prev = last_.finger_tension_n[i];
    if (t > prev + fstep_n) {
      t = prev + fstep_n;
      ff |= kSatRate;
    } else if (t < prev - fstep_n) {
      t = prev - fstep_n;
      ff |= kSatRate;
    }
    out.finger_tension_n[i] = std::max(t, 0.0);
    out.finger_flags[i] = ff;
  }
}

void Adapter::commit(const ForceCommand& sent) noexcept {
  const double a_w = std::min(1.0, period_s_ / limits_.wrist_thermal_time_constant_s);
  const double f2 = sent.wrist_force_n.squaredNorm();
  if (std::isfinite(f2)) wrist_heat_n2_ += (f2 - wrist_heat_n2_) * a_w;
  const double a_f = std::min(1.0, period_s_ / limits_.finger_thermal_time_constant_s);
  for (std::size_t i = 0; i < kFingerCount; ++i) {
    const double t = sent.finger_tension_n[i];
    if (std::isfinite(t)) finger_heat_n2_[i] += (t * t - finger_heat_n2_[i]) * a_f;
  }
  last_ = sent;
  if (!last_.wrist_force_n.allFinite()) last_.wrist_force_n.setZero();
  for (double& t : last_.finger_tension_n) {
    if (!std::isfinite(t) || t < 0.0) t = 0.0;
  }
}

void Adapter::reset() noexcept {
  wrist_heat_n2_ = 0.0;
  finger_heat_n2_.fill(0.0);
  last_ = ForceCommand{};
}

double Adapter::wrist_heat_fraction() const noexcept {
  const double c = limits_.wrist_continuous_force_n;
  return wrist_heat_n2_ / (c * c);
}

double Adapter::finger_heat_fraction(std::size_t finger) const noexcept {
  if (finger >= kFingerCount) return 0.0;
  const double c = limits_.finger_continuous_tension_n;
  return finger_heat_n2_[finger] / (c * c);
}

}  // namespace hapticd::force
