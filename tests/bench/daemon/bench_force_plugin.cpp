// One tick's force-device calls (wrist pose read, wrist force write, finger tensions write)
// through the `sim` plug-in as the daemon makes them (dlopen'ed hapticd-force-sim.so behind the
// tick's WristLink / FingerLink, daemon/src/force_plugin.cpp), against the same simulated
// devices called in-process as the daemon called them before the plug-in ABI (virtual calls on
// drivers::WristDevice / FingerDevice, the pose turned into the tick's WristSample), in the same
// run. docs/BENCHMARKS.md, "Force-device plug-ins".
#include <benchmark/benchmark.h>
#include <dlfcn.h>

#include <Eigen/Geometry>
#include <memory>
#include <string>

#include "hapticd/daemon/config.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/sim/force_sim.hpp"
#include "hapticd/force_control/force_device_abi.h"
#include "log.hpp"
#include "modules.hpp"

namespace hd = hapticd::daemon;
namespace {

const char* kDevices =
    "[wrist]\nkind = plugin\nplugin = sim\nprofile = devices/cyberforce.ini\n"
    "plugin_config = motion=motions/wrist-explore-demo.ini\n"
    "[fingers]\nkind = plugin\nplugin = sim\nprofile = devices/cybergrasp.ini\n"
    "[force]\nsettings_file = force_control.ini\n";

/// A small force that changes each tick, inside both profiles.
Eigen::Vector3d force_at(int i) {
  return {0.5 + 0.001 * (i % 100), -0.2, 0.3};
}

void BM_DeviceCallsThroughSimPlugin(benchmark::State& state) {
  const auto cfg = hd::parse_config(kDevices, "bench.ini", HAPTICD_CONFIG_DIR);
  hd::ModuleSet m = hd::build_modules(cfg);
  hd::WristSample w;
  int i = 0;
  for (auto _ : state) {
    const auto r = m.wrist->read_pose(w);
    const auto f = m.wrist->write_force(force_at(i));
    const auto t = m.fingers->write_tensions({1.0, 1.0, 1.0, 1.0, 0.001 * (i % 100)});
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(f);
    benchmark::DoNotOptimize(t);
    benchmark::DoNotOptimize(w.pose);
    ++i;
  }
  if (m.wrist->health() != hd::DeviceHealth::kOk) state.SkipWithError("wrist not healthy");
}
BENCHMARK(BM_DeviceCallsThroughSimPlugin)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_DeviceCallsInProcess(benchmark::State& state) {
  using namespace hapticd;
  const auto wp = drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cyberforce.ini");
  const auto fp = drivers::load_force_device_profile(HAPTICD_CONFIG_DIR "/devices/cybergrasp.ini");
  const auto motion =
      sim::load_wrist_motion(HAPTICD_CONFIG_DIR "/motions/wrist-explore-demo.ini", wp);
  auto wrist_sim =
      std::make_unique<sim::SimCyberForce>(wp, sim::wrist_motion_path(motion.waypoints));
  auto finger_sim = std::make_unique<sim::SimCyberGrasp>(fp);
  drivers::WristDevice& wrist = *wrist_sim;
  drivers::FingerDevice& fingers = *finger_sim;
  for (drivers::ForceDevice* d :
       {static_cast<drivers::ForceDevice*>(&wrist), static_cast<drivers::ForceDevice*>(&fingers)}) {
    if (d->configure() != drivers::Status::kOk || d->activate() != drivers::Status::kOk) {
      state.SkipWithError("bring-up failed");
      return;
    }
  }
  drivers::WristState s;
  hd::WristSample w;
  int i = 0;
  for (auto _ : state) {
    // As the in-process adapter did: state check (recovery), read, pose to the tick's sample.
    benchmark::DoNotOptimize(wrist.state());
    const auto r = wrist.read(s);
    w.pose = Eigen::Isometry3d::Identity();
    w.pose.translation() = s.position_m;
    w.pose.linear() = s.orientation.normalized().toRotationMatrix();
    w.time_ns = s.host_time_ns;
    const auto f = wrist.write(force_at(i));
    benchmark::DoNotOptimize(fingers.state());
    const auto t = fingers.write({1.0, 1.0, 1.0, 1.0, 0.001 * (i % 100)});
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(f);
    benchmark::DoNotOptimize(t);
    benchmark::DoNotOptimize(w.pose);
    ++i;
  }
}
BENCHMARK(BM_DeviceCallsInProcess)->Repetitions(5)->ReportAggregatesOnly(true);

// The ABI's own cost: the same calls on the sim plug-in's table, straight from dlopen, without
// the daemon's checks (no call-budget clock reads, no finite checks, no clamping).
void BM_DeviceCallsRawAbi(benchmark::State& state) {
  using namespace hapticd;
  void* dl = dlopen(HAPTICD_BIN_DIR "/hapticd-force-sim.so", RTLD_NOW | RTLD_LOCAL);
  if (dl == nullptr) {
    state.SkipWithError("no hapticd-force-sim.so");
    return;
  }
  auto entry = reinterpret_cast<hapticd_force_entry_fn>(dlsym(dl, HAPTICD_FORCE_PLUGIN_ENTRY));
  const hapticd_force_calls* t = entry(HAPTICD_FORCE_ABI_VERSION);
  const std::string wfile = HAPTICD_CONFIG_DIR "/devices/cyberforce.ini";
  const std::string ffile = HAPTICD_CONFIG_DIR "/devices/cybergrasp.ini";
  hapticd_force_profile wp{}, fp{};
  wp.file = wfile.c_str();
  wp.kind = HAPTICD_FORCE_WRIST;
  fp.file = ffile.c_str();
  fp.kind = HAPTICD_FORCE_FINGERS;
  char err[256] = "";
  void* w =
      t->open("motion=motions/wrist-explore-demo.ini", HAPTICD_CONFIG_DIR, &wp, err, sizeof err);
  void* f = t->open("", HAPTICD_CONFIG_DIR, &fp, err, sizeof err);
  if (w == nullptr || f == nullptr) {
    state.SkipWithError(err);
    return;
  }
  hapticd_force_wrist_sample s{};
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(t->health(w));
    benchmark::DoNotOptimize(t->read_wrist(w, &s));
    const Eigen::Vector3d fv = force_at(i);
    const double fa[3] = {fv.x(), fv.y(), fv.z()};
    benchmark::DoNotOptimize(t->write_wrist(w, fa));
    benchmark::DoNotOptimize(t->health(f));
    const double ta[5] = {1.0, 1.0, 1.0, 1.0, 0.001 * (i % 100)};
    benchmark::DoNotOptimize(t->write_fingers(f, ta));
    benchmark::DoNotOptimize(s);
    ++i;
  }
  t->close(w);
  t->close(f);
  dlclose(dl);
}
BENCHMARK(BM_DeviceCallsRawAbi)->Repetitions(5)->ReportAggregatesOnly(true);

// What the daemon's checks spend on the call-budget clock: the CLOCK_MONOTONIC reads one tick
// makes (two per link call: three link calls).
void BM_SixClockReads(benchmark::State& state) {
  for (auto _ : state) {
    for (int k = 0; k < 6; ++k)
      benchmark::DoNotOptimize(hd::monotonic_ns());
  }
}
BENCHMARK(BM_SixClockReads)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
