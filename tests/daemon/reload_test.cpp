// The reload's table of restart-only settings (daemon/src/reload.cpp): each group is warned about
// under its name when it changes and kept at its running value; reloadable settings are neither.
#include <gtest/gtest.h>

#include <functional>
#include <string>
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

template <auto section, auto field>
bool same(const DaemonConfig& a, const DaemonConfig& b) {
  return a.*section.*field == b.*section.*field;
}

std::vector<Case> cases() {
  return {
      {"loop.rate_hz",
       [](auto& c) { c.loop.rate_hz = 500.0; },
       {"loop.rate_hz"},
       true,
       same<&DaemonConfig::loop, &LoopConfig::rate_hz>},
      {"realtime.servo_cpus",
       [](auto& c) { c.realtime.servo_cpus = {1}; },
       {"[realtime]"},
       true,
       same<&DaemonConfig::realtime, &RealtimeConfig::servo_cpus>},
      {"realtime.policy",
       [](auto& c) { c.realtime.policy = RtPolicy::kEnforce; },
       {"[realtime]"},
       true,
       same<&DaemonConfig::realtime, &RealtimeConfig::policy>},
      // Kept with its section, not named in the warning (as before the table).
      {"realtime.stack_prefault_kib",
       [](auto& c) { c.realtime.stack_prefault_kib = 8; },
       {},
       true,
       same<&DaemonConfig::realtime, &RealtimeConfig::stack_prefault_kib>},
      {"glove.device",
       [](auto& c) { c.glove.device = "/dev/ttyUSB9"; },
       {"glove connection"},
       true,
       same<&DaemonConfig::glove, &GloveConfig::device>},
      {"glove.port",
       [](auto& c) { c.glove.port = 4242; },
       {"glove connection"},
       true,
       same<&DaemonConfig::glove, &GloveConfig::port>},
      {"wrist.sim_motion",
       [](auto& c) { c.wrist.sim_motion = "/m.csv"; },
       {"[wrist]"},
       true,
       same<&DaemonConfig::wrist, &ForceDeviceConfig::sim_motion>},
      {"fingers.profile",
       [](auto& c) { c.fingers.profile = "/p.ini"; },
       {"[fingers]"},
       true,
       same<&DaemonConfig::fingers, &ForceDeviceConfig::profile>},
      {"fingers.sim_motion",
       [](auto& c) { c.fingers.sim_motion = "/m.csv"; },
       {},
       true,
       same<&DaemonConfig::fingers, &ForceDeviceConfig::sim_motion>},
      {"hand.length_m",
       [](auto& c) { c.hand.length_m = 0.2; },
       {"[hand]"},
       true,
       same<&DaemonConfig::hand, &HandConfig::length_m>},
      {"touch.scene",
       [](auto& c) { c.touch.scene = "/s.ini"; },
       {"touch.scene"},
       true,
       same<&DaemonConfig::touch, &TouchSceneConfig::scene>},
      {"touch.mesh_import_timeout_s",
       [](auto& c) { c.touch.mesh.import_timeout_s = 5.0; },
       {},
       true,
       [](const DaemonConfig& a, const DaemonConfig& b) {
         return a.touch.mesh.import_timeout_s == b.touch.mesh.import_timeout_s;
       }},
      {"dds.domain_id",
       [](auto& c) { c.dds.domain_id = 7; },
       {"[dds]"},
       true,
       same<&DaemonConfig::dds, &DdsConfig::domain_id>},
      {"force.fault_zeroes",
       [](auto& c) { c.force.fault_zeroes = FaultScope::kOwn; },
       {"force.fault_zeroes"},
       true,
       same<&DaemonConfig::force, &ForceConfig::fault_zeroes>},
      {"two hands",
       [](auto& c) { c.hands.resize(2); },
       {"[hand.right] and [hand.left]"},
       true,
       [](const DaemonConfig& a, const DaemonConfig& b) {
         return a.hands.size() == b.hands.size();
       }},
      // Reloadable: applied, never warned about.
      {"loop.stale_timeout_ms",
       [](auto& c) { c.loop.stale_timeout_ms = 30; },
       {},
       false,
       same<&DaemonConfig::loop, &LoopConfig::stale_timeout_ms>},
      {"glove.calibration_file",
       [](auto& c) { c.glove.calibration_file = "/c.ini"; },
       {},
       false,
       same<&DaemonConfig::glove, &GloveConfig::calibration_file>},
      {"glove.deadband",
       [](auto& c) { c.glove.deadband = false; },
       {},
       false,
       same<&DaemonConfig::glove, &GloveConfig::deadband>},
      {"force.enable_on_start",
       [](auto& c) { c.force.enable_on_start = true; },
       {},
       false,
       same<&DaemonConfig::force, &ForceConfig::enable_on_start>},
      {"log.level",
       [](auto& c) { c.log.level = LogLevel::kDebug; },
       {},
       false,
       same<&DaemonConfig::log, &LogConfig::level>},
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
