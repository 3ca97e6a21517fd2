// force_control/include/hapticd/force_control/fault_bounds.hpp: a device error's bound from its
// first sign to zero force, in process and behind a udp bridge.
#include "hapticd/force_control/fault_bounds.hpp"

#include <gtest/gtest.h>

namespace hapticd::force {
namespace {

constexpr std::uint64_t kMs = 1'000'000;

DeviceFaultTiming udp(bool wrist, std::uint64_t wrist_stale_ns, std::uint64_t hop_ns) {
  DeviceFaultTiming t;
  t.link = DeviceLink::kUdp;
  t.wrist = wrist;
  t.bridge_period_ns = 1 * kMs;
  t.wrist_stale_ns = wrist_stale_ns;
  t.max_hop_ns = hop_ns;
  return t;
}

TEST(FaultBounds, InProcessADeviceErrorHasNoDetectionTime) {
  for (bool wrist : {true, false}) {
    DeviceFaultTiming t;
    t.wrist = wrist;
    EXPECT_EQ(device_fault_detection_ns(t), 0U);
    EXPECT_EQ(device_fault_bound_ns(t), kFaultToZero_ns);
  }
  // The controller's bound for a device error is that one.
  static_assert(device_fault_bound_ns({.link = DeviceLink::kInProcess}) == 10 * kMs);
}

TEST(FaultBounds, BehindABridgeTheWristAddsOneBridgePeriodAndTheHop) {
  // A stated hop: the STATE carrying the error leaves one bridge period after the last good one
  // and arrives one hop later.
  EXPECT_EQ(device_fault_detection_ns(udp(true, 10 * kMs, 2 * kMs)), 3 * kMs);
  EXPECT_EQ(device_fault_bound_ns(udp(true, 10 * kMs, 2 * kMs)), 13 * kMs);
  DeviceFaultTiming slow = udp(true, 10 * kMs, 0);
  slow.bridge_period_ns = 4 * kMs;  // a 250 Hz unit
  EXPECT_EQ(device_fault_detection_ns(slow), 4 * kMs);
}

TEST(FaultBounds, TheWristsStaleCheckBoundsAnyLink) {
  // A hop longer than the stale check, or none stated: stale_wrist faults first.
  EXPECT_EQ(device_fault_detection_ns(udp(true, 10 * kMs, 50 * kMs)), 10 * kMs);
  EXPECT_EQ(device_fault_bound_ns(udp(true, 10 * kMs, kHopUnbounded_ns)), 20 * kMs);
  EXPECT_EQ(device_fault_bound_ns(udp(true, 5 * kMs, kHopUnbounded_ns)), 15 * kMs);
  EXPECT_EQ(device_fault_bound_ns(udp(true, 30 * kMs, kHopUnbounded_ns)), 40 * kMs);
}

TEST(FaultBounds, TheFingersIntervalHoldsNoLinkTime) {
  // Timed from the daemon's own last good tick: the link is before it.
  EXPECT_EQ(device_fault_detection_ns(udp(false, 10 * kMs, kHopUnbounded_ns)), 0U);
  EXPECT_EQ(device_fault_bound_ns(udp(false, 10 * kMs, 2 * kMs)), kFaultToZero_ns);
}

}  // namespace
}  // namespace hapticd::force
