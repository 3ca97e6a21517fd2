// The daemon's loop: tick compute time (real modules, no touch stage), servo wake-up latency
// against cyclictest in the same run, and glove record arrival -> hand state at a DDS subscriber.
#include <benchmark/benchmark.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "hapticd/calibration/calibration.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "hapticd/tools/domain_claim.hpp"
#include "modules.hpp"
#include "rt.hpp"
#include "servo.hpp"

namespace hd = hapticd::daemon;
namespace {

std::string write_sim_calibration(const hapticd::test::TempDir& dir, std::uint64_t seed) {
  const auto c =
      hapticd::sim::truth_calibration(hapticd::sim::GloveSensorModel::random_glove(seed, 22, 8));
  const auto path = (dir.path() / "calibration.ini").string();
  hapticd::calib::save_calibration(path, c);
  return path;
}

/// A servo on the simulated devices with every stage but touch (hapticd-sim.ini, no scene).
struct Rig {
  Rig() {
    cal = write_sim_calibration(dir, 3);
    cfg = hd::load_config(HAPTICD_CONFIG_DIR "/hapticd-sim.ini",
                          {"glove.device=/nonexistent", "glove.calibration_file=" + cal});
    mods = hd::build_modules(cfg);
    hd::ServoStages st;
    st.sensor = hd::build_sensor_stage(cfg.glove, 22);
    st.hand = std::move(mods.hand);
    st.force = std::move(mods.force);
    st.wrist = mods.wrist.get();
    st.fingers = mods.fingers.get();
    servo = std::make_unique<hd::Servo>(std::move(st), glove, hd::ServoParams{}, 1'000'000);
    servo->request_forces(true);
    model = hapticd::sim::GloveSensorModel::random_glove(3, 22, 8);
  }
  void record(std::uint64_t now_ns) {
    hapticd::hand::SensorAngles a{};
    std::uniform_real_distribution<double> u(0.0, 0.8);
    for (auto& v : a)
      v = u(rng);
    hd::GloveInput in;
    model.sample(a, rng, in.raw);
    in.seq = ++seq;
    in.host_time_ns = now_ns;
    in.sensor_count = 22;
    in.health = hd::DeviceHealth::kOk;
    deadband.filter(in.raw, 22, in.held);  // as the acquisition thread does, before the servo
    glove.write(in);
  }
  hapticd::calib::Deadband deadband{1};
  hapticd::test::TempDir dir;
  std::string cal;
  hd::DaemonConfig cfg;
  hd::ModuleSet mods;
  hd::TripleBuffer<hd::GloveInput> glove;
  std::unique_ptr<hd::Servo> servo;
  hapticd::sim::GloveSensorModel model;
  std::mt19937_64 rng{42};
  std::uint64_t seq = 0;
};

// One tick: calibration (the deadband ran on "acquisition", in record()), projection, joints, FK,
// force controller, sim devices.
void BM_TickWithoutTouch(benchmark::State& state) {
  Rig rig;
  std::uint64_t now = hd::monotonic_ns();
  std::uint64_t k = 0;
  for (auto _ : state) {
    state.PauseTiming();
    now += 1'000'000;
    if (k++ % 10 == 0) rig.record(now);  // a new glove record every 10 ticks, as at 100 Hz
    state.ResumeTiming();
    rig.servo->tick(now);
  }
}
BENCHMARK(BM_TickWithoutTouch)->Iterations(20000)->Repetitions(5)->ReportAggregatesOnly(true);

// Same, every tick with a new record (the worst case: calibration + projection each tick).
void BM_TickWithoutTouchNewRecordEachTick(benchmark::State& state) {
  Rig rig;
  std::uint64_t now = hd::monotonic_ns();
  for (auto _ : state) {
    state.PauseTiming();
    now += 1'000'000;
    rig.record(now);
    state.ResumeTiming();
    rig.servo->tick(now);
  }
}
BENCHMARK(BM_TickWithoutTouchNewRecordEachTick)
    ->Iterations(20000)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

/// p-quantile (us) of a cyclictest histogram (bucket us -> count).
double hist_quantile_us(const std::vector<std::uint64_t>& h, double q) {
  std::uint64_t total = 0;
  for (auto c : h)
    total += c;
  if (total == 0) return 0.0;
  const auto rank = static_cast<std::uint64_t>(q * static_cast<double>(total - 1)) + 1;
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    seen += h[i];
    if (seen >= rank) return static_cast<double>(i) + 1.0;  // upper edge, like the servo's bins
  }
  return static_cast<double>(h.size());
}

