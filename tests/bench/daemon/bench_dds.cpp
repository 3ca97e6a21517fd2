// DDS hop latency on loopback, with ddsperf's ping/pong measured in the same run as the baseline.
//   build/ci/tests/bench/daemon/bench_dds    (or build/release/...)
// A child process (forked before any DDS entity exists) echoes every sample back; the parent
// measures, with hapticd's own types and QoS:
//   BM_HandStatePingPong  write -> remote take -> write back -> take: half the round trip, and
//                         the one-way hop from the CLOCK_MONOTONIC stamps (same host); both
//                         sides wait on a waitset (a thread wake-up per hop, as our readers do).
//   BM_GloveRawPingPong   the same with the small GloveRaw type.
//   BM_PublisherHop       Publisher::try_publish (the servo thread's call) at 1 kHz -> ring ->
//                         publisher thread -> DDS -> the remote subscriber's take (one way),
//                         with the publisher thread at normal scheduling and at SCHED_FIFO 10.
//   BM_DdsperfPingPong    `ddsperf ping` / `ddsperf pong` (cyclonedds-tools), same config and
//                         domain, 12 B and 2 KiB payloads, listener (its default: the sample
//                         is handled on Cyclone's receive thread) and waitset mode: the median
//                         of its per-second p50 and p99 (half round trip).
// Every process uses config/dds/cyclonedds-loopback.xml (CYCLONEDDS_URI is set here).
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <regex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "hapticd/daemon/dds/publisher.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "loopback_dds.hpp"

namespace {

using namespace hapticd::daemon::dds;
using namespace std::chrono_literals;

constexpr std::string_view kPingTopic = "hapticd/bench/ping";
constexpr std::string_view kPongTopic = "hapticd/bench/pong";
constexpr std::string_view kSmallPingTopic = "hapticd/bench/ping_small";
constexpr std::string_view kSmallPongTopic = "hapticd/bench/pong_small";

std::uint32_t g_domain = 0;
pid_t g_echo = -1;

template <class T = HandStateMsg>
Topic bench_topic(const Participant& p, std::string_view name) {
  return Topic(p, std::string(name), descriptor<T>(), qos::state());
}

// The echo process: every sample on the ping topic or on hapticd/hand_state goes back on the
// pong topic with sample_time_ns = its arrival time here.
[[noreturn]] void run_echo() {
  const Participant p({g_domain, "", "bench-echo"});
  const Topic ping_t = bench_topic(p, kPingTopic);
  const Topic pong_t = bench_topic(p, kPongTopic);
  const Topic hand_t = make_topic<HandStateMsg>(p, kHandStateTopic);
  Reader<HandStateMsg> ping(p, ping_t, qos::state());
  Reader<HandStateMsg> hand(p, hand_t, qos::state());
  Writer<HandStateMsg> pong(p, pong_t, qos::state());
  const Topic small_ping_t = bench_topic<GloveRawMsg>(p, kSmallPingTopic);
  const Topic small_pong_t = bench_topic<GloveRawMsg>(p, kSmallPongTopic);
  Reader<GloveRawMsg> small_ping(p, small_ping_t, qos::state());
  Writer<GloveRawMsg> small_pong(p, small_pong_t, qos::state());
  const dds_entity_t ws = dds_create_waitset(p.handle());
  dds_waitset_attach(ws, dds_create_readcondition(ping.handle(), DDS_ANY_STATE), 0);
  dds_waitset_attach(ws, dds_create_readcondition(hand.handle(), DDS_ANY_STATE), 1);
  dds_waitset_attach(ws, dds_create_readcondition(small_ping.handle(), DDS_ANY_STATE), 2);
  const auto echo_small = [&](const GloveRawMsg& m, const dds_sample_info_t&) {
    GloveRawMsg out = m;
    out.sample_time_ns = monotonic_now_ns();
    small_pong.write(out);
  };
  const auto echo = [&](const HandStateMsg& m, const dds_sample_info_t&) {
    const std::uint64_t now = monotonic_now_ns();
    HandStateMsg out = m;
    out.sample_time_ns = now;
    pong.write(out);
  };
  for (;;) {
    dds_waitset_wait(ws, nullptr, 0, DDS_SECS(1));
    ping.take(echo);
    hand.take(echo);
    small_ping.take(echo_small);
    if (getppid() == 1) std::_Exit(0);  // parent gone
  }
}

struct Percentiles {
  double p50_us = 0, p99_us = 0;
};

Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  };
  return {at(0.50), at(0.99)};
}

