// The udp force-device plug-in and hapticd-force-bridge across a pair of network namespaces
// joined by a veth (tests/support/netns.hpp): the bridge (sim devices) in one, the plug-in in the
// other (this process, its socket made inside that namespace). Forces reach the bridge's device,
// the wrist pose comes back; a cut link (the veth set down, or netem loss 100 %) faults the
// plug-in's device and zeroes the bridge's within their watchdogs; with netem loss and delay the
// forces still arrive and the pose still comes back. Skipped, with the reason, where namespaces
// (or, for the netem cases, the kernel's sch_netem) are not available.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "netns.hpp"
#include "time_scale.hpp"
#include "udp_support.hpp"

namespace hapticd::test::udp_test {
namespace {

using namespace std::chrono_literals;

const std::string kWristProfile = HAPTICD_CONFIG_DIR "/devices/cyberforce.ini";
const std::string kMotion = "motion=" HAPTICD_CONFIG_DIR "/motions/wrist-explore-demo.ini";
constexpr std::uint64_t kPeriodNs = 1'000'000;
constexpr std::uint16_t kPort = 7510;  ///< the bridge's default; the namespaces are the test's own

std::string ip_program() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"}) {
    if (std::filesystem::exists(p)) return p;
  }
  return "ip";
}

void set_link(const NetnsSide& side, bool up) {
  (void)run_iproute({ip_program(), "-n", side.ns, "link", "set", side.ifname, up ? "up" : "down"});
}

/// The bridge in namespace a, the plug-in opened in namespace b.
class Across {
 public:
  Across(const NetnsPair& net, unsigned watchdog)
      : watchdog_(watchdog),
        bridge_(dir_, kWristProfile, "sim", kMotion, watchdog,
                net.a().address + ":" + std::to_string(kPort),
                net.command_in(net.a(), kBridgeExe, {})) {
    const NetnsPair::Enter in_b(net, net.b());
    msg_ = plugin_.open("bridge=" + net.a().address + ":" + std::to_string(kPort) +
                            " watchdog_periods=" + std::to_string(watchdog) + " handshake_ms=5000",
                        drivers::load_force_device_profile(kWristProfile));
  }
  [[nodiscard]] const std::string& open_error() const { return msg_; }
  UdpPlugin& plugin() { return plugin_; }
  BridgeProcess& bridge() { return bridge_; }
  [[nodiscard]] unsigned watchdog() const { return watchdog_; }

  /// Ticks at 1 kHz, writing `f` and reading the pose, for `n` ticks; the reads that were OK.
  int tick(int n, const double f[3]) {
    int ok = 0;
    auto next = std::chrono::steady_clock::now();
    hapticd_force_wrist_sample s{};
    for (int i = 0; i < n; ++i) {
      next += 1ms;
      std::this_thread::sleep_until(next);
      (void)plugin_.health_as_the_daemon();
      if (plugin_.t().read_wrist(plugin_.h(), &s) == HAPTICD_FORCE_OK) {
        ++ok;
        last_ = s;
      }
      (void)plugin_.t().write_wrist(plugin_.h(), f);
    }
    return ok;
  }
  [[nodiscard]] const hapticd_force_wrist_sample& last_sample() const { return last_; }

  /// Ticks until the plug-in's health is ERROR; the time from `since` to that tick, and the
  /// longest gap between two ticks in `gap` (the bound is checked on the ticks' timeline).
  std::uint64_t until_fault(std::uint64_t since, std::uint64_t& gap, const double f[3]) {
    std::uint64_t fault_ns = 0;
    gap = tick_until(
        [&](std::uint64_t t) {
          (void)plugin_.t().write_wrist(plugin_.h(), f);
          if (plugin_.t().health(plugin_.h()) != HAPTICD_FORCE_HEALTH_ERROR) return false;
          fault_ns = t;
          return true;
        },
        10s);
    return fault_ns == 0 ? UINT64_MAX : fault_ns - since;
  }

  /// The "last X ms before this zero" of the bridge's first watchdog line after byte `from` of
  /// its output (negative: no such line within 10 s).
  double bridge_zero_after_ms(std::size_t from) {
    const bool seen = eventually(
        [&] {
          const std::string out = bridge_.output();
          return out.size() > from && out.find("watchdog: no command", from) != std::string::npos;
        },
        10000ms);
    if (!seen) return -1;
    const std::string out = bridge_.output();
    const auto at = out.find("(last ", out.find("watchdog: no command", from));
    return at == std::string::npos ? -1 : std::stod(out.substr(at + 6));
  }
  /// Ticks (as the daemon: recovering) until the plug-in is healthy; false after 10 s.
  bool healthy() {
    const double f[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < 400 * kTimeScale; ++i) {
      if (tick(25, f) > 0 && plugin_.t().health(plugin_.h()) == HAPTICD_FORCE_HEALTH_OK)
        return true;
    }
    return false;
  }

 private:
  unsigned watchdog_;
  TempDir dir_;
  BridgeProcess bridge_;
  UdpPlugin plugin_;
  std::string msg_;
  hapticd_force_wrist_sample last_{};
};