constexpr int kPriority = 80;

/// One cyclictest run of `loops` periods (SCHED_FIFO kPriority, 1000 us, histogram in 1 us
/// buckets) added to `hist`; false if it could not run.
bool run_cyclictest(int loops, std::vector<std::uint64_t>& hist) {
  char cmd[256];
  std::snprintf(cmd, sizeof cmd, "cyclictest -q -m -p %d -i 1000 -l %d -h 9999 2>/dev/null",
                kPriority, loops);
  FILE* p = ::popen(cmd, "r");
  if (p == nullptr) return false;
  char line[256];
  std::uint64_t got = 0;
  while (std::fgets(line, sizeof line, p) != nullptr) {
    unsigned long us = 0, n = 0;
    if (line[0] != '#' && std::sscanf(line, "%lu %lu", &us, &n) == 2 && us < hist.size()) {
      hist[us] += n;
      got += n;
    }
  }
  return ::pclose(p) == 0 && got > 0;
}

// Wake-up latency of the daemon's servo loop and of cyclictest, same priority and period, in the
// same run, interleaved: range(0) blocks of range(1) periods each, cyclictest then the servo loop
// in every block, so that both sample the same moments of a machine whose tail moves from minute
// to minute (a single run of each, one after the other, compared two different machines).
void BM_WakeupLatencyVsCyclictest(benchmark::State& state) {
  const auto blocks = static_cast<int>(state.range(0));
  const auto per_block = static_cast<int>(state.range(1));
  for (auto _ : state) {
    std::vector<std::uint64_t> hist(10000, 0);
    // The servo loop: the real tick on the simulated devices, a record every 10 ms; its wake-up
    // histogram accumulates over the blocks.
    Rig rig;
    bool all_fifo = true;
    for (int b = 0; b < blocks; ++b) {
      if (!run_cyclictest(per_block, hist)) {
        state.SkipWithError("cyclictest not found or failed (needs SCHED_FIFO)");
        return;
      }
      const std::uint64_t before = rig.servo->stats().wakeup_latency.count();
      std::atomic<bool> stop{false};
      std::atomic<bool> fifo{false};
      std::thread servo([&] {
        hd::RealtimeConfig rt;
        rt.policy = hd::RtPolicy::kIgnore;
        rt.servo_priority = kPriority;
        rt.lock_memory = true;
        fifo = hd::apply_servo_realtime(rt).fifo;
        rig.servo->run(stop);
      });
      std::thread feeder([&] {
        while (!stop.load()) {
          rig.record(hd::monotonic_ns());
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
      });
      while (rig.servo->stats().wakeup_latency.count() - before <
             static_cast<std::uint64_t>(per_block)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      stop.store(true);
      servo.join();
      feeder.join();
      all_fifo = all_fifo && fifo.load();
    }
    const auto& w = rig.servo->stats().wakeup_latency;
    const double s50 = w.quantile_ns(0.5) * 1e-3, s99 = w.quantile_ns(0.99) * 1e-3;
    const double c50 = hist_quantile_us(hist, 0.5), c99 = hist_quantile_us(hist, 0.99);
    state.counters["servo_p50_us"] = s50;
    state.counters["servo_p99_us"] = s99;
    state.counters["cyclictest_p50_us"] = c50;
    state.counters["cyclictest_p99_us"] = c99;
    state.counters["ratio_p50"] = c50 > 0 ? s50 / c50 : 0.0;
    state.counters["ratio_p99"] = c99 > 0 ? s99 / c99 : 0.0;
    state.counters["servo_fifo"] = all_fifo ? 1 : 0;
    state.counters["servo_overruns"] = static_cast<double>(rig.servo->stats().overruns.load());
    state.counters["periods_each"] = static_cast<double>(blocks) * per_block;
  }
}
// 20 blocks of 1000 periods: 20 s of each, interleaved, 40 s in all.
BENCHMARK(BM_WakeupLatencyVsCyclictest)->Args({20, 1000})->Iterations(1)->Unit(benchmark::kSecond);

// Glove record arrival (the driver's host timestamp) -> the hand state carrying it received by a
// DDS subscriber on loopback: hapticd as a process on the simulated glove (pty), 1 kHz loop.
// Args {subscriber, publisher}: subscriber 1 runs at SCHED_FIFO 20 (set before its participant
// exists, so Cyclone's receive threads inherit it), as a visualiser on the workstation would be set
// up, 0 at normal scheduling; publisher = the daemon's realtime.publisher_priority (0: normal, the
// baseline). The daemon's other threads follow config/hapticd-sim.ini.
void BM_GloveToDdsSubscriber(benchmark::State& state) {
  namespace dds = hd::dds;
  const bool fifo_subscriber = state.range(0) != 0;
  int old_policy = 0;
  sched_param old_param{};
  pthread_getschedparam(pthread_self(), &old_policy, &old_param);
  if (fifo_subscriber) {
    sched_param sp{};
    sp.sched_priority = 20;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) {
      state.SkipWithError("SCHED_FIFO refused (run as root)");
      return;
    }
  }
  for (auto _ : state) {
    hapticd::test::TempDir dir;
    const auto cal = write_sim_calibration(dir, 5);
    hapticd::sim::GloveSimConfig gc;
    gc.seed = 5;
    auto motion = std::make_shared<hapticd::sim::RandomMotion>(5);
    hapticd::sim::SimGloveServer glove(gc, motion);
    const auto link = (dir.path() / "glove").string();
    glove.serve_pty(link);
    dds::ParticipantConfig pc;
    pc.config = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";
    dds::Participant part(pc);
    auto topic = dds::make_topic<dds::HandStateMsg>(part, dds::kHandStateTopic);
    dds::Reader<dds::HandStateMsg> reader(part, topic, dds::qos_for_topic(dds::kHandStateTopic));
    hapticd::test::ChildProcess d(
        HAPTICD_BIN_DIR "/hapticd",
        {"--config", HAPTICD_CONFIG_DIR "/hapticd-sim.ini", "--set", "glove.device=" + link,
         "--set", "glove.calibration_file=" + cal, "--set", "realtime.policy=ignore", "--set",
         "realtime.publisher_priority=" + std::to_string(state.range(1))},
        {}, (dir.path() / "err").string());
    std::vector<double> lat_us;
    std::uint64_t last_sample = 0;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(12);
    while (std::chrono::steady_clock::now() < end && lat_us.size() < 800) {
      if (!reader.wait(std::chrono::milliseconds(100))) continue;
      reader.take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
        const std::uint64_t now = hd::monotonic_ns();
        if (m.stale || !m.calibrated || m.sample_time_ns == last_sample) return;
        if (last_sample != 0) lat_us.push_back(static_cast<double>(now - m.sample_time_ns) * 1e-3);
        last_sample = m.sample_time_ns;
      });
    }
    d.signal(SIGTERM);
    (void)d.wait_exit(std::chrono::seconds(3));
    if (lat_us.size() < 50) {
      state.SkipWithError("too few hand states received");
      return;
    }
    std::sort(lat_us.begin(), lat_us.end());
    state.counters["records"] = static_cast<double>(lat_us.size());
    state.counters["p50_us"] = lat_us[lat_us.size() / 2];
    state.counters["p99_us"] = lat_us[lat_us.size() * 99 / 100];
    state.counters["max_us"] = lat_us.back();
  }
  pthread_setschedparam(pthread_self(), old_policy, &old_param);
}
BENCHMARK(BM_GloveToDdsSubscriber)
    ->Args({0, 0})
    ->Args({0, 10})
    ->Args({1, 10})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