template <class T>
bool wait_matched(const T& endpoint, std::chrono::seconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (endpoint.matched() == 0 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(10ms);
  }
  return endpoint.matched() > 0;
}

// Send time and the echo's arrival time, per type: HandState (~2 KB on the wire) uses
// tick_time_ns / sample_time_ns, GloveRaw (~100 B) publish_time_ns / sample_time_ns.
std::uint64_t& sent_ns(HandStateMsg& m) {
  return m.tick_time_ns;
}
std::uint64_t sent_ns(const HandStateMsg& m) {
  return m.tick_time_ns;
}
std::uint64_t& sent_ns(GloveRawMsg& m) {
  return m.publish_time_ns;
}
std::uint64_t sent_ns(const GloveRawMsg& m) {
  return m.publish_time_ns;
}

template <class T>
void ping_pong(benchmark::State& state, std::string_view ping_name, std::string_view pong_name) {
  const Participant p({g_domain, "", "bench"});
  const Topic ping_t = bench_topic<T>(p, ping_name);
  const Topic pong_t = bench_topic<T>(p, pong_name);
  Writer<T> ping(p, ping_t, qos::state());
  Reader<T> pong(p, pong_t, qos::state());
  if (!wait_matched(ping, 10s) || !wait_matched(pong, 10s)) {
    state.SkipWithError("echo process not matched");
    return;
  }
  std::this_thread::sleep_for(200ms);
  T msg{};
  if constexpr (std::is_same_v<T, HandStateMsg>) {
    for (int i = 0; i < 23; ++i)
      std::snprintf(msg.joint_names[i], 32, "joint_%d", i);
  }
  std::vector<double> half_rtt, one_way;
  std::uint64_t seq = 0, lost = 0;
  for (auto _ : state) {
    msg.seq = ++seq;
    sent_ns(msg) = monotonic_now_ns();
    ping.write(msg);
    bool got = false;
    const auto deadline = std::chrono::steady_clock::now() + 100ms;
    while (!got && std::chrono::steady_clock::now() < deadline) {
      if (!pong.wait(10ms)) continue;
      pong.take([&](const T& m, const dds_sample_info_t&) {
        if (m.seq != seq) return;
        const std::uint64_t now = monotonic_now_ns();
        half_rtt.push_back(static_cast<double>(now - sent_ns(m)) / 2e3);
        one_way.push_back(static_cast<double>(m.sample_time_ns - sent_ns(m)) / 1e3);
        got = true;
      });
    }
    if (!got) ++lost;
  }
  const Percentiles h = percentiles(half_rtt);
  const Percentiles o = percentiles(one_way);
  state.counters["half_rtt_p50_us"] = h.p50_us;
  state.counters["half_rtt_p99_us"] = h.p99_us;
  state.counters["one_way_p50_us"] = o.p50_us;
  state.counters["one_way_p99_us"] = o.p99_us;
  state.counters["lost"] = static_cast<double>(lost);
}

