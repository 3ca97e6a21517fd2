// The daemon's loop: tick compute time (real modules, no touch stage), servo wake-up latency
// against cyclictest in the same run, and glove record arrival -> hand state at a DDS subscriber.
#include <arpa/inet.h>
#include <benchmark/benchmark.h>
#include <netinet/in.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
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
#include "test_domain.hpp"
#include "websocket_client.hpp"

namespace hd = hapticd::daemon;
namespace {

std::string write_sim_calibration(const hapticd::test::TempDir& dir, std::uint64_t seed) {
  const auto c =
      hapticd::sim::truth_calibration(hapticd::sim::GloveSensorModel::random_glove(seed, 22, 8));
  const auto path = (dir.path() / "calibration.ini").string();
  hapticd::calib::save_calibration(path, c);
  return path;
}

/// One hand's modules on the simulated devices (hapticd-sim.ini, no scene) and its glove input.
struct RigHand {
  RigHand(const hd::DaemonConfig& cfg, std::uint64_t seed)
      : mods(hd::build_modules(cfg)),
        model(hapticd::sim::GloveSensorModel::random_glove(3, 22, 8)),
        rng(seed) {}
  /// Every stage but touch; the modules move into it (once).
  hd::ServoStages stages(const hd::DaemonConfig& cfg) {
    hd::ServoStages st;
    st.sensor = hd::build_sensor_stage(cfg.glove, 22);
    st.hand = std::move(mods.hand);
    st.force = std::move(mods.force);
    st.wrist = mods.wrist.get();
    st.fingers = mods.fingers.get();
    return st;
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
  hd::ModuleSet mods;
  hapticd::calib::Deadband deadband{1};
  hd::TripleBuffer<hd::GloveInput> glove;
  hapticd::sim::GloveSensorModel model;
  std::mt19937_64 rng;
  std::uint64_t seq = 0;
};

/// The simulated configuration with a calibration of the simulated glove.
struct RigConfig {
  RigConfig() {
    cal = write_sim_calibration(dir, 3);
    cfg = hd::load_config(HAPTICD_CONFIG_DIR "/hapticd-sim.ini",
                          {"glove.device=/nonexistent", "glove.calibration_file=" + cal});
  }
  hapticd::test::TempDir dir;
  std::string cal;
  hd::DaemonConfig cfg;
};

/// A servo on the simulated devices with every stage but touch (hapticd-sim.ini, no scene).
struct Rig : RigConfig {
  Rig() : hand(cfg, 42) {
    servo = std::make_unique<hd::Servo>(hand.stages(cfg), hand.glove, hd::ServoParams{}, 1'000'000);
    servo->request_forces(true);
  }
  void record(std::uint64_t now_ns) { hand.record(now_ns); }
  RigHand hand;
  std::unique_ptr<hd::Servo> servo;
};

/// Two hands in one servo (issue 17's lanes), each its own modules, glove and devices, the same
/// configuration twice (the left hand's mirrored model costs the same arithmetic).
struct TwoHandRig : RigConfig {
  TwoHandRig() : left(cfg, 42), right(cfg, 43) {
    std::array<hd::ServoHand, 2> hands;
    hands[0].stages = right.stages(cfg);
    hands[0].glove = &right.glove;
    hands[1].stages = left.stages(cfg);
    hands[1].glove = &left.glove;
    servo = std::make_unique<hd::Servo>(std::move(hands), hd::FaultScope::kBoth, hd::ServoParams{},
                                        1'000'000);
    servo->request_forces(true);
  }
  void record(std::uint64_t now_ns) {
    right.record(now_ns);
    left.record(now_ns);
  }
  RigHand left, right;
  std::unique_ptr<hd::Servo> servo;
};

/// Ticks `rig`'s servo once per iteration, 1 ms apart, each glove a new record every 10 ticks (as
/// at 100 Hz); only the tick is timed.
template <class R>
void tick_every_ms(benchmark::State& state, R& rig) {
  std::uint64_t now = hd::monotonic_ns();
  std::uint64_t k = 0;
  for (auto _ : state) {
    state.PauseTiming();
    now += 1'000'000;
    if (k++ % 10 == 0) rig.record(now);
    state.ResumeTiming();
    rig.servo->tick(now);
  }
}

// One tick: calibration (the deadband ran on "acquisition", in record()), projection, joints, FK,
// force controller, sim devices.
void BM_TickWithoutTouch(benchmark::State& state) {
  Rig rig;
  tick_every_ms(state, rig);
}
BENCHMARK(BM_TickWithoutTouch)->Iterations(20000)->Repetitions(5)->ReportAggregatesOnly(true);

// The same tick with two hands in the servo (issue 17): both hands' calibration, projection,
// joints, FK, force controller and devices, and the cross-hand fault rule, in one tick. Its
// ratio to BM_TickWithoutTouch in the same run is the second hand's cost.
void BM_TickWithoutTouchTwoHands(benchmark::State& state) {
  TwoHandRig rig;
  tick_every_ms(state, rig);
}
BENCHMARK(BM_TickWithoutTouchTwoHands)
    ->Iterations(20000)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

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
/// Stops the daemon `d`, then the counters of its glove-to-subscriber latencies (us): how many,
/// p50, p99, max. False (the benchmark skipped with the error) when too few came.
bool stop_and_report(benchmark::State& state, hapticd::test::ChildProcess& d,
                     std::vector<double>& lat_us) {
  d.signal(SIGTERM);
  (void)d.wait_exit(std::chrono::seconds(3));
  if (lat_us.size() < 50) {
    state.SkipWithError("too few hand states received");
    return false;
  }
  std::sort(lat_us.begin(), lat_us.end());
  state.counters["records"] = static_cast<double>(lat_us.size());
  state.counters["p50_us"] = lat_us[lat_us.size() / 2];
  state.counters["p99_us"] = lat_us[lat_us.size() * 99 / 100];
  state.counters["max_us"] = lat_us.back();
  return true;
}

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
    if (!stop_and_report(state, d, lat_us)) return;
  }
  pthread_setschedparam(pthread_self(), old_policy, &old_param);
}
BENCHMARK(BM_GloveToDdsSubscriber)
    ->Args({0, 0})
    ->Args({0, 10})
    ->Args({1, 10})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

