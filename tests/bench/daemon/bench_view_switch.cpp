// A level of detail or scale switch while touching, as the servo pays for it (docs/BENCHMARKS.md,
// "Levels of detail and scale"): the tick that takes the new touch stage (swap, continue_from,
// the proxies re-seated) against an ordinary touching tick, the stage's build off the servo
// thread, and the 1 kHz loop's overruns with a switch every 250 ms against the same loop without.
// Scene: a closed ball of 102,400 triangles (the demo sculpture's size) with levels of 20,000 and
// 2,000 triangles; the index fingertip pressed 4 mm into its top; the force stage of the
// simulated CyberForce and CyberGrasp (build_modules).
#include <benchmark/benchmark.h>

#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "ball_scene.hpp"
#include "hapticd/daemon/config.hpp"
#include "modules.hpp"
#include "servo.hpp"
#include "servo_fakes.hpp"

namespace hd = hapticd::daemon;
namespace hc = hapticd::collision;

namespace {

constexpr std::uint64_t kMs = 1'000'000;
const Eigen::Vector3d kCentre(0.0, 0.3, 0.1);
constexpr double kBall = 0.05;
constexpr double kTip = 0.008;

struct Calibrated final : hd::SensorStage {
  bool apply(const hd::GloveInput& /*in*/, hapticd::hand::SensorAngles& out) noexcept override {
    out.fill(0.0);
    return true;
  }
};

// The index fingertip on the wrist, pressed 4 mm into the top of the ball.
struct PressingIndex final : hd::HandStage {
  void update(const hapticd::hand::SensorAngles& /*m*/, const Eigen::Isometry3d& /*wrist*/,
              hd::HandOutput& out) noexcept override {
    const Eigen::Vector3d tip = kCentre + Eigen::Vector3d(0.0, 0.0, kBall + kTip - 0.004);
    out.pose.fingertips_world_m[1] = tip;
    out.pose.phalanges_world[5] = {tip + Eigen::Vector3d(0.0, 0.0, 0.02), tip, kTip};
    out.pose.fingertip_dorsal_world[1] = Eigen::Vector3d::UnitZ();
  }
};

struct StillWrist final : hapticd::test::RecordingWrist {
  hd::DeviceStatus read_pose(hd::WristSample& w) noexcept override {
    w.pose = Eigen::Isometry3d::Identity();
    w.time_ns = now_ns;
    return hd::DeviceStatus::kOk;
  }
  std::uint64_t now_ns = 0;
};

struct Rig {
  Rig() {
    const auto cfg = hd::parse_config(
        "[wrist]\nkind = sim\nprofile = devices/cyberforce.ini\n"
        "[fingers]\nkind = sim\nprofile = devices/cybergrasp.ini\n"
        "[force]\nsettings_file = force_control.ini\n",
        "bench_view_switch.ini", HAPTICD_CONFIG_DIR);
    mods = hd::build_modules(cfg);
    hd::ServoStages st;
    st.sensor = std::make_unique<Calibrated>();
    st.hand = std::make_unique<PressingIndex>();
    st.touch = hd::build_touch_stage(scene, views[0]);
    st.force = std::move(mods.force);
    st.wrist = &wrist;
    st.fingers = &fingers;
    servo = std::make_unique<hd::Servo>(std::move(st), glove, hd::ServoParams{}, kMs);
    servo->request_forces(true);
    for (int i = 0; i < 1500; ++i)
      tick(monotonic());
    views[1].levels = {2};
    views[2] = hc::rescaled(views[0], 2.0, kCentre + Eigen::Vector3d(0.0, 0.0, kBall));
  }
  static std::uint64_t monotonic() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000u +
           static_cast<std::uint64_t>(ts.tv_nsec);
  }
  void tick(std::uint64_t now) {
    hd::GloveInput in;
    in.host_time_ns = now;
    in.seq = ++seq;
    in.sensor_count = 22;
    in.health = hd::DeviceHealth::kOk;
    glove.write(in);
    wrist.now_ns = now;
    servo->tick(now);
  }
  /// The touch stage of the next view in turn (level 0, level 2, scale 2), built here.
  std::unique_ptr<hd::TouchStage> next_stage() {
    next = (next + 1) % 3;
    return hd::build_touch_stage(scene, views[next]);
  }

  hd::SharedScene scene = std::make_shared<const hc::Scene>(
      hapticd::test::ball_scene(kCentre, kBall, 160, 320, {20000, 2000}));
  hc::SceneView views[3];
  int next = 0;
  hd::ModuleSet mods;
  hd::TripleBuffer<hd::GloveInput> glove;
  StillWrist wrist;
  hapticd::test::RecordingFingers fingers;
  std::unique_ptr<hd::Servo> servo;
  std::uint64_t seq = 0;
};

