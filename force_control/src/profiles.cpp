#include "hapticd/force_control/profiles.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hapticd::force {
namespace {

constexpr double kUnlimitedDamping_n_s_per_m = 1.0e4;

[[noreturn]] void fail(const drivers::ForceDeviceProfile& p, const std::string& why) {
  throw std::invalid_argument((p.file.empty() ? std::string("(profile)") : p.file) + ": " + why);
}

double stiffness_at(const drivers::ForceDeviceProfile& p, double rate_hz) {
  if (!(p.loop_rate_hz > 0.0)) fail(p, "loop_rate_hz must be > 0");
  return p.max_stiffness_n_per_m * std::min(1.0, rate_hz / p.loop_rate_hz);
}

}  // namespace

Limits limits_from_profiles(const drivers::ForceDeviceProfile& wrist,
                            const drivers::ForceDeviceProfile& finger, const Settings& settings) {
  if (wrist.kind != drivers::ForceDeviceKind::kWrist) fail(wrist, "not a wrist device profile");
  if (finger.kind != drivers::ForceDeviceKind::kFinger) fail(finger, "not a finger device profile");
  if (!finger.pull_only) {
    fail(finger, "the force stage renders pull-only finger devices only (pull_only = false)");
  }
  if (finger.channels != static_cast<int>(kFingerCount)) {
    fail(finger, "channels = " + std::to_string(finger.channels) + ": the force stage drives " +
                     std::to_string(kFingerCount) + " fingers");
  }
  validate_settings(settings, "force_control settings");

  Limits l;
  l.loop_rate_hz = std::min(wrist.loop_rate_hz, finger.loop_rate_hz);
  l.wrist_max_force_n = wrist.max_force_n;
  l.wrist_continuous_force_n = wrist.continuous_force_n;
  l.wrist_thermal_time_constant_s = settings.thermal.wrist_time_constant_s;
  l.wrist_max_force_rate_n_per_s = settings.adaptation.wrist_rate_limit_n_per_s;
  l.finger_max_tension_n = finger.max_force_n;
  l.finger_continuous_tension_n = finger.continuous_force_n;
  l.finger_thermal_time_constant_s = settings.thermal.finger_time_constant_s;
  l.finger_max_tension_rate_n_per_s = settings.adaptation.finger_rate_limit_n_per_s;
  l.max_stiffness_n_per_m =
      std::min(stiffness_at(wrist, l.loop_rate_hz), stiffness_at(finger, l.loop_rate_hz));
  const double bw =
      wrist.max_damping_n_s_per_m > 0.0 ? wrist.max_damping_n_s_per_m : kUnlimitedDamping_n_s_per_m;
  const double bf = finger.max_damping_n_s_per_m > 0.0 ? finger.max_damping_n_s_per_m
                                                       : kUnlimitedDamping_n_s_per_m;
  l.max_damping_n_s_per_m = std::min(bw, bf);
  validate_limits(l, wrist.file + " + " + finger.file);
  return l;
}

Limits limits_from_profiles(const drivers::ForceDeviceProfile* wrist,
                            const drivers::ForceDeviceProfile* finger, const Settings& settings) {
  if (wrist != nullptr && finger != nullptr) return limits_from_profiles(*wrist, *finger, settings);
  if (wrist == nullptr && finger == nullptr) {
    throw std::invalid_argument("force limits: neither a wrist nor a finger device profile");
  }
  // The absent device as a channel of its kind rated like the present one.
  drivers::ForceDeviceProfile stand_in = wrist != nullptr ? *wrist : *finger;
  if (wrist == nullptr) {
    if (finger->kind != drivers::ForceDeviceKind::kFinger)
      fail(*finger, "not a finger device profile");
    stand_in.file = "(no wrist device)";
    stand_in.kind = drivers::ForceDeviceKind::kWrist;
    stand_in.channels = 1;
    stand_in.pull_only = false;
    return limits_from_profiles(stand_in, *finger, settings);
  }
  if (wrist->kind != drivers::ForceDeviceKind::kWrist) fail(*wrist, "not a wrist device profile");
  stand_in.file = "(no finger device)";
  stand_in.kind = drivers::ForceDeviceKind::kFinger;
  stand_in.channels = static_cast<int>(kFingerCount);
  stand_in.pull_only = true;
  return limits_from_profiles(*wrist, stand_in, settings);
}

}  // namespace hapticd::force
