// The bound on a force-device fault, from its first sign to zero force, by where the device is:
// in the daemon's process, or behind a udp link to a hapticd-force-bridge. The force controller,
// hapticd-soak and docs/FORCE_DEVICES.md ("Fault bounds") take it from here.
//
// In-process a device's error is seen on the tick it happens: zero within kFaultToZero_ns of its
// first sign (the last good wrist sample; for the fingers, which have no sample, the daemon's last
// good tick). Behind a bridge the error reaches the daemon in a STATE (udp_protocol.hpp): the
// bridge sends one on each COMMAND and at each of its own periods without one, so the STATE that
// carries the error leaves at most one bridge period after the one carrying the last good sample,
// and arrives one hop later. For the wrist both are inside the interval the daemon times (the
// last good sample's time is the bridge's, carried back: docs/FORCE_DEVICES.md, "Timing"):
// detection = bridge period + hop. The protocol bounds no hop (a STATE of any delay under its
// 1 s checks is taken), but a wrist sample older than wrist_stale_input_s faults (stale_wrist)
// whatever the link does, so the link's detection time is min(bridge period + hop,
// wrist_stale_input_s); with no stated hop bound, wrist_stale_input_s. The fingers' interval
// starts at the daemon's own tick (no sample time crosses the link), so the link adds nothing
// to it.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>

#include "hapticd/force_control/controller.hpp"

namespace hapticd::force {

enum class DeviceLink : std::uint8_t {
  kInProcess,  ///< a plug-in in the daemon's process (sim, vht)
  kUdp,        ///< the udp plug-in to a hapticd-force-bridge
};

/// A hop no link states a bound for: the wrist's stale check is then what bounds the link.
inline constexpr std::uint64_t kHopUnbounded_ns = std::numeric_limits<std::uint64_t>::max();

struct DeviceFaultTiming {
  DeviceLink link = DeviceLink::kInProcess;
  bool wrist = true;                            ///< the CyberForce (false: the CyberGrasp)
  std::uint64_t bridge_period_ns = 1'000'000;   ///< the bridge's profile's 1 / loop_rate_hz
  std::uint64_t wrist_stale_ns = 10'000'000;    ///< force_control.ini wrist_stale_input_s
  std::uint64_t max_hop_ns = kHopUnbounded_ns;  ///< the link's one-way delay, where stated
};

/// What the link adds to a device error's interval from its first sign to zero force (0 in
/// process, and for the fingers).
[[nodiscard]] constexpr std::uint64_t device_fault_detection_ns(
    const DeviceFaultTiming& t) noexcept {
  if (t.link == DeviceLink::kInProcess || !t.wrist) return 0;
  const std::uint64_t carried = t.max_hop_ns >= kHopUnbounded_ns - t.bridge_period_ns
                                    ? kHopUnbounded_ns
                                    : t.bridge_period_ns + t.max_hop_ns;
  return std::min(carried, t.wrist_stale_ns);
}

/// The bound from a device error's first sign to zero force: the link's detection time plus
/// kFaultToZero_ns (10 ms in process; 20 ms for the wrist behind a bridge as shipped).
[[nodiscard]] constexpr std::uint64_t device_fault_bound_ns(const DeviceFaultTiming& t) noexcept {
  return device_fault_detection_ns(t) + kFaultToZero_ns;
}

}  // namespace hapticd::force