void expect_forces_and_pose(Across& x, int ticks, int min_ok) {
  const double f[3] = {1.25, 0.0, -0.5};
  const int ok = x.tick(ticks, f);
  EXPECT_GE(ok, min_ok) << x.bridge().output();
  const auto st = x.plugin().stats();
  EXPECT_EQ(st.last_applied_n[0], f[0]) << "the force reached the bridge's device";
  EXPECT_EQ(st.last_applied_n[2], f[2]);
  const auto prof = drivers::load_force_device_profile(kWristProfile);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_GE(x.last_sample().position_m[i], prof.workspace_min_m[i] - 0.05);
    EXPECT_LE(x.last_sample().position_m[i], prof.workspace_max_m[i] + 0.05);
  }
  EXPECT_GT(x.last_sample().time_ns, 0u);
}

/// The cut: both sides zero within their watchdogs (plus one period; the plug-in's on the
/// ticks' timeline, the bridge's as it measured it, with a scaled margin for its own lateness).
/// `in_flight_ns`: the link's one-way delay. A state already on the delayed link when it is cut
/// still arrives that much later (netem's queue and the relay's both deliver what they hold), so
/// the plug-in's watchdog may start that much after the cut.
void expect_cut_zeroes_both(Across& x, const std::function<void()>& cut,
                            std::uint64_t in_flight_ns = 0) {
  const double f[3] = {1.0, 0.0, 0.0};
  ASSERT_TRUE(x.healthy()) << x.plugin().reason();
  const std::size_t from = x.bridge().output().size();
  cut();  // `ip` or `tc` in a child: the link is cut somewhere in there, surely by its end
  const std::uint64_t at = now_ns();
  std::uint64_t gap = 0;
  const std::uint64_t fault = x.until_fault(at, gap, f);
  // A state in the socket is taken at the next tick, the watchdog seen at the first tick after
  // its time: a loaded machine's late tick adds its gap to each.
  const std::uint64_t bound = x.watchdog() * kPeriodNs + kPeriodNs + 2 * gap + in_flight_ns;
  EXPECT_LE(fault, bound) << "plug-in faulted " << fault / 1e6 << " ms after the cut";
  EXPECT_NE(x.plugin().reason().find("no state from the bridge"), std::string::npos)
      << x.plugin().reason();
  const double zero_ms = x.bridge_zero_after_ms(from);
  EXPECT_GE(zero_ms, x.watchdog() - 0.001) << x.bridge().output();
  EXPECT_LE(zero_ms, x.watchdog() + 1.0 + scaled(50ms).count()) << x.bridge().output();
}

TEST(ForceUdpNetns, ForcesCrossTheVethAndACutLinkZeroesBothSides) {
  std::string why;
  const auto net = NetnsPair::create({"10.200.16.1", "10.200.16.2"}, why);
  if (!net) GTEST_SKIP() << why;
  Across x(*net, 20);
  ASSERT_EQ(x.open_error(), "") << x.bridge().output();
  expect_forces_and_pose(x, 500, 250);
  EXPECT_GT(x.plugin().stats().last_rtt_ns, 0u);
  expect_cut_zeroes_both(x, [&] { set_link(net->b(), false); });
  // The link back: the plug-in's recover() opens a new session.
  set_link(net->b(), true);
  const double f[3] = {0.5, 0.0, 0.0};
  EXPECT_TRUE(x.healthy()) << x.bridge().output();
  (void)x.tick(50, f);
  EXPECT_EQ(x.plugin().stats().last_applied_n[0], 0.5) << "forces reach the bridge again";
  EXPECT_GE(x.plugin().stats().sessions, 2u);
}

// Loss and delay on the link: tc netem on the veth where the kernel has sch_netem, else the same
// model in the pair's relay link (NetnsPair::create_impaired), so the check runs on either.
TEST(ForceUdpNetns, WithLossAndDelayForcesArriveAndLoss100ZeroesBothSides) {
  Netem lossy;
  lossy.loss_percent = 10;
  lossy.delay_ms = 2;
  std::string why, why_relay;
  const auto net =
      NetnsPair::create_impaired({"10.200.17.1", "10.200.17.2"}, lossy, why, why_relay);
  if (!net) GTEST_SKIP() << why;
  if (!why_relay.empty())
    std::printf("impairment applied by the relay link, not tc netem: %s\n", why_relay.c_str());
  Across x(*net, 50);
  ASSERT_EQ(x.open_error(), "") << x.bridge().output();
  expect_forces_and_pose(x, 1000, 500);
  const auto st = x.plugin().stats();
  EXPECT_GT(st.lost, 0u) << "the impaired link lost no state in 1000";
  EXPECT_GE(st.last_rtt_ns, 3'500'000u) << "the impairment's 2 ms each way";
  Netem cut;
  cut.loss_percent = 100;
  expect_cut_zeroes_both(
      x,
      [&] {
        net->impair(net->a(), cut);
        net->impair(net->b(), cut);
      },
      static_cast<std::uint64_t>(lossy.delay_ms) * 1'000'000u);
}

}  // namespace
}  // namespace hapticd::test::udp_test