/// utime + stime of a process, in clock ticks (/proc/PID/stat fields 14 and 15).
double cpu_ticks(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(f, line);
  const auto close = line.rfind(')');
  if (close == std::string::npos) return 0.0;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  double ut = 0, st = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) ut = std::stod(field);
    if (i == 15) st = std::stod(field);
  }
  return ut + st;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// What both recorder benchmarks run against: a claimed domain, the simulated pty glove, a
/// calibration, and a reader of the daemon's loop diagnostics on that domain.
struct RecorderRig {
  hapticd::tools::DomainClaim claim =
      hapticd::tools::claim_domain(20, 200, static_cast<std::uint32_t>(::getpid()));
  std::string domain = std::to_string(claim.id());
  hapticd::test::TempDir dir;
  std::string cal = write_sim_calibration(dir, 5);
  hapticd::sim::SimGloveServer glove{glove_config(),
                                     std::make_shared<hapticd::sim::RandomMotion>(5)};
  std::string link = (dir.path() / "glove").string();
  hd::dds::Participant part{participant_config(claim.id())};
  hd::dds::Topic topic =
      hd::dds::make_topic<hd::dds::LoopDiagnosticsMsg>(part, hd::dds::kDiagnosticsTopic);
  hd::dds::Reader<hd::dds::LoopDiagnosticsMsg> reader{
      part, topic, hd::dds::qos_for_topic(hd::dds::kDiagnosticsTopic)};

