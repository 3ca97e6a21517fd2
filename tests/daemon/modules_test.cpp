// The force stage as the daemon builds it (modules.cpp) on the simulated devices: the CyberGrasp
// tendon of each finger pulls along that finger's back-of-fingertip normal from the hand stage.
#include "modules.hpp"

#include <gtest/gtest.h>

#include <array>
#include <string>

#include "hapticd/daemon/config.hpp"

namespace hapticd::daemon {
namespace {

constexpr const char* kConfig =
    "[wrist]\nkind = sim\nprofile = devices/cyberforce.ini\n"
    "[fingers]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
    "[force]\nsettings_file = force_control.ini\n";

/// Index finger pressed 2 mm into a surface below it (its proxy 2 mm above the tracked point, 500
/// N/m: 1 N), with the back of every fingertip facing `dorsal`; returns the index finger's tension
/// after the forces have armed and ramped in.
double index_tension_with_dorsal(const std::array<double, 3>& dorsal) {
  const auto cfg = parse_config(kConfig, "modules_test.ini", HAPTICD_CONFIG_DIR);
  ModuleSet m = build_modules(cfg);
  EXPECT_TRUE(m.force);
  if (!m.force) return -1.0;
  HandOutput hand{};
  TouchOutput touch{};
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    hand.fingertip_dorsal[f] = dorsal;
    auto& c = touch.fingers[f];
    c.tracked_m = {0.01 * static_cast<double>(f), 0.3, 0.2};
    c.proxy_m = c.tracked_m;
    c.stiffness_n_per_m = 500.0;  // below the device profiles' stiffness limits
    c.damping_n_s_per_m = 0.0;
  }
  m.force->set_enabled(true);
  ForceOutput out{};
  ForceSignals sig;  // fresh glove and wrist samples every tick
  sig.glove_ok = true;
  sig.wrist_tracked = true;
  const auto tick = [&] {
    sig.now_ns += 1'000'000;
    sig.glove_time_ns = sig.wrist_time_ns = sig.now_ns;
    m.force->compute(hand, touch, sig, out);
  };
  sig.now_ns = 1'000'000'000;
  for (int i = 0; i < 100; ++i)  // springs at zero: arms
    tick();
  touch.fingers[1].proxy_m[2] += 0.002;  // the surface pushes the index fingertip up
  touch.fingers[1].in_contact = true;
  for (int i = 0; i < 800; ++i)  // ramp-in 0.5 s, rate limits
    tick();
  EXPECT_FALSE(out.fault) << out.fault_name;
  EXPECT_EQ(out.finger_tension_n[0], 0.0);
  return out.finger_tension_n[1];
}

TEST(ModulesForce, TendonPullsAlongTheBackOfTheFingertip) {
  // Back of the fingertip facing up: the tendon can render the upward push, 1 N.
  EXPECT_NEAR(index_tension_with_dorsal({0.0, 0.0, 1.0}), 1.0, 1e-6);
  // Facing down (the hand turned over): the same push would need the tendon to push: nothing.
  EXPECT_EQ(index_tension_with_dorsal({0.0, 0.0, -1.0}), 0.0);
  // Facing sideways: perpendicular to the push: nothing to render.
  EXPECT_NEAR(index_tension_with_dorsal({1.0, 0.0, 0.0}), 0.0, 1e-9);
}

}  // namespace
}  // namespace hapticd::daemon