/// Glove record -> hand state taken by a DDS subscriber with one glove streaming (H = 1,
/// config/hapticd-sim.ini) and with two (H = 2, config/hapticd-sim-2hands.ini: a right and a left
/// glove on two ptys, each hand's hand_state on its side-keyed topic), the same subscriber set-up
/// (normal scheduling, realtime.publisher_priority 10) in the same run (issue 17: the latency
/// unchanged with two gloves). Two hands: the right hand's samples (the reader the loop waits on;
/// the left one's are taken after it wakes, which would add up to a tick to theirs), with the
/// left glove streaming and its hand ticked and published too.
void BM_GloveToDdsSubscriberHands(benchmark::State& state) {
  namespace dds = hd::dds;
  const bool two = state.range(0) == 2;
  for (auto _ : state) {
    hapticd::test::TempDir dir;
    std::vector<std::unique_ptr<hapticd::sim::SimGloveServer>> gloves;
    std::vector<std::string> args{
        "--config",
        two ? HAPTICD_CONFIG_DIR "/hapticd-sim-2hands.ini" : HAPTICD_CONFIG_DIR "/hapticd-sim.ini",
        "--set",
        "realtime.policy=ignore",
        "--set",
        "realtime.publisher_priority=10",
        "--set",
        "dds.domain_id=" + std::to_string(hd::dds::test::test_domain_id())};
    for (int i = 0; i < (two ? 2 : 1); ++i) {
      hapticd::sim::GloveSimConfig gc;
      gc.seed = 5 + i;
      gc.right_hand = i == 0;
      gloves.push_back(std::make_unique<hapticd::sim::SimGloveServer>(
          gc, std::make_shared<hapticd::sim::RandomMotion>(gc.seed)));
      const auto link = (dir.path() / ("glove" + std::to_string(i))).string();
      gloves.back()->serve_pty(link);
      const auto cal = (dir.path() / ("calibration" + std::to_string(i) + ".ini")).string();
      hapticd::calib::save_calibration(
          cal,
          hapticd::sim::truth_calibration(
              hapticd::sim::GloveSensorModel::random_glove(gc.seed, 22, 8), 1.0, gc.right_hand));
      const std::string key = !two ? "glove." : i == 0 ? "hand.right.glove." : "hand.left.glove.";
      args.insert(args.end(),
                  {"--set", key + "device=" + link, "--set", key + "calibration_file=" + cal});
    }
    dds::ParticipantConfig pc;
    pc.domain_id = hd::dds::test::test_domain_id();  // a domain of this process's own
    pc.config = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";
    dds::Participant part(pc);
    std::vector<std::string> names;
    if (two) {
      names = {dds::side_topic(dds::kHandStateTopic, "right"),
               dds::side_topic(dds::kHandStateTopic, "left")};
    } else {
      names = {std::string(dds::kHandStateTopic)};
    }
    std::vector<dds::Topic> topics;
    std::vector<std::unique_ptr<dds::Reader<dds::HandStateMsg>>> readers;
    for (const auto& n : names) {
      topics.push_back(dds::make_topic<dds::HandStateMsg>(part, n));
      readers.push_back(std::make_unique<dds::Reader<dds::HandStateMsg>>(part, topics.back(),
                                                                         dds::qos_for_topic(n)));
    }
    hapticd::test::ChildProcess d(HAPTICD_BIN_DIR "/hapticd", args, {},
                                  (dir.path() / "err").string());
    std::vector<double> lat_us;
    std::vector<std::uint64_t> last_sample(readers.size(), 0);
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    while (std::chrono::steady_clock::now() < end && lat_us.size() < 1200) {
      if (!readers[0]->wait(std::chrono::milliseconds(5))) continue;
      for (std::size_t r = 0; r < readers.size(); ++r) {
        readers[r]->take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
          const std::uint64_t now = hd::monotonic_ns();
          if (m.stale || !m.calibrated || m.sample_time_ns == last_sample[r]) return;
          if (last_sample[r] != 0 && r == 0)
            lat_us.push_back(static_cast<double>(now - m.sample_time_ns) * 1e-3);
          last_sample[r] = m.sample_time_ns;
        });
      }
    }
    if (!stop_and_report(state, d, lat_us)) return;
  }
}
// One glove, two, one, two: the same run, alternated, so that a change of load shows.
BENCHMARK(BM_GloveToDdsSubscriberHands)
    ->Arg(1)
    ->Arg(2)
    ->Arg(1)
    ->Arg(2)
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

