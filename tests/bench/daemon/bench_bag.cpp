// The bag writer's cost per second of session (docs/BENCHMARKS.md, "Recording"): what the recorder
// (hapticd-record, or the daemon's [record] thread) spends in sqlite for the messages of one second
// of the simulated daemon at full rate, by sqlite page size, in the same run. Run:
// build/ci/bin/bench_bag
#include <benchmark/benchmark.h>
#include <time.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "hapticd/daemon/bag/topics.hpp"
#include "hapticd/daemon/bag/writer.hpp"

namespace {

namespace bag = hapticd::daemon::bag;

double thread_cpu_s() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

/// One 1 kHz tick of the daemon's topics as recorded (the serialized sizes in a bag hapticd-record
/// wrote of the simulated daemon: hand_state 2 140 B, contacts 708, joint_states 748,
/// force_command 108, wrist_pose 84, wrist_wrench 76; the glove's 100 Hz records, 108 B, every
/// tenth tick).
struct TickMix {
  std::size_t topic;
  std::size_t bytes;
};
constexpr TickMix kTick[] = {{1, 2140}, {2, 108}, {3, 708}, {8, 748}, {9, 84}, {10, 76}};

// Args: sqlite page size; ticks (1 ms each) of session written.
void BM_BagWriterPerSessionSecond(benchmark::State& state) {
  const int page = static_cast<int>(state.range(0));
  const auto ticks = static_cast<std::uint64_t>(state.range(1));
  std::vector<const bag::BagTopic*> topics;
  for (const auto& t : bag::all_topics())
    topics.push_back(&t);
  std::vector<std::uint8_t> payload(4096, 0x5a);
  payload[0] = 0;
  payload[1] = 1;
  const auto root =
      std::filesystem::temp_directory_path() / ("hapticd_bench_bag_" + std::to_string(::getpid()));
  double cpu = 0;
  std::uintmax_t bytes = 0;
  int run = 0;
  for (auto _ : state) {
    const auto dir = root / std::to_string(run++);
    std::filesystem::remove_all(dir);
    const double c0 = thread_cpu_s();
    {
      bag::BagWriter::Options o;
      o.page_size = page;
      bag::BagWriter w(dir, topics, o);
      std::int64_t t = 1'700'000'000'000'000'000;
      for (std::uint64_t k = 0; k < ticks; ++k, t += 1'000'000) {
        for (const auto& m : kTick) {
          if (!w.write(m.topic, t, std::span(payload.data(), m.bytes))) {
            state.SkipWithError(w.error().c_str());
            return;
          }
        }
        if (k % 10 == 0) (void)w.write(0, t, std::span(payload.data(), 108));
      }
      w.close();
    }
    cpu += thread_cpu_s() - c0;
    bytes = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      bytes += e.file_size();
    std::filesystem::remove_all(dir);
  }
  std::filesystem::remove_all(root);
  const double session_s = static_cast<double>(ticks) * 1e-3 * static_cast<double>(run);
  // CPU of this thread (sqlite's work and its write(2)s) per second of session: % of one core.
  state.counters["cpu_pct_of_core"] = cpu / session_s * 100.0;
  state.counters["bag_bytes_per_s"] =
      static_cast<double>(bytes) / (static_cast<double>(ticks) * 1e-3);
}
BENCHMARK(BM_BagWriterPerSessionSecond)
    ->ArgsProduct({{4096, 16384, 65536}, {10000}})
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
