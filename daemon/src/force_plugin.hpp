// The force-device plug-in loader: `kind = plugin` (and `kind = sim`, the `sim` plug-in) opened
// with dlopen behind the tick's WristLink / FingerLink (hapticd/force_control/force_device_abi.h,
// docs/FORCE_DEVICES.md). Set-up throws naming the file, the key and the value; the per-tick
// calls return status codes and keep the daemon's side of safety whatever the plug-in does: the
// force is checked finite and clamped to the profile before the plug-in sees it, a non-finite or
// future pose and a call overrunning its budget three times in a row are refused as device
// errors (the force controller then faults to zero), and what went wrong is reported, naming the
// plug-in, on the control thread (take_report).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "hapticd/daemon/config.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/force_control/force_device_abi.h"
#include "stages.hpp"

namespace hapticd::daemon {

/// A force device's plug-in as the configuration names it.
struct PluginSpec {
  std::string section;     ///< "wrist" or "fingers" (messages, the profile's expected kind)
  std::string source;      ///< the configuration file (messages)
  std::string plugin;      ///< the `plugin` value: a bare NAME or an absolute path
  std::string path;        ///< the shared object it resolved to
  std::string config;      ///< `plugin_config`, handed to the plug-in as it is
  std::string config_dir;  ///< the configuration file's folder
  std::uint32_t call_budget_us = 500;  ///< `plugin_call_budget_us`
};

/// The profile as the ABI carries it (its strings point into `p`, which must outlive it).
hapticd_force_profile abi_profile(const drivers::ForceDeviceProfile& p);

/// Where the bare plug-in NAME is looked for: next to the running executable
/// (hapticd-force-NAME.so, the build tree), then the install's plug-in folder.
std::string resolve_plugin_path(const std::string& name);

/// The spec of `dev` (kind plugin or sim; sim is the `sim` plug-in with `motion=sim_motion`).
PluginSpec plugin_spec(const DaemonConfig& cfg, const ForceDeviceConfig& dev);

/// Loads the plug-in (dlopen, entry point, ABI version, the calls the device's kind needs) and
/// has it check its configuration against `profile`, opening no device (hapticd --check). Throws
/// "source: key 'wrist.plugin' = 'VALUE': what" on any refusal.
void check_force_plugin(const PluginSpec& spec, const drivers::ForceDeviceProfile& profile);

/// A plug-in's device opened for the tick, with the plug-in's fault hook (empty when it has
/// none: inject_fault NULL).
struct OpenedWrist {
  std::unique_ptr<WristLink> link;
  std::function<void(std::uint64_t)> inject_fault;
};
struct OpenedFingers {
  std::unique_ptr<FingerLink> link;
  std::function<void(std::uint64_t)> inject_fault;
};

/// Loads as check_force_plugin does, then opens the device (the plug-in's open: may block up to
/// 5 s). Throws as check_force_plugin, with the plug-in's own message when open fails.
OpenedWrist open_wrist_plugin(const PluginSpec& spec, const drivers::ForceDeviceProfile& profile);
OpenedFingers open_finger_plugin(const PluginSpec& spec,
                                 const drivers::ForceDeviceProfile& profile);

}  // namespace hapticd::daemon