/// One "on" round of an alternated run: the process whose CPU is measured, and how to end it.
struct OnRound {
  std::unique_ptr<hapticd::test::ChildProcess> process;
  std::function<void()> finish;  ///< after the round's measurement (may be empty)
};

struct AlternatedResult {
  double p99_off_us = 0, p99_on_us = 0, process_cpu_pct = 0, daemon_cpu_off_pct = 0,
         daemon_cpu_on_pct = 0;
};

/// hapticd as a process on the simulated pty glove (hapticd-sim.ini, realtime.policy=ignore) on a
/// claimed DDS domain, plus `extra` settings, with a reader of its diagnostics; streaming when
/// constructed (3 s after the start).
struct SimDaemon {
  explicit SimDaemon(const std::vector<std::string>& extra)
      : claim(hapticd::tools::claim_domain(20, 200, static_cast<std::uint32_t>(::getpid()))),
        domain(std::to_string(claim.id())),
        glove(glove_config(), std::make_shared<hapticd::sim::RandomMotion>(5)),
        part(participant_config(claim.id())),
        topic(hd::dds::make_topic<hd::dds::LoopDiagnosticsMsg>(part, hd::dds::kDiagnosticsTopic)),
        reader(part, topic, hd::dds::qos_for_topic(hd::dds::kDiagnosticsTopic)) {
    const auto cal = write_sim_calibration(dir, 5);
    const auto link = (dir.path() / "glove").string();
    glove.serve_pty(link);
    std::vector<std::string> args{
        "--config", HAPTICD_CONFIG_DIR "/hapticd-sim.ini",
        "--set",    "glove.device=" + link,
        "--set",    "glove.calibration_file=" + cal,
        "--set",    "realtime.policy=ignore",
        "--set",    "dds.domain_id=" + domain,
        "--set",    "dds.config_file=" HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml"};
    for (const auto& e : extra) {
      args.push_back("--set");
      args.push_back(e);
    }
    daemon = std::make_unique<hapticd::test::ChildProcess>(HAPTICD_BIN_DIR "/hapticd", args,
                                                           std::vector<std::string>{},
                                                           (dir.path() / "err").string());
    std::this_thread::sleep_for(std::chrono::seconds(3));  // started, streaming
  }
  ~SimDaemon() {
    daemon->signal(SIGTERM);
    (void)daemon->wait_exit(std::chrono::seconds(3));
  }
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

  hapticd::tools::DomainClaim claim;
  std::string domain;
  hapticd::test::TempDir dir;
  hapticd::sim::SimGloveServer glove;
  hd::dds::Participant part;
  hd::dds::Topic topic;
  hd::dds::Reader<hd::dds::LoopDiagnosticsMsg> reader;
  std::unique_ptr<hapticd::test::ChildProcess> daemon;
};

/// hapticd as a process on the simulated glove, 1 kHz loop, on a claimed domain (plus
/// `daemon_extra` settings), measured in `rounds` alternated pairs of rounds of `seconds`
/// without and with what `start_on(dir, domain)` starts (2 s before its round's measurement).
/// The servo's wake-up p99 is the median over the rounds of the median of the daemon's
/// per-second diagnostics p99; CPU from /proc/PID/stat over each round.
AlternatedResult alternated_rounds(
    int seconds, int rounds, const std::vector<std::string>& daemon_extra,
    const std::function<OnRound(const hapticd::test::TempDir&, const std::string&)>& start_on) {
  namespace dds = hd::dds;
  const double hz = static_cast<double>(::sysconf(_SC_CLK_TCK));
  SimDaemon sim(daemon_extra);
  const hapticd::test::TempDir& dir = sim.dir;
  const std::string& domain = sim.domain;
  auto& reader = sim.reader;
  hapticd::test::ChildProcess& d = *sim.daemon;
  std::vector<double> p99_off, p99_on, daemon_off, daemon_on, process;
  for (int r = 0; r < 2 * rounds; ++r) {
    const bool on = r % 2 == 1;
    OnRound round;
    if (on) {
      round = start_on(dir, domain);
      std::this_thread::sleep_for(std::chrono::seconds(2));  // matched, past its start-up
    }
    (void)reader.take([](const dds::LoopDiagnosticsMsg&, const dds_sample_info_t&) {});
    const double d0 = cpu_ticks(d.pid());
    const double r0 = on ? cpu_ticks(round.process->pid()) : 0.0;
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<double> p99s;
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(seconds)) {
      if (!reader.wait(std::chrono::milliseconds(200))) continue;
      reader.take([&](const dds::LoopDiagnosticsMsg& m, const dds_sample_info_t&) {
        p99s.push_back(static_cast<double>(m.wakeup_latency.p99_ns) * 1e-3);
      });
    }
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double dcpu = (cpu_ticks(d.pid()) - d0) / hz / el * 100.0;
    if (on) {
      process.push_back((cpu_ticks(round.process->pid()) - r0) / hz / el * 100.0);
      if (round.finish) round.finish();
      round.process->signal(SIGTERM);
      (void)round.process->wait_exit(std::chrono::seconds(20));
    }
    (on ? p99_on : p99_off).push_back(median(p99s));
    (on ? daemon_on : daemon_off).push_back(dcpu);
  }
  return {median(p99_off), median(p99_on), median(process), median(daemon_off), median(daemon_on)};
}