  RecorderRig() { glove.serve_pty(link); }
  static hapticd::sim::GloveSimConfig glove_config() {
    hapticd::sim::GloveSimConfig gc;
    gc.seed = 5;
    return gc;
  }
  static hd::dds::ParticipantConfig participant_config(std::uint32_t id) {
    hd::dds::ParticipantConfig pc;
    pc.domain_id = id;
    pc.config = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";
    return pc;
  }
  /// hapticd on the glove and the domain, normal priority, with `extra` --set settings.
  [[nodiscard]] std::vector<std::string> daemon_args(const std::vector<std::string>& extra) const {
    std::vector<std::string> a{
        "--config", HAPTICD_CONFIG_DIR "/hapticd-sim.ini",
        "--set",    "glove.device=" + link,
        "--set",    "glove.calibration_file=" + cal,
        "--set",    "realtime.policy=ignore",
        "--set",    "dds.domain_id=" + domain,
        "--set",    "dds.config_file=" HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml"};
    for (const auto& e : extra) {
      a.push_back("--set");
      a.push_back(e);
    }
    return a;
  }
};

/// One measured round against a running daemon: its CPU (% of one core, /proc/PID/stat) over
/// `seconds`, and the median of its per-second diagnostics' servo wake-up p99.
struct Round {
  double seconds = 0;
  double cpu_pct = 0;
  double wakeup_p99_us = 0;
};
Round measure_round(hd::dds::Reader<hd::dds::LoopDiagnosticsMsg>& reader, pid_t daemon,
                    int seconds) {
  const double hz = static_cast<double>(::sysconf(_SC_CLK_TCK));
  (void)reader.take([](const hd::dds::LoopDiagnosticsMsg&, const dds_sample_info_t&) {});
  const double d0 = cpu_ticks(daemon);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<double> p99s;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(seconds)) {
    if (!reader.wait(std::chrono::milliseconds(200))) continue;
    reader.take([&](const hd::dds::LoopDiagnosticsMsg& m, const dds_sample_info_t&) {
      p99s.push_back(static_cast<double>(m.wakeup_latency.p99_ns) * 1e-3);
    });
  }
  Round r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_pct = (cpu_ticks(daemon) - d0) / hz / r.seconds * 100.0;
  r.wakeup_p99_us = median(p99s);
  return r;
}

