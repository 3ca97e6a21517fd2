// SIGHUP: the configuration read again and applied, except the settings that only change on a
// restart (one table: what a reload compares to warn, and what it keeps from the running one).
#include <array>
#include <string_view>
#include <tuple>

#include "daemon_impl.hpp"
#include "log.hpp"
#include "restart_only.hpp"

namespace hapticd::daemon::detail {
namespace {

/// A group of restart-only settings: the name its warning gives it, whether a reload changes it,
/// and how the reload keeps the running values.
struct RestartOnly {
  std::string_view name;
  bool (*changed)(const DaemonConfig& running, const DaemonConfig& next);
  void (*keep)(DaemonConfig& next, const DaemonConfig& running);
};

/// `compared(c)` ties the settings whose change is warned about, `kept(c)` what the reload keeps
/// (the same settings, or their whole section).
template <auto compared, auto kept>
constexpr RestartOnly restart_only(std::string_view name) {
  return {name,
          [](const DaemonConfig& running, const DaemonConfig& next) {
            return compared(running) != compared(next);
          },
          [](DaemonConfig& next, const DaemonConfig& running) { kept(next) = kept(running); }};
}

template <auto section>
constexpr auto whole = [](auto& c) { return std::tie(c.*section); };

constexpr auto loop_rate = [](auto& c) { return std::tie(c.loop.rate_hz); };
constexpr auto realtime_settings = [](auto& c) {
  const auto& r = c.realtime;
  return std::tie(r.policy, r.servo_priority, r.acquisition_priority, r.publisher_priority,
                  r.servo_cpus, r.lock_memory);
};
constexpr auto glove_connection = [](auto& c) {
  auto& g = c.glove;
  return std::tie(g.transport, g.device, g.profile, g.host, g.port);
};
constexpr auto glove_side = [](auto& c) { return std::tie(c.glove.side); };
constexpr auto glove_side_kept = [](auto& c) {
  return std::tie(c.glove.side, c.glove.side_source);
};
constexpr auto wrist_settings = [](auto& c) {
  return std::tie(c.wrist.kind, c.wrist.profile, c.wrist.device, c.wrist.sim_motion, c.wrist.plugin,
                  c.wrist.plugin_config, c.wrist.plugin_call_budget_us);
};
constexpr auto fingers_settings = [](auto& c) {
  return std::tie(c.fingers.kind, c.fingers.profile, c.fingers.device, c.fingers.plugin,
                  c.fingers.plugin_config, c.fingers.plugin_call_budget_us);
};
constexpr auto hand_settings = [](auto& c) {
  return std::tie(c.hand.constraints_file, c.hand.length_m, c.hand.breadth_m, c.hand.project);
};
// A reload never changes how many hands the daemon drives (one, or two: [hand.right] and
// [hand.left]).
constexpr auto hand_count = [](auto& c) { return std::make_tuple(c.hands.size()); };
constexpr auto fault_zeroes = [](auto& c) { return std::tie(c.force.fault_zeroes); };
constexpr auto touch_scene = [](auto& c) { return std::tie(c.touch.scene); };
constexpr auto dds_settings = [](auto& c) {
  return std::tie(c.dds.domain_id, c.dds.config_file, c.dds.ros2_mirrors, c.dds.security_enforce,
                  c.dds.keystore, c.dds.enclave, c.dds.allow_insecure_network);
};

/// In the order the warnings are logged.
constexpr std::array kRestartOnly{
    restart_only<loop_rate, loop_rate>("loop.rate_hz"),
    restart_only<realtime_settings, whole<&DaemonConfig::realtime>>("[realtime]"),
    restart_only<glove_connection, glove_connection>("glove connection"),
    restart_only<glove_side, glove_side_kept>("glove.side"),
    restart_only<wrist_settings, whole<&DaemonConfig::wrist>>("[wrist]"),
    restart_only<fingers_settings, whole<&DaemonConfig::fingers>>("[fingers]"),
    restart_only<hand_settings, whole<&DaemonConfig::hand>>("[hand]"),
    restart_only<hand_count, whole<&DaemonConfig::hands>>("[hand.right] and [hand.left]"),
    restart_only<fault_zeroes, fault_zeroes>("force.fault_zeroes"),
    restart_only<touch_scene, whole<&DaemonConfig::touch>>("touch.scene"),
    restart_only<dds_settings, whole<&DaemonConfig::dds>>("[dds]"),
    restart_only<whole<&DaemonConfig::record>, whole<&DaemonConfig::record>>("[record]"),
};

}  // namespace

std::vector<std::string> restart_only_changes(const DaemonConfig& running,
                                              const DaemonConfig& next) {
  std::vector<std::string> out;
  for (const auto& r : kRestartOnly) {
    if (r.changed(running, next)) out.emplace_back(r.name);
  }
  return out;
}

void keep_restart_only(DaemonConfig& next, const DaemonConfig& running) {
  for (const auto& r : kRestartOnly)
    r.keep(next, running);
}

void Daemon::reload() {
  notifier_.reloading();
  log_line(LogLevel::kNotice, "SIGHUP: reloading %s", opts_.config_path.c_str());
  DaemonConfig next;
  try {
    next = with_first_hand(load_config(opts_.config_path, opts_.overrides));
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "reload refused, the configuration in force stays: %s", e.what());
    notifier_.status("running (reload failed)");
    return;
  }
  for (const auto& k : restart_only_changes(cfg_, next)) {
    log_line(LogLevel::kWarning, "reload: %s changed: takes effect on restart", k.c_str());
  }
  if (next.glove.transport != GloveTransport::kNone) {
    try {
      apply_calibration(next.glove);
      // The second hand's too (a reload never changes the number of hands: restart-only).
      if (!next.hands.empty() && !cfg_.hands.empty()) apply_calibration(next.hands[1].glove, 1);
    } catch (const std::exception& e) {
      log_line(LogLevel::kError, "reload refused, the calibration in force stays: %s", e.what());
      notifier_.status("running (reload failed)");
      return;
    }
  }
  servo_->set_params(params_from(next, modules_.fault_ramp_s));
  set_log_level(next.log.level);
  // Restart-only settings keep their running values.
  keep_restart_only(next, cfg_);
  cfg_ = std::move(next);
  log_line(LogLevel::kNotice, "reload done (calibration %s)", cfg_.glove.calibration_file.c_str());
  notifier_.status("running");
}

}  // namespace hapticd::daemon::detail