/// The daemon's scheduling for a recording benchmark's third argument: 0 the sim config's
/// `realtime.policy=ignore` (SCHED_OTHER, as in CI), 1 `enforce` (the servo at SCHED_FIFO 80 and
/// memory locked, as a workstation's service runs it; needs CAP_SYS_NICE and CAP_IPC_LOCK, else
/// the daemon refuses to start and the run says so), 2 the same without memory locking (to tell
/// whether mlockall's locking of the recorder's new pages is what the servo's tail pays).
std::vector<std::string> realtime_settings(std::int64_t fifo) {
  if (fifo == 0) return {};
  if (fifo == 2) return {"realtime.policy=enforce", "realtime.lock_memory=false"};
  return {"realtime.policy=enforce"};
}

/// The counters of an alternated run; `process_cpu` names the measured process's CPU counter.
void set_counters(benchmark::State& state, const AlternatedResult& res, const char* process_cpu) {
  state.counters["wakeup_p99_off_us"] = res.p99_off_us;
  state.counters["wakeup_p99_on_us"] = res.p99_on_us;
  state.counters["p99_ratio_on_off"] = res.p99_off_us > 0 ? res.p99_on_us / res.p99_off_us : 0;
  state.counters[process_cpu] = res.process_cpu_pct;
  state.counters["daemon_cpu_off_pct"] = res.daemon_cpu_off_pct;
  state.counters["daemon_cpu_on_pct"] = res.daemon_cpu_on_pct;
}

// The recorder's cost (issue 19): with and without hapticd-record subscribed to every topic,
// alternated in the same run (rounds of `state.range(0)` seconds each, `state.range(1)` rounds of
// each). Reported: the servo's wake-up p99, the recorder's CPU (% of one core) and the daemon's
// CPU with and without it.
void BM_RecorderCost(benchmark::State& state) {
  for (auto _ : state) {
    int r = 0;
    const AlternatedResult res = alternated_rounds(
        static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
        realtime_settings(state.range(2)),
        [&r](const hapticd::test::TempDir& dir, const std::string& domain) {
          const std::string out = (dir.path() / ("bag" + std::to_string(++r))).string();
          return OnRound{std::make_unique<hapticd::test::ChildProcess>(
                             HAPTICD_BIN_DIR "/hapticd-record",
                             std::vector<std::string>{"--out", out, "--domain", domain},
                             std::vector<std::string>{"CYCLONEDDS_URI=file://" HAPTICD_CONFIG_DIR
                                                      "/dds/cyclonedds-loopback.xml"},
                             (dir.path() / "rec.err").string()),
                         {}};
        });
    set_counters(state, res, "recorder_cpu_pct");
  }
}
BENCHMARK(BM_RecorderCost)
    ->Args({10, 3, 0})
    ->Args({10, 3, 1})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