void BM_HandStatePingPong(benchmark::State& state) {
  ping_pong<HandStateMsg>(state, kPingTopic, kPongTopic);
}
BENCHMARK(BM_HandStatePingPong)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_GloveRawPingPong(benchmark::State& state) {
  ping_pong<GloveRawMsg>(state, kSmallPingTopic, kSmallPongTopic);
}
BENCHMARK(BM_GloveRawPingPong)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_PublisherHop(benchmark::State& state) {
  const Participant p({g_domain, "", "bench"});
  PublisherConfig cfg;
  for (std::size_t i = 0; i < kJoints; ++i)
    cfg.joint_names[i] = "joint_" + std::to_string(i);
  cfg.ros_mirrors = true;  // the publisher thread writes the mirrors too, as in the daemon
  cfg.sched_fifo_priority = static_cast<int>(state.range(0));  // 0: normal scheduling
  Publisher pub(p, cfg);
  const Topic pong_t = bench_topic(p, kPongTopic);
  Reader<HandStateMsg> pong(p, pong_t, qos::state());
  const std::string refused = pub.start();
  if (cfg.sched_fifo_priority == 0) {
    state.SetLabel("publisher SCHED_OTHER");
  } else {
    state.SetLabel(refused.empty() ? "publisher SCHED_FIFO" : "publisher SCHED_OTHER (refused)");
  }
  if (!wait_matched(pong, 10s)) {
    state.SkipWithError("echo process not matched");
    return;
  }
  std::this_thread::sleep_for(500ms);  // the echo's hand_state reader matches our writer
  std::vector<double> one_way;
  std::uint64_t seq = 0;
  auto next = std::chrono::steady_clock::now();
  HandStateSample s{};
  for (auto _ : state) {
    next += 1ms;  // 1 kHz, as the servo loop
    std::this_thread::sleep_until(next);
    s.seq = ++seq;
    s.tick_time_ns = monotonic_now_ns();
    pub.try_publish(s);
    if (pong.wait(0ns)) {
      pong.take([&](const HandStateMsg& m, const dds_sample_info_t&) {
        one_way.push_back(static_cast<double>(m.sample_time_ns - m.tick_time_ns) / 1e3);
      });
    }
  }
  std::this_thread::sleep_for(50ms);
  pong.take([&](const HandStateMsg& m, const dds_sample_info_t&) {
    one_way.push_back(static_cast<double>(m.sample_time_ns - m.tick_time_ns) / 1e3);
  });
  pub.stop();
  const Percentiles o = percentiles(one_way);
  state.counters["one_way_p50_us"] = o.p50_us;
  state.counters["one_way_p99_us"] = o.p99_us;
  state.counters["received"] = static_cast<double>(one_way.size());
  state.counters["ring_drops"] = static_cast<double>(pub.stats().hand_state.dropped);
}
BENCHMARK(BM_PublisherHop)
    ->ArgName("fifo_priority")
    ->Arg(0)
    ->Arg(10)
    ->Iterations(5000)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

// Runs `ddsperf pong` and `ddsperf ping` (size bytes) for a few seconds on our domain and
// config; returns the median over its per-second reports of p50 and p99.
void BM_DdsperfPingPong(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  const char* mode = state.range(1) == 0 ? "listener" : "waitset";
  const std::string dom = std::to_string(g_domain + 1);  // away from the echo process
  for (auto _ : state) {
    const pid_t pong = fork();
    if (pong == 0) {
      std::freopen("/dev/null", "w", stdout);
      execlp("ddsperf", "ddsperf", "-i", dom.c_str(), "-D", "7", "pong", mode,
             static_cast<char*>(nullptr));
      std::_Exit(127);
    }
    std::this_thread::sleep_for(300ms);
    const std::string cmd =
        "ddsperf -i " + dom + " -D 6 ping size " + std::to_string(size) + " " + mode + " 2>&1";
    FILE* f = popen(cmd.c_str(), "r");
    std::vector<double> p50s, p99s;
    const std::regex line(R"(50% ([0-9.]+)us .*99% ([0-9.]+)us)");
    char buf[512];
    std::string first_error;
    while (f && std::fgets(buf, sizeof(buf), f)) {
      std::cmatch m;
      if (std::regex_search(buf, m, line)) {
        p50s.push_back(std::stod(m[1]));
        p99s.push_back(std::stod(m[2]));
      }
    }
    if (f) pclose(f);
    kill(pong, SIGTERM);
    waitpid(pong, nullptr, 0);
    if (p50s.size() < 2) {
      state.SkipWithError("ddsperf produced no latency lines (cyclonedds-tools installed?)");
      return;
    }
    p50s.erase(p50s.begin());  // the first second includes discovery
    p99s.erase(p99s.begin());
    std::sort(p50s.begin(), p50s.end());
    std::sort(p99s.begin(), p99s.end());
    state.counters["half_rtt_p50_us"] = p50s[p50s.size() / 2];
    state.counters["half_rtt_p99_us"] = p99s[p99s.size() / 2];
    state.counters["seconds"] = static_cast<double>(p50s.size());
  }
}
BENCHMARK(BM_DdsperfPingPong)
    ->ArgNames({"size", "waitset"})
    ->Args({12, 0})
    ->Args({2048, 0})
    ->Args({12, 1})
    ->Args({2048, 1})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  hapticd::daemon::dds::test::use_loopback_config();  // loopback only, for us and for ddsperf
  g_domain = 20 + static_cast<std::uint32_t>(getpid()) % 200;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  g_echo = fork();
  if (g_echo == 0) run_echo();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  kill(g_echo, SIGTERM);
  waitpid(g_echo, nullptr, 0);
  return 0;
}
