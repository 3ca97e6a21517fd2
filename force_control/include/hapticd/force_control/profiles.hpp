// Limits from the drivers' device profiles (config/devices/*.ini) plus the force stage's settings
// for what the profiles do not carry (thermal time constants, rate limits).
#pragma once

#include "hapticd/drivers/profiles.hpp"
#include "hapticd/force_control/limits.hpp"
#include "hapticd/force_control/settings.hpp"

namespace hapticd::force {

/// Builds and validates the Limits for a CyberForce-like wrist profile and a CyberGrasp-like
/// finger profile:
/// - peaks and continuous ratings from each profile;
/// - loop_rate_hz the lower of the two; the stiffness limit the lower of the two, each scaled to
///   that rate first (a stiffness limit shrinks in proportion to the rate);
/// - the damping limit the lower of the two, where a profile's 0 means "not limited" (and both 0
///   gives 1e4 N*s/m, the profiles' own upper bound);
/// - thermal time constants from settings.thermal, device rate limits from settings.adaptation
///   (the profiles carry neither).
/// Throws std::invalid_argument naming the profile file when a profile is of the wrong kind, the
/// finger device is not pull-only or has other than five channels, or a resulting limit is invalid.
[[nodiscard]] Limits limits_from_profiles(const drivers::ForceDeviceProfile& wrist,
                                          const drivers::ForceDeviceProfile& finger,
                                          const Settings& settings);

/// The same with a device absent (nullptr; not both): the absent one is rated as the present one
/// (its peak, continuous force, stiffness and damping as a channel of its kind), so that the
/// controller's Limits validate; its output is never sent. Throws std::invalid_argument as above,
/// or when both are absent.
[[nodiscard]] Limits limits_from_profiles(const drivers::ForceDeviceProfile* wrist,
                                          const drivers::ForceDeviceProfile* finger,
                                          const Settings& settings);

}  // namespace hapticd::force