// The daemon recording itself ([record], every topic): daemons with and without it, alternated
// in the same run (`state.range(1)` rounds of each, `state.range(0)` s measured after 3 s of
// start-up). Its recorder is a thread of the daemon, so its cost is the daemon's CPU with it less
// without it; no second process, no loopback traffic, no receive thread.
void BM_SelfRecorderCost(benchmark::State& state) {
  namespace dds = hd::dds;
  const int seconds = static_cast<int>(state.range(0));
  const int rounds = static_cast<int>(state.range(1));
  const double hz = static_cast<double>(::sysconf(_SC_CLK_TCK));
  hapticd::test::TempDir sessions_dir;
  for (auto _ : state) {
    std::vector<double> p99_off, p99_on, cpu_off, cpu_on;
    for (int r = 0; r < 2 * rounds; ++r) {
      const bool on = r % 2 == 1;
      const std::string sessions =
          (sessions_dir.path() / ("sessions" + std::to_string(r))).string();
      std::vector<std::string> extra = realtime_settings(state.range(2));
      extra.push_back(std::string("record.enabled=") + (on ? "true" : "false"));
      extra.push_back("record.folder=" + sessions);
      SimDaemon sim(extra);
      (void)sim.reader.take([](const dds::LoopDiagnosticsMsg&, const dds_sample_info_t&) {});
      const double d0 = cpu_ticks(sim.daemon->pid());
      const auto t0 = std::chrono::steady_clock::now();
      std::vector<double> p99s;
      while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(seconds)) {
        if (!sim.reader.wait(std::chrono::milliseconds(200))) continue;
        sim.reader.take([&](const dds::LoopDiagnosticsMsg& m, const dds_sample_info_t&) {
          p99s.push_back(static_cast<double>(m.wakeup_latency.p99_ns) * 1e-3);
        });
      }
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      (on ? cpu_on : cpu_off).push_back((cpu_ticks(sim.daemon->pid()) - d0) / hz / el * 100.0);
      (on ? p99_on : p99_off).push_back(median(p99s));
    }
    state.counters["wakeup_p99_off_us"] = median(p99_off);
    state.counters["wakeup_p99_on_us"] = median(p99_on);
    state.counters["p99_ratio_on_off"] = median(p99_off) > 0 ? median(p99_on) / median(p99_off) : 0;
    state.counters["daemon_cpu_off_pct"] = median(cpu_off);
    state.counters["daemon_cpu_on_pct"] = median(cpu_on);
    state.counters["recording_cpu_pct"] = median(cpu_on) - median(cpu_off);
  }
}
BENCHMARK(BM_SelfRecorderCost)
    ->Args({10, 3, 0})
    ->Args({10, 3, 1})
    ->Args({10, 3, 2})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

/// A browser that reads everything hapticd-view sends and throws it away: the WebSocket opening
/// handshake on a TCP socket, then reads until the server closes (no frame parsing needed: the
/// point is a reader that keeps up, as a browser on the same machine does).
class ReadingBrowser {
 public:
  explicit ReadingBrowser(int port) : fd_(hapticd::test::open_websocket(port)) {
    if (fd_ < 0) return;
    reader_ = std::thread([this] {
      std::vector<char> buf(1 << 16);
      while (true) {
        const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
        if (n <= 0) break;
        bytes_ += static_cast<std::uint64_t>(n);
      }
    });
  }
  ~ReadingBrowser() {
    ::shutdown(fd_, SHUT_RDWR);
    if (reader_.joinable()) reader_.join();
    ::close(fd_);
  }
  ReadingBrowser(const ReadingBrowser&) = delete;
  ReadingBrowser& operator=(const ReadingBrowser&) = delete;

 private:
  int fd_ = -1;
  std::thread reader_;
  std::atomic<std::uint64_t> bytes_{0};
};

