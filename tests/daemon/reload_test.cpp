// The reload's table of restart-only settings (daemon/src/reload.cpp): each group is warned about
// under its name when it changes and kept at its running value; reloadable settings are neither.
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "restart_only.hpp"

namespace hapticd::daemon::detail {
namespace {

struct Case {
  const char* what;
  std::function<void(DaemonConfig&)> change;
  std::vector<std::string> warned;                         ///< what the reload's warning names
  bool kept;                                               ///< the reload keeps the running value
  bool (*same)(const DaemonConfig&, const DaemonConfig&);  ///< the setting is equal in both
};

/// The setting of `c` at the path `first, rest...` of pointers to members (the section's first):
/// c.*first.*rest...
template <auto first, auto... rest, typename Config>
auto& setting_of(Config& c) {
  if constexpr (sizeof...(rest) == 0) {
    return c.*first;
  } else {
    return setting_of<rest...>(c.*first);
  }
}

template <auto... path>
bool same(const DaemonConfig& a, const DaemonConfig& b) {
  return setting_of<path...>(a) == setting_of<path...>(b);
}

/// The case of the one setting at `path`: set to `value`, compared at the same path (so the change
/// and the comparison cannot name two different settings).
template <auto... path>
Case setting(
    const char* what,
    std::remove_cvref_t<decltype(setting_of<path...>(std::declval<DaemonConfig&>()))> value,
    std::vector<std::string> warned, bool kept) {
  return {what, [value](DaemonConfig& c) { setting_of<path...>(c) = value; }, std::move(warned),
          kept, same<path...>};
}

std::vector<Case> cases() {
  using C = DaemonConfig;
  return {
      setting<&C::loop, &LoopConfig::rate_hz>("loop.rate_hz", 500.0, {"loop.rate_hz"}, true),
      setting<&C::realtime, &RealtimeConfig::servo_cpus>("realtime.servo_cpus", {1}, {"[realtime]"},
                                                         true),
      setting<&C::realtime, &RealtimeConfig::policy>("realtime.policy", RtPolicy::kEnforce,
                                                     {"[realtime]"}, true),
      // Kept with its section, not named in the warning (as before the table).
      setting<&C::realtime, &RealtimeConfig::stack_prefault_kib>("realtime.stack_prefault_kib", 8,
                                                                 {}, true),
      setting<&C::glove, &GloveConfig::device>("glove.device", "/dev/ttyUSB9", {"glove connection"},
                                               true),
      setting<&C::glove, &GloveConfig::port>("glove.port", 4242, {"glove connection"}, true),
      setting<&C::wrist, &ForceDeviceConfig::sim_motion>("wrist.sim_motion", "/m.csv", {"[wrist]"},
                                                         true),
      setting<&C::fingers, &ForceDeviceConfig::profile>("fingers.profile", "/p.ini", {"[fingers]"},
                                                        true),
      setting<&C::fingers, &ForceDeviceConfig::sim_motion>("fingers.sim_motion", "/m.csv", {},
                                                           true),
      setting<&C::hand, &HandConfig::length_m>("hand.length_m", 0.2, {"[hand]"}, true),
      setting<&C::touch, &TouchSceneConfig::scene>("touch.scene", "/s.ini", {"touch.scene"}, true),
      setting<&C::touch, &TouchSceneConfig::mesh, &collision::MeshLimits::import_timeout_s>(
          "touch.mesh_import_timeout_s", 5.0, {}, true),
      setting<&C::dds, &DdsConfig::domain_id>("dds.domain_id", 7, {"[dds]"}, true),
      setting<&C::force, &ForceConfig::fault_zeroes>("force.fault_zeroes", FaultScope::kOwn,
                                                     {"force.fault_zeroes"}, true),
      {"two hands",
       [](auto& c) { c.hands.resize(2); },
       {"[hand.right] and [hand.left]"},
       true,
       [](const DaemonConfig& a, const DaemonConfig& b) {
         return a.hands.size() == b.hands.size();
       }},
      // Reloadable: applied, never warned about.
      setting<&C::loop, &LoopConfig::stale_timeout_ms>("loop.stale_timeout_ms", 30, {}, false),
      setting<&C::glove, &GloveConfig::calibration_file>("glove.calibration_file", "/c.ini", {},
                                                         false),
      setting<&C::glove, &GloveConfig::deadband>("glove.deadband", false, {}, false),
      setting<&C::force, &ForceConfig::enable_on_start>("force.enable_on_start", true, {}, false),
      setting<&C::log, &LogConfig::level>("log.level", LogLevel::kDebug, {}, false),
  };
}

TEST(ReloadRestartOnly, EachSettingIsWarnedAboutAndKeptPerTheTable) {
  const DaemonConfig running;
  for (const auto& c : cases()) {
    DaemonConfig next = running;
    c.change(next);
    ASSERT_FALSE(c.same(running, next)) << c.what << ": the change changes nothing";
    EXPECT_EQ(restart_only_changes(running, next), c.warned) << c.what;
    keep_restart_only(next, running);
    EXPECT_EQ(c.same(running, next), c.kept) << c.what;
  }
}

TEST(ReloadRestartOnly, WarningsComeInTheTablesOrderAndNoneWithoutAChange) {
  const DaemonConfig running;
  EXPECT_TRUE(restart_only_changes(running, running).empty());
  DaemonConfig next = running;
  next.dds.ros2_mirrors = !next.dds.ros2_mirrors;
  next.loop.rate_hz = 250.0;
  next.glove.host = "127.0.0.2";
  next.hand.project = !next.hand.project;
  const std::vector<std::string> expected{"loop.rate_hz", "glove connection", "[hand]", "[dds]"};
  EXPECT_EQ(restart_only_changes(running, next), expected);
}

}  // namespace
}  // namespace hapticd::daemon::detail
