// Fuzzes ForceController::step with arbitrary inputs (any bit pattern in every double, any
// counters, any sequence of enable / disable / clear_fault / trip) and aborts when a command
// leaves the limits, a tension pushes, a value is not finite, or a fault ramp grows the force.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "force_fixtures.hpp"
#include "hapticd/force_control/controller.hpp"

namespace {

using namespace hapticd::force;

struct Reader {
  const std::uint8_t* p;
  std::size_t n;
  bool take(void* out, std::size_t k) {
    if (n < k) return false;
    std::memcpy(out, p, k);
    p += k;
    n -= k;
    return true;
  }
  /// A double: half the time a raw bit pattern, else a plausible small value.
  double value(double scale) {
    std::uint8_t mode = 0;
    if (!take(&mode, 1)) return 0.0;
    if (mode & 1) {
      double d = 0.0;
      take(&d, sizeof d);
      return d;
    }
    std::int16_t v = 0;
    take(&v, sizeof v);
    return scale * v / 32768.0;
  }
};

// The tests' CyberForce + CyberGrasp limits with this target's shorter thermal time constants
// (0.5 s where the tests have 2 s).
Limits fuzz_limits() {
  Limits l = hapticd::force::testing::test_limits();
  l.wrist_thermal_time_constant_s = 0.5;
  l.finger_thermal_time_constant_s = 0.5;
  return l;
}

double magnitude(const ForceCommand& c) {
  double m = c.wrist_force_n.norm();
  for (double t : c.finger_tension_n)
    m = std::max(m, t);
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Limits limits = fuzz_limits();
  Settings settings;
  settings.ramp_in_s = 0.003;
  settings.near_zero_ticks = 2;
  ForceController ctl(limits, settings, 1000.0);
  Reader r{data, size};
  ForceInput in;
  ForceCommand out;
  ForceCommand prev;
  std::uint64_t now_ns = 1'000'000'000;
  while (r.n > 0) {
    std::uint8_t op = 0;
    r.take(&op, 1);
    switch (op & 7) {
      case 0:
        (void)ctl.enable();
        break;
      case 1:
        ctl.disable();
        break;
      case 2:
        (void)ctl.clear_fault();
        break;
      case 3:
        if ((op >> 3) == 0) ctl.trip(FaultReason::kExternal);
        break;
      default:
        break;
    }
    const std::size_t tip = (op >> 3) % kFingerCount;
    FingertipInput& t = in.fingertips[tip];
    for (int k = 0; k < 3; ++k) {
      t.tracked_m[k] = r.value(0.05);
      t.proxy_m[k] = t.tracked_m[k] + r.value(0.01);
      t.tracked_velocity_m_s[k] = r.value(0.5);
      t.tendon_direction[k] = r.value(1.0);
      in.wrist_velocity_m_s[k] = r.value(0.5);
    }
    t.stiffness_n_per_m = r.value(4000.0);
    t.damping_n_s_per_m = r.value(10.0);
    t.in_contact = (op & 0x40) != 0;
    std::uint8_t flags = 0;
    r.take(&flags, 1);
    in.wrist_device_ok = (flags & 1) == 0;
    in.finger_device_ok = (flags & 2) == 0;
    in.glove_ok = (flags & 0x10) == 0;
    in.overrun_streak = (flags >> 2) & 3;
    now_ns += 1'000'000;
    in.now_ns = now_ns;
    in.glove_time_ns = (flags & 0x80) ? now_ns - 100'000'000 : now_ns;
    in.wrist_time_ns = (flags & 0x40) ? now_ns - 100'000'000 : now_ns;

    prev = out;
    const State before = ctl.state();
    (void)ctl.step(in, out);
    if (!within_limits(out, limits)) std::abort();
    for (double v : out.finger_tension_n) {
      if (!(v >= 0.0)) std::abort();
    }
    const State after = ctl.state();
    if ((before == State::kFaultStopping || before == State::kFaulted) &&
        magnitude(out) > magnitude(prev) + 1e-12) {
      std::abort();
    }
    if (after == State::kFaulted && magnitude(out) != 0.0) std::abort();
  }
  return 0;
}