/// hapticd-view on a free port of the loopback interface, its output to `out`; `port` is the one
/// it printed (0 if it did not within 20 s).
std::unique_ptr<hapticd::test::ChildProcess> start_viewer(
    const std::string& domain, const std::string& out, std::vector<std::string> extra, int& port,
    const std::string& binary = HAPTICD_BIN_DIR "/hapticd-view") {
  std::vector<std::string> args{"--port",       "0",
                                "--domain",     domain,
                                "--dds-config", HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml"};
  args.insert(args.end(), extra.begin(), extra.end());
  auto view =
      std::make_unique<hapticd::test::ChildProcess>(binary, args, std::vector<std::string>{}, out);
  port = 0;
  for (int i = 0; i < 400 && port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::ifstream f(out);
    const std::string text((std::istreambuf_iterator<char>(f)), {});
    const auto at = text.find("serving http://127.0.0.1:");
    if (at != std::string::npos) port = std::atoi(text.c_str() + at + 25);
  }
  return view;
}

/// The "DDS sample to WebSocket send" figures hapticd-view printed at exit into `out`.
/// With `split`, also its parts (publish to send() p50/p99, send() to the sockets p50/p99), when
/// printed.
bool viewer_sample_to_send(const std::string& out, double& p50, double& p99,
                           std::array<double, 4>* split = nullptr) {
  std::ifstream f(out);
  std::string line;
  while (std::getline(f, line)) {
    const auto at = line.find("WebSocket send:");
    if (at == std::string::npos ||
        std::sscanf(line.c_str() + at, "WebSocket send: %*u frames, p50 %lf us, p99 %lf", &p50,
                    &p99) != 2)
      continue;
    const auto part = line.find("(publish to send()");
    if (split != nullptr && part != std::string::npos &&
        std::sscanf(
            line.c_str() + part,
            "(publish to send() p50 %lf us, p99 %lf us; send() to the sockets p50 %lf us, p99 %lf",
            &(*split)[0], &(*split)[1], &(*split)[2], &(*split)[3]) != 4)
      *split = {};
    return true;
  }
  return false;
}

// hapticd-view's cost to the daemon and its own latency (issue 18): the daemon with the demo
// scene (99 372 + 5 400 triangles, sent to each browser on connect), alternated rounds without
// and with hapticd-view serving `state.range(2)` browsers that read everything. Reported: the
// servo's wake-up p99 without / with (same run), the viewer's CPU, and its DDS sample to
// WebSocket send p50/p99 (hand state publish_time_ns to the frame handed to the sockets, as
// hapticd-view prints it at exit; median over the rounds).
void BM_ViewerCost(benchmark::State& state) {
  const int browsers = static_cast<int>(state.range(2));
  for (auto _ : state) {
    std::vector<double> p50s, p99s;
    int r = 0;
    const AlternatedResult res = alternated_rounds(
        static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
        {"touch.scene=" HAPTICD_BIN_DIR "/../config/scenes/demo.ini"},
        [&](const hapticd::test::TempDir& dir, const std::string& domain) {
          const std::string out = (dir.path() / ("view" + std::to_string(++r) + ".out")).string();
          int port = 0;
          auto view = start_viewer(domain, out, {}, port);
          auto clients = std::make_shared<std::vector<std::unique_ptr<ReadingBrowser>>>();
          for (int b = 0; b < browsers && port > 0; ++b)
            clients->push_back(std::make_unique<ReadingBrowser>(port));
          OnRound round{std::move(view), {}};
          hapticd::test::ChildProcess* proc = round.process.get();
          round.finish = [clients, proc, out, &p50s, &p99s] {
            clients->clear();
            proc->signal(SIGTERM);
            (void)proc->wait_exit(std::chrono::seconds(20));
            double p50 = 0, p99 = 0;
            if (viewer_sample_to_send(out, p50, p99)) {
              p50s.push_back(p50);
              p99s.push_back(p99);
            }
          };
          return round;
        });
    set_counters(state, res, "viewer_cpu_pct");
    state.counters["sample_to_send_p50_us"] = median(p50s);
    state.counters["sample_to_send_p99_us"] = median(p99s);
  }
}
BENCHMARK(BM_ViewerCost)->Args({10, 3, 3})->Iterations(1)->Unit(benchmark::kSecond);

// hapticd-view's DDS sample to WebSocket send against another hapticd-view binary in the same run
// (issue 18): $HAPTICD_VIEW_BASELINE names it (e.g. a build of main; without it only this
// build's is measured). One daemon with the demo scene; `state.range(1)` rounds, each running
// both viewers one after the other (the order alternating) for `state.range(0)` s with three
// browsers that read everything. Reported: the medians over the rounds of each viewer's p50/p99
// as it prints them at exit, their ratios, each viewer's CPU (% of one core), this build's parts
// (publish to send(), send() to the sockets), and the floor: a plain DDS subscriber's
// publish-to-take p99 in this process over the same windows.
void BM_ViewerSampleToSend(benchmark::State& state) {
  const int seconds = static_cast<int>(state.range(0));
  const int rounds = static_cast<int>(state.range(1));
  const char* base_env = std::getenv("HAPTICD_VIEW_BASELINE");
  const std::string baseline = base_env != nullptr ? base_env : "";
  const double hz = static_cast<double>(::sysconf(_SC_CLK_TCK));
  for (auto _ : state) {
    SimDaemon sim({"touch.scene=" HAPTICD_BIN_DIR "/../config/scenes/demo.ini"});
    // The floor: a plain DDS subscriber in this process (a waitset, as hapticd-echo), its
    // publish_time_ns to take over the same windows: what any reader on this machine sees.
    auto hand_topic =
        hd::dds::make_topic<hd::dds::HandStateMsg>(sim.part, hd::dds::kHandStateTopic);
    hd::dds::Reader<hd::dds::HandStateMsg> hand(sim.part, hand_topic,
                                                hd::dds::qos_for_topic(hd::dds::kHandStateTopic));
    std::vector<double> floor_p99s;
    std::array<std::vector<double>, 4> split_parts;  // this build's two parts, p50 and p99
    // [0] this build, [1] the baseline
    std::array<std::vector<double>, 2> p50s, p99s, cpus;
    int n = 0;
    for (int r = 0; r < rounds; ++r) {
      for (int k = 0; k < 2; ++k) {
        const int which = (r + k) % 2;
        if (which == 1 && baseline.empty()) continue;
        const std::string out = (sim.dir.path() / ("send" + std::to_string(++n) + ".out")).string();
        int port = 0;
        std::vector<std::string> extra;
        if (which == 1) extra = {"--web-root", HAPTICD_BIN_DIR "/../share/hapticd-view"};
        auto view = start_viewer(sim.domain, out, extra, port,
                                 which == 1 ? baseline : HAPTICD_BIN_DIR "/hapticd-view");
        if (port == 0) {
          state.SkipWithError("hapticd-view did not start");
          return;
        }
        {
          std::vector<std::unique_ptr<ReadingBrowser>> clients;
          for (int b = 0; b < 3; ++b)
            clients.push_back(std::make_unique<ReadingBrowser>(port));
          std::this_thread::sleep_for(std::chrono::seconds(2));  // past the scene on connect
          const double c0 = cpu_ticks(view->pid());
          const auto t0 = std::chrono::steady_clock::now();
          std::vector<double> ages;
          while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(seconds)) {
            if (!hand.wait(std::chrono::milliseconds(50))) continue;
            hand.take([&](const hd::dds::HandStateMsg& m, const dds_sample_info_t&) {
              const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::steady_clock::now().time_since_epoch())
                                   .count();
              ages.push_back(
                  static_cast<double>(now - static_cast<std::int64_t>(m.publish_time_ns)) * 1e-3);
            });
          }
          std::sort(ages.begin(), ages.end());
          if (!ages.empty()) floor_p99s.push_back(ages[ages.size() * 99 / 100]);
          const double el =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          cpus[which].push_back((cpu_ticks(view->pid()) - c0) / hz / el * 100.0);
        }
        view->signal(SIGTERM);
        (void)view->wait_exit(std::chrono::seconds(20));
        double p50 = 0, p99 = 0;
        std::array<double, 4> split{};
        if (viewer_sample_to_send(out, p50, p99, &split)) {
          p50s[which].push_back(p50);
          p99s[which].push_back(p99);
          if (which == 0)
            for (std::size_t i = 0; i < 4; ++i)
              split_parts[i].push_back(split[i]);
        }
      }
    }
    state.counters["plain_subscriber_p99_us"] = median(floor_p99s);
    state.counters["publish_to_send_call_p50_us"] = median(split_parts[0]);
    state.counters["publish_to_send_call_p99_us"] = median(split_parts[1]);
    state.counters["send_call_to_sockets_p50_us"] = median(split_parts[2]);
    state.counters["send_call_to_sockets_p99_us"] = median(split_parts[3]);
    state.counters["p50_us"] = median(p50s[0]);
    state.counters["p99_us"] = median(p99s[0]);
    state.counters["viewer_cpu_pct"] = median(cpus[0]);
    if (!baseline.empty()) {
      state.counters["baseline_p50_us"] = median(p50s[1]);
      state.counters["baseline_p99_us"] = median(p99s[1]);
      state.counters["baseline_cpu_pct"] = median(cpus[1]);
      state.counters["p99_ratio_vs_baseline"] =
          median(p99s[1]) > 0 ? median(p99s[0]) / median(p99s[1]) : 0;
    }
  }
}
BENCHMARK(BM_ViewerSampleToSend)->Args({10, 4})->Iterations(1)->Unit(benchmark::kSecond);

