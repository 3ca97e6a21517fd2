// The udp force-device path's round trip (docs/BENCHMARKS.md, "The udp force-device path"): the
// udp plug-in (this process, its C table) and hapticd-force-bridge serving the sim wrist, on
// loopback (path:0) and across a veth between two network namespaces (path:1, tests/support/
// netns.hpp; needs root). Each iteration is one servo-like tick at 1 kHz: a COMMAND sent, then the
// plug-in polled until the STATE echoing it has come back. Reported, per tick:
//   echo_*:    COMMAND sent -> its echo taken (includes the bridge holding it until its next
//              period: up to 1 ms, so about 0.5 ms of it is the bridge's loop, not the network);
//   net_rtt_*: the same less the bridge's hold (the STATE's echo_hold_ns): the network's round
//              trip as the protocol sees it, the figure to set beside ping's;
//   ping_*:    `ping -i 0.002` over the same path in the same run (ICMP echo, the kernel
//   answering).
// Run: /work/bin/quiet build/ci/bin/bench_force_udp
#include <benchmark/benchmark.h>
#include <sys/prctl.h>

#include <algorithm>
#include <chrono>
#include <thread>
#include <vector>

#include "netns.hpp"
#include "run_tool.hpp"
#include "udp_support.hpp"

namespace {

using namespace std::chrono_literals;
namespace ut = hapticd::test::udp_test;

const std::string kWristProfile = HAPTICD_CONFIG_DIR "/devices/cyberforce.ini";
constexpr int kTicks = 3000;
constexpr int kPings = 500;

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

/// ping's per-reply times (ms -> us) from its output.
std::vector<double> ping_times_us(const std::string& out) {
  std::vector<double> t;
  for (std::size_t at = out.find("time="); at != std::string::npos;
       at = out.find("time=", at + 5)) {
    t.push_back(std::stod(out.substr(at + 5)) * 1000.0);
  }
  return t;
}

std::string find_ping() {
  for (const char* p : {"/usr/bin/ping", "/bin/ping", "/usr/sbin/ping"}) {
    if (std::filesystem::exists(p)) return p;
  }
  return "";
}

void BM_UdpRoundTrip(benchmark::State& state) {
  const bool veth = state.range(0) == 1;
  const std::string ping = find_ping();
  if (ping.empty()) return state.SkipWithError("no ping (iputils-ping, tools/setup-deps)");
  hapticd::test::TempDir dir;
  std::unique_ptr<hapticd::test::NetnsPair> net;
  std::string why;
  if (veth) {
    net = hapticd::test::NetnsPair::create({"10.200.18.1", "10.200.18.2"}, why);
    if (!net) return state.SkipWithError(("no namespaces: " + why).c_str());
  }
  const std::string addr = veth ? net->a().address : "127.0.0.1";
  const std::string listen = addr + (veth ? ":7510" : ":0");
  ut::BridgeProcess bridge(dir, kWristProfile, "sim", "", 50, listen,
                           veth ? net->command_in(net->a(), ut::kBridgeExe, {})
                                : std::vector<std::string>{ut::kBridgeExe});
  // ping over the same path, just before (the plug-in not yet open: a session idle for its ping
  // would end).
  std::vector<std::string> ping_cmd{ping, "-n", "-c", std::to_string(kPings), "-i", "0.002", addr};
  if (veth)
    ping_cmd =
        net->command_in(net->b(), ping, {"-n", "-c", std::to_string(kPings), "-i", "0.002", addr});
  const auto pr = hapticd::daemon::dds::test::run_command(ping_cmd, 60s);
  const std::vector<double> ping_us = ping_times_us(pr.out);
  if (ping_us.size() < kPings / 2)
    return state.SkipWithError(("ping failed: " + pr.out + pr.err).c_str());

  ut::UdpPlugin p;
  {
    std::unique_ptr<hapticd::test::NetnsPair::Enter> in_b;
    if (veth) in_b = std::make_unique<hapticd::test::NetnsPair::Enter>(*net, net->b());
    const std::string err =
        p.open("bridge=" + addr + ":" + std::to_string(bridge.port()) + " watchdog_periods=50",
               hapticd::drivers::load_force_device_profile(kWristProfile));
    if (!err.empty()) return state.SkipWithError(err.c_str());
  }
  // The poll below sleeps 10 us between looks: without this, the default 50 us timer slack
  // would be most of what is measured.
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  std::vector<double> echo_us, net_us;
  echo_us.reserve(kTicks);
  net_us.reserve(kTicks);
  const double f[3] = {0.5, 0.0, 0.0};
  std::uint64_t missed = 0;
  for (auto _ : state) {
    auto next = std::chrono::steady_clock::now();
    for (int i = 0; i < kTicks; ++i) {
      next += 1ms;
      std::this_thread::sleep_until(next);
      (void)p.t().write_wrist(p.h(), f);
      const std::uint32_t sent = p.stats().last_sent_seq;
      const std::uint64_t t0 = ut::now_ns();
      bool back = false;
      while (ut::now_ns() - t0 < 20'000'000) {  // 20 ms: then it is counted as missed
        (void)p.t().health(p.h());
        const auto st = p.stats();
        if (st.last_echo_seq >= sent) {
          echo_us.push_back(static_cast<double>(ut::now_ns() - t0) / 1e3);
          net_us.push_back(static_cast<double>(st.last_rtt_ns) / 1e3);
          back = true;
          break;
        }
        std::this_thread::sleep_for(10us);
      }
      if (!back) ++missed;
    }
  }
  state.counters["echo_p50_us"] = percentile(echo_us, 0.5);
  state.counters["echo_p99_us"] = percentile(echo_us, 0.99);
  state.counters["net_rtt_p50_us"] = percentile(net_us, 0.5);
  state.counters["net_rtt_p99_us"] = percentile(net_us, 0.99);
  state.counters["ping_p50_us"] = percentile(ping_us, 0.5);
  state.counters["ping_p99_us"] = percentile(ping_us, 0.99);
  state.counters["net_rtt_p50_over_ping_p50"] =
      percentile(net_us, 0.5) / std::max(1e-9, percentile(ping_us, 0.5));
  state.counters["missed"] = static_cast<double>(missed);
  state.SetLabel(veth ? "veth between two namespaces" : "loopback");
}
BENCHMARK(BM_UdpRoundTrip)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("path")
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
