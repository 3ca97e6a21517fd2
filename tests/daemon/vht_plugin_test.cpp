// The `vht` force-device plug-in (force_control/plugins/vht_plugin.cpp) built against the
// clean-room stand-in of the vendor SDK (tests/daemon/vht_standin: written from the spec's facts,
// recording every call): the call order at open, per tick and at close, REWIND or IDLE at start
// and on close, force mode, the 0..1 clamping of the finger commands, its own watchdog, and zero
// on every kind of fault the stand-in plays (the unit leaving force mode, a lost connection, an
// error code, an exception), then recovery. Through hapticd's own loader (daemon/src/
// force_plugin.cpp), as the daemon and hapticd-force-bridge open it, and through the raw table
// where the loader's own clamping would hide the plug-in's.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "force_plugin.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/force_control/force_device_abi.h"
#include "time_scale.hpp"
#include "vht_standin/control.hpp"
#include "vht_standin/vht.hpp"

namespace hapticd::daemon {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using vht_standin::Fault;

const std::string kPlugin = std::string(HAPTICD_BIN_DIR) + "/hapticd-force-vht-standin.so";

drivers::ForceDeviceProfile grasp_profile() {
  return drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cybergrasp.ini");
}

PluginSpec spec(const std::string& config) {
  PluginSpec s;
  s.section = "fingers";
  s.source = "vht_plugin_test.ini";
  s.plugin = kPlugin;
  s.path = kPlugin;
  s.config = config;
  s.config_dir = HAPTICD_CONFIG_DIR;
  s.call_budget_us = 100'000;  // sanitizer builds: the budget is not what is tested here
  return s;
}

/// The index of the first call from `from` equal to `what` (or calls.size()).
std::size_t find(const std::vector<std::string>& calls, const std::string& what,
                 std::size_t from = 0) {
  return static_cast<std::size_t>(
      std::find(calls.begin() + static_cast<std::ptrdiff_t>(from), calls.end(), what) -
      calls.begin());
}

bool starts_with(const std::string& s, const std::string& p) {
  return s.rfind(p, 0) == 0;
}

/// Waits (calling `tick` as the servo would, every 1 ms) until `done`; false on timeout.
template <class Tick, class Done>
bool serve_until(Tick&& tick, Done&& done, Clock::duration limit = test::scaled(5s)) {
  const auto until = Clock::now() + limit;
  while (Clock::now() < until) {
    tick();
    if (done()) return true;
    std::this_thread::sleep_for(1ms);
  }
  return false;
}

const std::string kZero = "setForce 0.000 0.000 0.000 0.000 0.000";

class VhtPlugin : public ::testing::Test {
 protected:
  void SetUp() override { vht_standin::reset(); }
  void TearDown() override { vht_standin::reset(); }
  drivers::ForceDeviceProfile profile_ = grasp_profile();
};

TEST_F(VhtPlugin, OpensInTheSpecsOrderAndClosesToIdle) {
  auto opened = open_finger_plugin(spec("glove=RightGlove"), profile_);
  auto calls = vht_standin::calls();
  const std::vector<std::string> open_order = {
      "getDefault RightGrasp",
      "getDefault RightGlove",
      "vhtCyberGrasp(RightGrasp, RightGlove, doConnect=0)",
      "connect",
      "setMode 3",  // GR_CONTROL_IDLE before the first force
      "update",
      kZero,  // the first force: zero, and it switches the unit to force mode
      "getMode",
      "getLastUpdateTime",
  };
  ASSERT_GE(calls.size(), open_order.size());
  EXPECT_EQ(std::vector<std::string>(calls.begin(), calls.begin() + open_order.size()), open_order);
  EXPECT_EQ(vht_standin::mode(), GR_CONTROL_FORCE);
  EXPECT_EQ(vht_standin::live_grasps(), 1);
  // Served: the health the loader reads is OK.
  EXPECT_TRUE(serve_until(
      [&] {
        (void)opened.link->write_tensions({0, 0, 0, 0, 0});
      },
      [&] { return opened.link->health() == DeviceHealth::kOk; }));
  EXPECT_FALSE(opened.inject_fault) << "no test hook into a real unit";

  opened.link->close();
  calls = vht_standin::calls();
  ASSERT_GE(calls.size(), 4u);
  EXPECT_EQ(std::vector<std::string>(calls.end() - 4, calls.end()),
            (std::vector<std::string>{kZero, "setMode 3", "disconnect", "~vhtCyberGrasp"}));
  EXPECT_EQ(vht_standin::mode(), GR_CONTROL_IDLE);
  EXPECT_EQ(vht_standin::live_grasps(), 0);
}

TEST_F(VhtPlugin, RewindAtStartAndOnCloseWhenConfigured) {
  auto opened = open_finger_plugin(
      spec("grasp=RightGrasp glove=RightGlove start_mode=rewind stop_mode=rewind"), profile_);
  auto calls = vht_standin::calls();
  const std::size_t connect = find(calls, "connect");
  ASSERT_LT(connect + 1, calls.size());
  EXPECT_EQ(calls[connect + 1], "setMode 4");  // GR_CONTROL_REWIND
  opened.link->close();
  calls = vht_standin::calls();
  EXPECT_EQ(calls[calls.size() - 3], "setMode 4");
  EXPECT_EQ(vht_standin::mode(), GR_CONTROL_REWIND);
}

// Each period of the plug-in's I/O thread: update, its time, the mode (still force), then the
// force; the servo's tensions in N become 0..1 of the profile's max_force_n.
TEST_F(VhtPlugin, EachPeriodUpdatesChecksTheModeThenWritesTheCommand) {
  auto opened = open_finger_plugin(spec("glove=RightGlove"), profile_);
  const double max = profile_.max_force_n;
  const std::string want = "setForce 0.500 0.250 1.000 0.000 0.100";
  ASSERT_TRUE(serve_until(
      [&] {
        (void)opened.link->write_tensions({0.5 * max, 0.25 * max, max, 0.0, 0.1 * max});
      },
      [&] {
        const auto c = vht_standin::calls();
        return find(c, want) < c.size();
      }));
  const auto calls = vht_standin::calls();
  const std::size_t at = find(calls, want);
  ASSERT_GE(at, 3u);
  EXPECT_EQ(calls[at - 3], "update");
  EXPECT_EQ(calls[at - 2], "getLastUpdateTime");
  EXPECT_EQ(calls[at - 1], "getMode");
  opened.link->close();
}

// The plug-in clamps on its own, whatever it is given (the raw table: the loader clamps before
// it): below zero and NaN to 0, above max_force_n to 1.
TEST_F(VhtPlugin, FingerCommandsAreClampedTo0To1ByThePluginItself) {
  void* dl = dlopen(kPlugin.c_str(), RTLD_NOW | RTLD_LOCAL);
  ASSERT_NE(dl, nullptr) << dlerror();
  auto entry = reinterpret_cast<hapticd_force_entry_fn>(dlsym(dl, HAPTICD_FORCE_PLUGIN_ENTRY));
  ASSERT_NE(entry, nullptr);
  const hapticd_force_calls* t = entry(HAPTICD_FORCE_ABI_VERSION);
  ASSERT_NE(t, nullptr);
  EXPECT_STREQ(t->name, "vht");
  const hapticd_force_profile p = abi_profile(profile_);
  char err[256] = "";
  void* h = t->open("glove=RightGlove", HAPTICD_CONFIG_DIR, &p, err, sizeof err);
  ASSERT_NE(h, nullptr) << err;
  const double max = profile_.max_force_n;
  const double cmd[5] = {-1.0, 0.5 * max, 2.0 * max, std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::infinity()};
  const std::string want = "setForce 0.000 0.500 1.000 0.000 0.000";
  EXPECT_TRUE(serve_until([&] { EXPECT_EQ(t->write_fingers(h, cmd), HAPTICD_FORCE_OK); },
                          [&] {
                            const auto c = vht_standin::calls();
                            return find(c, want) < c.size();
                          }))
      << "no " << want;
  t->close(h);
  dlclose(dl);
}

// The daemon stops writing: after watchdog_periods periods the plug-in commands zero itself.
TEST_F(VhtPlugin, ItsWatchdogZeroesWhenTheDaemonStopsWriting) {
  auto opened = open_finger_plugin(spec("glove=RightGlove watchdog_periods=20"), profile_);
  const std::string held = "setForce 0.500 0.500 0.500 0.500 0.500";
  const double half = 0.5 * profile_.max_force_n;
  ASSERT_TRUE(serve_until(
      [&] {
        (void)opened.link->write_tensions({half, half, half, half, half});
      },
      [&] {
        const auto c = vht_standin::calls();
        return find(c, held) < c.size();
      }));
  const std::size_t before = vht_standin::calls().size();
  // No more writes: zero follows the held force.
  const auto until = Clock::now() + test::scaled(5s);
  bool zeroed = false;
  while (!zeroed && Clock::now() < until) {
    std::this_thread::sleep_for(5ms);
    const auto c = vht_standin::calls();
    zeroed = find(c, kZero, before) < c.size();
  }
  EXPECT_TRUE(zeroed);
  opened.link->close();
}

struct FaultCase {
  Fault fault;
  const char* reason;  ///< a part of fault_reason
  bool zero_written;   ///< the plug-in commands zero and IDLE after it (not when another client
                       ///< took the unit out of force mode: setForce would take it back)
  std::size_t max_held = 1;  ///< non-zero forces after the fault (its detection time)
};

class VhtFault : public VhtPlugin, public ::testing::WithParamInterface<FaultCase> {};

// A fault of any kind: health ERROR (so the daemon's force controller faults), no non-zero force
// after it, zero and IDLE commanded where the plug-in still owns the unit; once the fault is
// gone the daemon's recover() brings the unit back to force mode.
TEST_P(VhtFault, FaultsZeroTheUnitAndRecover) {
  const FaultCase fc = GetParam();
  auto opened = open_finger_plugin(spec("glove=RightGlove stale_periods=20"), profile_);
  const double t = 0.75 * profile_.max_force_n;
  const std::string held = "setForce 0.750 0.750 0.750 0.750 0.750";
  auto write = [&] { (void)opened.link->write_tensions({t, t, t, t, t}); };
  ASSERT_TRUE(serve_until(write, [&] {
    const auto c = vht_standin::calls();
    return find(c, held) < c.size();
  }));
  const std::size_t at_fault = vht_standin::calls().size();
  vht_standin::set_fault(fc.fault);
  ASSERT_TRUE(serve_until(write, [&] { return opened.link->health() == DeviceHealth::kError; }))
      << "the fault was never reported";
  EXPECT_EQ(opened.link->write_tensions({t, t, t, t, t}), DeviceStatus::kError);
  const std::string report = opened.link->take_report();
  EXPECT_NE(report.find(fc.reason), std::string::npos) << report;
  // A while in error: what the plug-in sent after the fault.
  for (int i = 0; i < 50; ++i) {
    write();
    std::this_thread::sleep_for(1ms);
  }
  auto calls = vht_standin::calls();
  // The I/O thread may have been inside its period when the fault came: at most one held force
  // after it (a lost connection: until its stale_periods have passed), then none.
  std::size_t held_after = 0;
  for (std::size_t i = at_fault; i < calls.size(); ++i) {
    if (starts_with(calls[i], "setForce") && calls[i] != kZero) ++held_after;
  }
  EXPECT_LE(held_after, fc.max_held) << "the plug-in kept commanding force in error";
  // Its reaction, up to the first reconnection the daemon's recover() asks for.
  const std::size_t first_retry = find(calls, "disconnect", at_fault);
  const std::size_t zero = find(calls, kZero, at_fault);
  if (fc.zero_written) {
    ASSERT_LT(zero, first_retry) << "no zero after the fault";
    EXPECT_LT(find(calls, "setMode 3", zero), first_retry) << "no IDLE after the zero";
  } else {
    EXPECT_GE(zero, first_retry) << "setForce after the unit left force mode";
    EXPECT_GE(find(calls, "setMode 3", at_fault), first_retry)
        << "setMode on a unit another client holds";
  }
  // The fault gone: recover() (the loader calls it every 20 ms while in error) reconnects.
  vht_standin::set_fault(Fault::kNone);
  ASSERT_TRUE(serve_until(write, [&] { return opened.link->health() == DeviceHealth::kOk; }))
      << "never recovered";
  calls = vht_standin::calls();
  // The last (successful) reconnection: disconnect, connect, the start mode.
  const std::size_t reconnect = static_cast<std::size_t>(
      std::find(calls.rbegin(), calls.rend(), std::string("connect")).base() - calls.begin() - 1);
  ASSERT_GT(reconnect, at_fault);
  ASSERT_LT(reconnect + 1, calls.size());
  EXPECT_EQ(calls[reconnect - 1], "disconnect");
  EXPECT_EQ(calls[reconnect + 1], "setMode 3");
  EXPECT_EQ(vht_standin::mode(), GR_CONTROL_FORCE);
  EXPECT_TRUE(serve_until(write, [&] {
    const auto c = vht_standin::calls();
    return find(c, held, reconnect) < c.size();
  })) << "no force after recovery";
  opened.link->close();
  EXPECT_EQ(vht_standin::live_grasps(), 0);
}

INSTANTIATE_TEST_SUITE_P(
    EveryKind, VhtFault,
    ::testing::Values(
        FaultCase{Fault::kModeChanged, "the unit left force mode (getMode = 3", false},
        FaultCase{Fault::kUnitReset, "the unit left force mode (getMode = 6", false},
        FaultCase{Fault::kConnectionLost, "has not advanced for 20 periods", true, 21},
        FaultCase{Fault::kErrorCode, "setForce returned error code -1", true},
        FaultCase{Fault::kThrows, "update threw: stand-in: Device Manager gone", true}),
    [](const ::testing::TestParamInfo<FaultCase>& i) {
      switch (i.param.fault) {
        case Fault::kModeChanged:
          return std::string("ModeChangedByAnotherClient");
        case Fault::kUnitReset:
          return std::string("UnitReset");
        case Fault::kConnectionLost:
          return std::string("ConnectionLost");
        case Fault::kErrorCode:
          return std::string("ErrorCode");
        case Fault::kThrows:
          return std::string("Exception");
        default:
          return std::string("Other");
      }
    });

std::string refusal(const std::string& config, const drivers::ForceDeviceProfile& p) {
  try {
    auto opened = open_finger_plugin(spec(config), p);
    opened.link->close();
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

TEST_F(VhtPlugin, BadConfigurationAndAMissingUnitAreRefusedNamingThem) {
  auto has = [](const std::string& msg, const std::string& part) {
    EXPECT_NE(msg.find(part), std::string::npos) << "'" << part << "' not in: " << msg;
  };
  has(refusal("", profile_), "no glove=NAME");
  has(refusal("glove=RightGlove colour=red", profile_), "plugin_config item 'colour=red'");
  has(refusal("glove=RightGlove start_mode=force", profile_),
      "'start_mode=force': must be idle or rewind");
  has(refusal("glove=RightGlove watchdog_periods=0", profile_), "'watchdog_periods=0'");
  has(refusal("glove=LeftGlove", profile_), "glove=LeftGlove: no such entry in the SDK's registry");
  has(refusal("grasp=LeftGrasp glove=RightGlove", profile_), "grasp=LeftGrasp: no such entry");
  // Each refusal names the key and the plug-in, as the loader does.
  has(refusal("", profile_), "'fingers.plugin'");
  vht_standin::set_fault(Fault::kConnectFails);
  has(refusal("glove=RightGlove", profile_), "connect returned error code -1");
  EXPECT_EQ(vht_standin::live_grasps(), 0) << "a failed open leaks the grasp";
  vht_standin::set_fault(Fault::kNone);
  // A wrist profile: refused, not guessed (the spec declares no CyberForce force call).
  PluginSpec w = spec("glove=RightGlove");
  w.section = "wrist";
  const auto wp = drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cyberforce.ini");
  try {
    (void)open_wrist_plugin(w, wp);
    ADD_FAILURE() << "a wrist profile was accepted";
  } catch (const std::exception& e) {
    has(e.what(), "serves a CyberGrasp (finger profile) only");
  }
}

TEST_F(VhtPlugin, TheServoCallsAllocateNothing) {
  auto opened = open_finger_plugin(spec("glove=RightGlove"), profile_);
  (void)opened.link->write_tensions({0, 0, 0, 0, 0});
  const test::ThreadAllocationScope scope;
  for (int i = 0; i < 500; ++i) {
    (void)opened.link->write_tensions({0.01 * (i % 10), 0, 0, 0, 0});
    (void)opened.link->health();
  }
  EXPECT_EQ(scope.count(), 0u);
  opened.link->close();
  // A counted allocation, so the count above could have failed.
  const test::ThreadAllocationScope probe;
  auto p = std::make_unique<int>(1);
  EXPECT_GE(probe.count(), 1u);
}

}  // namespace
}  // namespace hapticd::daemon
