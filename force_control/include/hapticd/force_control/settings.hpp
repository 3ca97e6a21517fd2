// The force stage's own parameters (config/force_control.ini): enable ramp, fault handling, input
// sanity bounds, rendering rate limits, passivity. Device capabilities are in Limits instead.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string_view>

#include "hapticd/force_control/adaptation.hpp"
#include "hapticd/force_control/passivity.hpp"

namespace hapticd::force {

/// Thermal model time constants (the device profiles do not carry them yet), section [thermal].
struct ThermalSettings {
  double wrist_time_constant_s{2.0};   ///< CyberForce motors
  double finger_time_constant_s{2.0};  ///< CyberGrasp actuators
};

struct Settings {
  // [enable]
  double ramp_in_s{0.5};              ///< forces ramp from 0 to 1 over this time after arming
  double near_zero_force_n{0.2};      ///< arming waits until every fingertip force is below this
  std::uint32_t near_zero_ticks{10};  ///< ... for this many consecutive ticks
  // [fault]
  double fault_ramp_s{0.005};  ///< a fault (or disable) takes the output to zero within this
  /// The glove's detection time: a glove record older than this is a fault (5 record periods at
  /// the 100 Hz a CyberGlove streams).
  double stale_input_s{0.050};
  double wrist_stale_input_s{0.010};      ///< wrist tracking older than this is a fault
  std::uint32_t overrun_streak_limit{3};  ///< this many consecutive missed deadlines is a fault
  // [input]
  double max_position_m{5.0};  ///< |coordinate| above this (world frame) is a fault
  double max_speed_m_s{5.0};   ///< |velocity| above this is a fault
  // [adaptation], [thermal], [passivity]
  AdaptationSettings adaptation{};
  ThermalSettings thermal{};
  PassivitySettings passivity{};
};

/// Throws std::invalid_argument naming `source`, the key and the value when a field is
/// non-finite, out of range or inconsistent.
void validate_settings(const Settings& settings, std::string_view source);

/// Strict loader for config/force_control.ini: sections [enable] [fault] [input] [adaptation]
/// [thermal] [passivity]; every key present exactly once; no unknown section or key; numbers parsed
/// whole (no trailing text, no inf/nan), booleans `true`/`false`. Throws std::runtime_error naming
/// the file, the line, the key and the value ("force_control.ini:12: key 'ramp_in_s' = 'fast': not
/// a number"), or the file and key for a missing key.
[[nodiscard]] Settings load_settings(const std::filesystem::path& path);

}  // namespace hapticd::force