// The recorder's cost (issue 19): hapticd as a process on the simulated glove, 1 kHz loop, with
// and without hapticd-record subscribed to every topic, alternated in the same run (rounds of
// `state.range(0)` seconds each, `state.range(1)` rounds of each). Reported: the servo's wake-up
// p99 (the median over the rounds of the median of the daemon's per-second diagnostics p99), the
// recorder's CPU (% of one core) and the daemon's CPU with and without it.
void BM_RecorderCost(benchmark::State& state) {
  namespace dds = hd::dds;
  const int seconds = static_cast<int>(state.range(0));
  const int rounds = static_cast<int>(state.range(1));
  const double hz = static_cast<double>(::sysconf(_SC_CLK_TCK));
  for (auto _ : state) {
    RecorderRig rig;
    const std::string& domain = rig.domain;
    auto& dir = rig.dir;
    auto& reader = rig.reader;
    hapticd::test::ChildProcess d(HAPTICD_BIN_DIR "/hapticd", rig.daemon_args({}), {},
                                  (dir.path() / "err").string());
    std::this_thread::sleep_for(std::chrono::seconds(3));  // started, streaming
    std::vector<double> p99_off, p99_on, daemon_off, daemon_on, recorder;
    for (int r = 0; r < 2 * rounds; ++r) {
      const bool on = r % 2 == 1;
      std::unique_ptr<hapticd::test::ChildProcess> rec;
      if (on) {
        const std::string out = (dir.path() / ("bag" + std::to_string(r))).string();
        rec = std::make_unique<hapticd::test::ChildProcess>(
            HAPTICD_BIN_DIR "/hapticd-record",
            std::vector<std::string>{"--out", out, "--domain", domain},
            std::vector<std::string>{"CYCLONEDDS_URI=file://" HAPTICD_CONFIG_DIR
                                     "/dds/cyclonedds-loopback.xml"},
            (dir.path() / "rec.err").string());
        std::this_thread::sleep_for(std::chrono::seconds(2));  // matched, past its start-up
      }
      const double r0 = on ? cpu_ticks(rec->pid()) : 0.0;
      const Round m = measure_round(reader, d.pid(), seconds);
      if (on) {
        recorder.push_back((cpu_ticks(rec->pid()) - r0) / hz / m.seconds * 100.0);
        rec->signal(SIGTERM);
        (void)rec->wait_exit(std::chrono::seconds(20));
      }
      (on ? p99_on : p99_off).push_back(m.wakeup_p99_us);
      (on ? daemon_on : daemon_off).push_back(m.cpu_pct);
    }
    d.signal(SIGTERM);
    (void)d.wait_exit(std::chrono::seconds(3));
    state.counters["wakeup_p99_off_us"] = median(p99_off);
    state.counters["wakeup_p99_on_us"] = median(p99_on);
    state.counters["p99_ratio_on_off"] = median(p99_off) > 0 ? median(p99_on) / median(p99_off) : 0;
    state.counters["recorder_cpu_pct"] = median(recorder);
    state.counters["daemon_cpu_off_pct"] = median(daemon_off);
    state.counters["daemon_cpu_on_pct"] = median(daemon_on);
  }
}
BENCHMARK(BM_RecorderCost)->Args({10, 3})->Iterations(1)->Unit(benchmark::kSecond);

// The daemon recording itself ([record], every topic): daemons with and without it, alternated
// in the same run (`state.range(1)` rounds of each, `state.range(0)` s measured after 3 s of
// start-up). Its recorder is a thread of the daemon, so its cost is the daemon's CPU with it less
// without it; no second process, no loopback traffic, no receive thread.
void BM_SelfRecorderCost(benchmark::State& state) {
  namespace dds = hd::dds;
  const int seconds = static_cast<int>(state.range(0));
  const int rounds = static_cast<int>(state.range(1));
  for (auto _ : state) {
    RecorderRig rig;
    auto& dir = rig.dir;
    auto& reader = rig.reader;
    std::vector<double> p99_off, p99_on, cpu_off, cpu_on;
    for (int r = 0; r < 2 * rounds; ++r) {
      const bool on = r % 2 == 1;
      const std::string sessions = (dir.path() / ("sessions" + std::to_string(r))).string();
      hapticd::test::ChildProcess d(
          HAPTICD_BIN_DIR "/hapticd",
          rig.daemon_args({std::string("record.enabled=") + (on ? "true" : "false"),
                           "record.folder=" + sessions}),
          {}, (dir.path() / "err").string());
      std::this_thread::sleep_for(std::chrono::seconds(3));  // started, streaming
      const Round m = measure_round(reader, d.pid(), seconds);
      d.signal(SIGTERM);
      (void)d.wait_exit(std::chrono::seconds(20));
      std::filesystem::remove_all(sessions);
      (on ? p99_on : p99_off).push_back(m.wakeup_p99_us);
      (on ? cpu_on : cpu_off).push_back(m.cpu_pct);
    }
    state.counters["wakeup_p99_off_us"] = median(p99_off);
    state.counters["wakeup_p99_on_us"] = median(p99_on);
    state.counters["p99_ratio_on_off"] = median(p99_off) > 0 ? median(p99_on) / median(p99_off) : 0;
    state.counters["daemon_cpu_off_pct"] = median(cpu_off);
    state.counters["daemon_cpu_on_pct"] = median(cpu_on);
    state.counters["recording_cpu_pct"] = median(cpu_on) - median(cpu_off);
  }
}
BENCHMARK(BM_SelfRecorderCost)->Args({10, 3})->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
