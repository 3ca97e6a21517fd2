// What DDS Security costs on the hand-state hop (docs/SECURITY.md, docs/BENCHMARKS.md "DDS
// Security"): hapticd/hand_state written by a participant authenticated as /hapticd/daemon, read
// by another process authenticated as /hapticd/viewer, one way, from the writer's
// CLOCK_MONOTONIC stamp to the reader's take (same host). Three set-ups in the same run:
//   BM_HandStateHop/0  security off (the baseline)
//   BM_HandStateHop/1  governance with topic data and metadata SIGNed (discovery encrypted, RTPS
//                      messages signed)
//   BM_HandStateHop/2  the same with topic data and metadata ENCRYPTed (SROS2's default)
// Each repetition starts a reader process (this binary, re-executed with --reader), waits for it to
// match (the handshake, untimed), then writes 2000 samples 1 ms apart. Keystores are made fresh in
// a temporary folder. Loopback only (config/dds/cyclonedds-loopback.xml).
//   build/ci/bin/bench_dds_security --benchmark_repetitions=5
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/daemon/dds/publisher.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/tools/domain_claim.hpp"
#include "keystore.hpp"

namespace {

using namespace hapticd::daemon::dds;
using namespace std::chrono_literals;
namespace ks = hapticd::tools::keystore;
namespace fs = std::filesystem;

constexpr int kSamples = 2000;
std::uint32_t g_domain = 0;
fs::path g_dir;
std::string g_self;

// A participant of this run's domain in set-up `mode` as `enclave` (no security for mode 0).
ParticipantConfig participant(int mode, const char* name, const char* enclave) {
  ParticipantConfig pc;
  pc.domain_id = g_domain;
  pc.name = name;
  if (mode != 0) {
    pc.security = {SecurityMode::enforce, (g_dir / (mode == 1 ? "sign" : "encrypt")).string(),
                   enclave};
  }
  return pc;
}

// The reader process: takes hand states until kSamples arrived or 60 s passed, prints
// "p50_us p99_us received".
int run_reader(int mode) {
  const Participant p(participant(mode, "bench-reader", "/hapticd/viewer"));
  const Topic t = make_topic<HandStateMsg>(p, kHandStateTopic);
  Reader<HandStateMsg> r(p, t, qos::state().keep_last(64));
  std::vector<double> us;
  const auto end = std::chrono::steady_clock::now() + 60s;
  while (us.size() < static_cast<std::size_t>(kSamples) && std::chrono::steady_clock::now() < end) {
    if (!r.wait(100ms)) continue;
    r.take([&](const HandStateMsg& m, const dds_sample_info_t&) {
      us.push_back(static_cast<double>(monotonic_now_ns() - m.tick_time_ns) / 1e3);
    });
  }
  std::sort(us.begin(), us.end());
  const auto at = [&](double q) {
    return us.empty() ? 0.0 : us[std::min(us.size() - 1, static_cast<std::size_t>(q * us.size()))];
  };
  std::printf("%.3f %.3f %zu\n", at(0.5), at(0.99), us.size());
  return 0;
}

void BM_HandStateHop(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  state.SetLabel(mode == 0 ? "security off" : mode == 1 ? "data SIGN" : "data ENCRYPT");
  for (auto _ : state) {
    state.PauseTiming();
    int out[2];
    if (::pipe(out) != 0) {
      state.SkipWithError("pipe");
      return;
    }
    const pid_t child = ::fork();
    if (child == 0) {
      ::dup2(out[1], 1);
      ::close(out[0]);
      const std::string m = std::to_string(mode);
      ::execl(g_self.c_str(), g_self.c_str(), "--reader", m.c_str(), g_dir.c_str(),
              std::to_string(g_domain).c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(out[1]);
    {
      const Participant p(participant(mode, "bench-writer", "/hapticd/daemon"));
      const Topic t = make_topic<HandStateMsg>(p, kHandStateTopic);
      Writer<HandStateMsg> w(p, t, qos::state());
      const auto end = std::chrono::steady_clock::now() + 30s;
      while (w.matched() == 0 && std::chrono::steady_clock::now() < end)
        std::this_thread::sleep_for(10ms);
      if (w.matched() == 0) {
        ::kill(child, SIGKILL);
        ::waitpid(child, nullptr, 0);
        state.SkipWithError("reader not matched within 30 s");
        return;
      }
      std::this_thread::sleep_for(300ms);
      state.ResumeTiming();
      HandStateMsg msg{};
      for (int i = 0; i < 23; ++i)
        std::snprintf(msg.joint_names[i], 32, "joint_%d", i);
      auto next = std::chrono::steady_clock::now();
      for (int i = 0; i < kSamples + 200; ++i) {
        msg.seq = static_cast<std::uint64_t>(i + 1);
        msg.tick_time_ns = monotonic_now_ns();
        w.write(msg);
        next += 1ms;
        std::this_thread::sleep_until(next);
      }
      state.PauseTiming();
    }
    char buf[128] = {};
    std::FILE* f = ::fdopen(out[0], "r");
    const bool got = f != nullptr && std::fgets(buf, sizeof buf, f) != nullptr;
    if (f != nullptr) std::fclose(f);
    ::waitpid(child, nullptr, 0);
    double p50 = 0, p99 = 0;
    std::size_t received = 0;
    if (!got || std::sscanf(buf, "%lf %lf %zu", &p50, &p99, &received) != 3) {
      state.SkipWithError("no result from the reader");
      return;
    }
    state.counters["one_way_p50_us"] = p50;
    state.counters["one_way_p99_us"] = p99;
    state.counters["received"] = static_cast<double>(received);
    state.ResumeTiming();
  }
}
BENCHMARK(BM_HandStateHop)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  const std::string uri =
      std::string("file://") + HAPTICD_CONFIG_DIR + "/dds/cyclonedds-loopback.xml";
  setenv("CYCLONEDDS_URI", uri.c_str(), 1);
  g_self = fs::read_symlink("/proc/self/exe").string();
  if (argc == 5 && std::string(argv[1]) == "--reader") {
    g_dir = argv[3];
    g_domain = static_cast<std::uint32_t>(std::stoul(argv[4]));
    return run_reader(std::atoi(argv[2]));
  }
  const auto claim = hapticd::tools::claim_domain(20, 200, static_cast<std::uint32_t>(getpid()));
  g_domain = claim.id();
  std::string tmpl = (fs::temp_directory_path() / "hapticd-bench-sec-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) return 1;
  g_dir = tmpl;
  for (const auto& [name, protection] :
       {std::pair{"sign", ks::Protection::sign}, std::pair{"encrypt", ks::Protection::encrypt}}) {
    ks::create(g_dir / name, {protection});
    ks::add_enclave(g_dir / name, "/hapticd/daemon", {ks::Role::daemon});
    ks::add_enclave(g_dir / name, "/hapticd/viewer", {ks::Role::viewer});
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  fs::remove_all(g_dir, ec);
  return 0;
}