Rig& rig() {
  static Rig r;
  return r;
}

// Baseline: an ordinary touching tick (pause/resume as in the switch benchmark).
void BM_TouchingTick_baseline(benchmark::State& state) {
  Rig& r = rig();
  for (auto _ : state) {
    state.PauseTiming();
    const std::uint64_t now = Rig::monotonic();
    state.ResumeTiming();
    r.tick(now);
  }
}
BENCHMARK(BM_TouchingTick_baseline)->Name("BM_ViewSwitchTickBaseline")->Iterations(300);

// The tick that takes a new view's touch stage: the swap, continue_from, the re-seat.
void BM_TouchingTick(benchmark::State& state) {
  Rig& r = rig();
  for (auto _ : state) {
    state.PauseTiming();
    std::unique_ptr<hd::TouchStage> stage = r.next_stage();
    if (!r.servo->offer_touch_stage(stage)) state.SkipWithError("offer refused");
    const std::uint64_t now = Rig::monotonic();
    state.ResumeTiming();
    r.tick(now);
    state.PauseTiming();
    if (!r.servo->touch_swap_done()) state.SkipWithError("not taken");
    r.servo->collect_retired();
    state.ResumeTiming();
  }
}
BENCHMARK(BM_TouchingTick)->Name("BM_ViewSwitchTick")->Iterations(300);

// Off the servo thread: building one view's touch world (BVH, caches) from the loaded scene.
void BM_BuildViewOffServo(benchmark::State& state) {
  Rig& r = rig();
  for (auto _ : state)
    benchmark::DoNotOptimize(r.next_stage());
}
BENCHMARK(BM_BuildViewOffServo)->Iterations(30)->Unit(benchmark::kMillisecond);

// The 1 kHz loop for 3 s on its thread; with state.range(0), a view switch every 250 ms from
// this (control) thread, the stages built before the loop starts (here the servo runs at normal
// priority beside the build on a loaded 2-core machine: a build during the loop would measure the
// competition for the CPU, which SCHED_FIFO settles in the daemon; BM_BuildViewOffServo gives
// the build's own cost). Views in turn: level 1, level 2, level 1 at scale 2. Counters: overruns
// and skipped periods of the loop, switches taken.
void BM_LoopWithSwitches(benchmark::State& state) {
  Rig& r = rig();
  const bool switching = state.range(0) != 0;
  constexpr int kSwitches = 12;
  hc::SceneView views[3];
  views[0].levels = {1};
  views[1].levels = {2};
  views[2] = hc::rescaled(views[0], 2.0, kCentre + Eigen::Vector3d(0.0, 0.0, kBall));
  for (auto _ : state) {
    std::vector<std::unique_ptr<hd::TouchStage>> stages;
    if (switching) {
      for (int i = 0; i < kSwitches; ++i)
        stages.push_back(hd::build_touch_stage(r.scene, views[i % 3]));
    }
    const auto overruns0 = r.servo->stats().overruns.load();
    const auto skipped0 = r.servo->stats().skipped_periods.load();
    std::atomic<bool> stop{false};
    std::atomic<bool> feeding{true};
    std::thread glove([&] {  // a glove record every 10 ms, as the CyberGlove sends them
      while (feeding.load()) {
        hd::GloveInput in;
        in.host_time_ns = Rig::monotonic();
        in.seq = ++r.seq;
        in.sensor_count = 22;
        in.health = hd::DeviceHealth::kOk;
        r.glove.write(in);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    std::thread loop([&] { r.servo->run(stop); });
    int switches = 0;
    for (int i = 0; i < kSwitches; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      if (!switching) continue;
      while (!r.servo->offer_touch_stage(stages[static_cast<std::size_t>(i)]))
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      while (!r.servo->touch_swap_done())
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      ++switches;
    }
    stop.store(true);
    loop.join();
    feeding.store(false);
    glove.join();
    r.servo->collect_retired();
    state.counters["overruns"] = static_cast<double>(r.servo->stats().overruns.load() - overruns0);
    state.counters["skipped_periods"] =
        static_cast<double>(r.servo->stats().skipped_periods.load() - skipped0);
    state.counters["switches"] = switches;
  }
}
BENCHMARK(BM_LoopWithSwitches)
    ->Name("BM_LoopWithViewSwitchesBaseline")
    ->Arg(0)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_LoopWithSwitches)
    ->Name("BM_LoopWithViewSwitches")
    ->Arg(1)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
