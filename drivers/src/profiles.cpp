#include "hapticd/drivers/profiles.hpp"

#include <stdexcept>

#include "hapticd/common/ini.hpp"

namespace hapticd::drivers {
namespace {

using common::IniFile;

std::string kind_of(const IniFile& ini) {
  if (!ini.has_section("device")) ini.fail_missing("device", "kind");
  return ini.get_string("device", "kind");
}

void reject_unknown_sections(const IniFile& ini, std::initializer_list<std::string_view> known) {
  for (const auto& s : ini.sections()) {
    bool ok = false;
    for (auto k : known)
      ok = ok || s.name == k;
    if (!ok) throw std::runtime_error(ini.path() + ": unknown section [" + s.name + "]");
  }
}

}  // namespace

GloveProfile load_glove_profile(const std::string& path) {
  const IniFile ini = IniFile::load(path);
  reject_unknown_sections(ini, {"device", "glove"});
  GloveProfile p;
  p.file = path;
  const std::string kind = kind_of(ini);
  if (kind != "glove") ini.fail(*ini.find("device", "kind"), "not a glove profile (kind = glove)");
  p.model = ini.get_string("device", "model");
  p.sensor_count = static_cast<int>(ini.get_int("glove", "sensor_count", 18, 22));
  if (p.sensor_count != 18 && p.sensor_count != 22) {
    ini.fail(*ini.find("glove", "sensor_count"), "must be 18 or 22");
  }
  p.resolution_bits = static_cast<int>(ini.get_int("glove", "resolution_bits", 8, 12));
  if (p.resolution_bits != 8 && p.resolution_bits != 12) {
    ini.fail(*ini.find("glove", "resolution_bits"), "must be 8 or 12");
  }
  const std::string proto = ini.get_string("glove", "protocol");
  if (proto == "binary8") {
    p.protocol = GloveProtocol::kBinary8;
  } else if (proto == "cg3_binary16") {
    p.protocol = GloveProtocol::kCg3Binary16;
  } else {
    ini.fail(*ini.find("glove", "protocol"), "expected binary8 or cg3_binary16");
  }
  if (p.protocol == GloveProtocol::kBinary8 && p.resolution_bits != 8) {
    ini.fail(*ini.find("glove", "resolution_bits"), "binary8 records carry 8-bit values");
  }
  if (p.protocol == GloveProtocol::kCg3Binary16 &&
      (p.resolution_bits != 12 || p.sensor_count != 22)) {
    ini.fail(*ini.find("glove", "protocol"), "cg3_binary16 records carry 22 12-bit values");
  }
  p.max_rate_hz = ini.get_double("glove", "max_rate_hz", 1.0, 1000.0);
  p.default_rate_hz = ini.get_double("glove", "default_rate_hz", 1.0, p.max_rate_hz);
  p.baud = static_cast<int>(ini.get_int("glove", "baud", 300, 3'000'000));
  p.status_byte = ini.get_bool("glove", "status_byte");
  p.timestamp = ini.get_bool("glove", "timestamp");
  p.stall_periods = static_cast<int>(ini.get_int("glove", "stall_periods", 2, 100));
  ini.reject_unused();
  return p;
}

ForceDeviceProfile load_force_device_profile(const std::string& path) {
  const IniFile ini = IniFile::load(path);
  ForceDeviceProfile p;
  p.file = path;
  const std::string kind = kind_of(ini);
  if (kind == "wrist") {
    p.kind = ForceDeviceKind::kWrist;
    reject_unknown_sections(ini, {"device", "limits", "workspace", "sim"});
  } else if (kind == "finger") {
    p.kind = ForceDeviceKind::kFinger;
    reject_unknown_sections(ini, {"device", "limits", "sim"});
  } else {
    ini.fail(*ini.find("device", "kind"), "expected wrist or finger");
  }
  p.model = ini.get_string("device", "model");
  p.channels = static_cast<int>(ini.get_int("limits", "channels", 1, 5));
  if (p.kind == ForceDeviceKind::kWrist && p.channels != 1) {
    ini.fail(*ini.find("limits", "channels"), "a wrist device has 1 channel");
  }
  if (p.kind == ForceDeviceKind::kFinger && p.channels != 5) {
    ini.fail(*ini.find("limits", "channels"), "a finger device has 5 channels");
  }
  p.max_force_n = ini.get_double("limits", "max_force_n", 0.0, 100.0);
  p.continuous_force_n = ini.get_double("limits", "continuous_force_n", 0.0, 100.0);
  if (p.continuous_force_n > p.max_force_n) {
    ini.fail(*ini.find("limits", "continuous_force_n"), "greater than max_force_n");
  }
  p.max_stiffness_n_per_m = ini.get_double("limits", "max_stiffness_n_per_m", 0.0, 1e6);
  p.max_damping_n_s_per_m = ini.get_double("limits", "max_damping_n_s_per_m", 0.0, 1e4);
  p.loop_rate_hz = ini.get_double("limits", "loop_rate_hz", 1.0, 100'000.0);
  if (p.kind == ForceDeviceKind::kWrist) {
    const auto* e = ini.find("limits", "actuated_axes");
    if (e == nullptr) ini.fail_missing("limits", "actuated_axes");
    e->used = true;
    p.actuated_axes = {false, false, false};
    std::string_view rest = e->value;
    for (char c : rest) {
      if (c == 'x') {
        p.actuated_axes[0] = true;
      } else if (c == 'y') {
        p.actuated_axes[1] = true;
      } else if (c == 'z') {
        p.actuated_axes[2] = true;
      } else if (c != ' ' && c != '\t') {
        ini.fail(*e, "expected a list of axes among x y z");
      }
    }
    const auto lo = ini.get_doubles("workspace", "min_m", 3);
    const auto hi = ini.get_doubles("workspace", "max_m", 3);
    for (int i = 0; i < 3; ++i) {
      p.workspace_min_m[static_cast<std::size_t>(i)] = lo[static_cast<std::size_t>(i)];
      p.workspace_max_m[static_cast<std::size_t>(i)] = hi[static_cast<std::size_t>(i)];
      if (!(hi[static_cast<std::size_t>(i)] > lo[static_cast<std::size_t>(i)])) {
        ini.fail(*ini.find("workspace", "max_m"), "must exceed min_m on every axis");
      }
    }
    if (auto v = ini.opt_double("sim", "mass_kg", 0.01, 100.0)) p.sim_mass_kg = *v;
    if (auto v = ini.opt_double("sim", "damping_n_s_per_m", 0.0, 1000.0)) {
      p.sim_damping_n_s_per_m = *v;
    }
    if (auto v = ini.opt_double("sim", "hand_stiffness_n_per_m", 0.0, 1e5)) {
      p.sim_hand_stiffness_n_per_m = *v;
    }
  } else {
    p.pull_only = ini.get_bool("limits", "pull_only");
    if (auto v = ini.opt_double("sim", "time_constant_s", 1e-4, 10.0)) p.sim_time_constant_s = *v;
  }
  ini.reject_unused();
  return p;
}

}  // namespace hapticd::drivers