// The page's frame times (issue 18) drawing the demo scene (104 772 triangles: the 99 372-triangle
// sculpture and its base) and the live hand in Debian's headless Chromium (SwiftShader: WebGL on
// the CPU), in real time (no virtual-time budget): ?selftest&minframes=N makes the page report,
// through hapticd-view --report, the interval between its animation frames and the time to draw
// one (render + a one-pixel read that waits for it) over N drawn frames.
// Args: frames; scene drawn (1) or not (0, ?scene=0: the hand alone, the same page and data: the
// page's and SwiftShader's fixed cost, the baseline); quality (0 the page's choice, 1
// ?quality=full: multisampled, physically based material, 2 ?quality=fast); window width (height
// 2/3 of it).
void BM_PageFrameTimes(benchmark::State& state) {
  const int frames = static_cast<int>(state.range(0));
  const bool draw_scene = state.range(1) != 0;
  const char* quality[] = {"", "&quality=full", "&quality=fast"};
  const auto width = state.range(3);
  const std::string demo = HAPTICD_BIN_DIR "/../config/scenes/demo.ini";
  for (auto _ : state) {
    SimDaemon sim({"touch.scene=" + demo});
    const std::string report = (sim.dir.path() / "report.json").string();
    int port = 0;
    auto view = start_viewer(sim.domain, (sim.dir.path() / "view.out").string(),
                             {"--report", report}, port);
    if (port == 0) {
      state.SkipWithError("hapticd-view did not start");
      return;
    }
    hapticd::test::ChildProcess chromium(
        "/usr/bin/chromium",
        {"--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
         "--enable-unsafe-swiftshader", "--hide-scrollbars",
         "--user-data-dir=" + (sim.dir.path() / "chromium").string(),
         "--window-size=" + std::to_string(width) + "," + std::to_string(width * 2 / 3),
         "--remote-debugging-port=0",
         "http://127.0.0.1:" + std::to_string(port) +
             "/?selftest&minframes=" + std::to_string(frames) + (draw_scene ? "" : "&scene=0") +
             quality[std::clamp<std::int64_t>(state.range(2), 0, 2)]},
        {"HOME=" + sim.dir.path().string()}, (sim.dir.path() / "chromium.log").string());
    nlohmann::json j;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(600);
    while (std::chrono::steady_clock::now() < end && j.is_null()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      std::ifstream f(report);
      const std::string text((std::istreambuf_iterator<char>(f)), {});
      if (!text.empty()) j = nlohmann::json::parse(text, nullptr, false);
      if (j.is_discarded()) j = nullptr;
    }
    chromium.signal(SIGTERM);
    (void)chromium.wait_exit(std::chrono::seconds(20));
    view->signal(SIGTERM);
    (void)view->wait_exit(std::chrono::seconds(20));
    if (j.is_null()) {
      state.SkipWithError("no report from the page within 600 s");
      return;
    }
    const auto& fi = j["frame_interval_ms"];
    const auto& rm = j["render_ms"];
    state.counters["scene_triangles"] = j.value("scene_triangles", 0.0);
    state.counters["scene_drawn"] = j.value("scene_drawn", false) ? 1 : 0;
    state.counters["antialias"] = j.value("antialias", false) ? 1 : 0;
    state.counters["frames"] = rm.value("count", 0.0);
    state.counters["interval_p50_ms"] = fi.value("p50", 0.0);
    state.counters["interval_p99_ms"] = fi.value("p99", 0.0);
    state.counters["render_p50_ms"] = rm.value("p50", 0.0);
    state.counters["render_p99_ms"] = rm.value("p99", 0.0);
    state.counters["render_max_ms"] = rm.value("max", 0.0);
    state.SetLabel(j.value("quality", std::string()) + " on " +
                   j.value("gl_renderer", std::string()));
  }
}
BENCHMARK(BM_PageFrameTimes)
    ->ArgNames({"frames", "scene", "quality", "width"})
    ->Args({60, 0, 2, 960})
    ->Args({60, 1, 2, 960})
    ->Args({60, 1, 1, 960})
    ->Args({60, 0, 1, 960})
    ->Args({60, 0, 2, 480})
    ->Args({60, 1, 2, 480})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
