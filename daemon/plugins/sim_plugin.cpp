// The `sim` force-device plug-in: drivers_sim's simulated CyberForce and CyberGrasp behind the C
// ABI of hapticd/force_control/force_device_abi.h, so the daemon reaches the simulator the way it
// reaches a real unit (dlopen, the same calls, the same checks).
//
// plugin_config: empty, or `motion=PATH` (wrist only): the scripted motion of the simulated
// user's wrist (config/motions/*.ini; relative to the daemon's configuration folder), or
// `motion=bag:DIR`: the wrist poses a bag recorded (its /hapticd/hand_state messages' wrist_pose,
// docs/RECORDING.md "Replay through the daemon"), served at their recorded times from the first
// read on. Without it the wrist rests at the centre of the profile's workspace.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "hapticd/common/text.hpp"
#include "hapticd/daemon/bag/wrist_poses.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/sim/force_sim.hpp"
#include "hapticd/force_control/force_device_abi.h"
#include "plugin_items.hpp"

namespace {

using hapticd::drivers::DeviceState;
using hapticd::drivers::Status;
namespace sim = hapticd::sim;

using hapticd::force::plugins::put;

/// What plugin_config says, with relative paths resolved against `config_dir`.
struct SimConfig {
  std::string motion;  ///< absolute, or empty
  bool bag = false;    ///< motion names a bag folder (motion=bag:DIR)
};

SimConfig parse_config(const char* config, const char* config_dir) {
  SimConfig c;
  std::string rest = config != nullptr ? config : "";
  std::size_t pos = 0;
  while (pos < rest.size()) {
    std::size_t end = rest.find_first_of(" \t;", pos);
    if (end == std::string::npos) end = rest.size();
    const std::string item = rest.substr(pos, end - pos);
    pos = end + 1;
    if (hapticd::common::trim(item).empty()) continue;
    const auto eq = item.find('=');
    const std::string key = item.substr(0, eq);
    if (eq == std::string::npos || key != "motion" || eq + 1 == item.size()) {
      throw std::runtime_error("plugin_config item '" + item +
                               "': the sim plug-in takes only motion=PATH or motion=bag:DIR");
    }
    std::string value = item.substr(eq + 1);
    c.bag = value.starts_with("bag:");
    if (c.bag) value.erase(0, 4);
    if (value.empty()) {
      throw std::runtime_error("plugin_config item '" + item + "': motion=bag: names no folder");
    }
    std::filesystem::path p(value);
    if (p.is_relative() && config_dir != nullptr) p = std::filesystem::path(config_dir) / p;
    c.motion = p.lexically_normal().string();
  }
  return c;
}

hapticd::drivers::ForceDeviceProfile load_profile(const hapticd_force_profile* p) {
  if (p == nullptr || p->file == nullptr) throw std::runtime_error("no device profile");
  return hapticd::drivers::load_force_device_profile(p->file);
}

int health_code(DeviceState s) noexcept {
  switch (s) {
    case DeviceState::kActive:
      return HAPTICD_FORCE_HEALTH_OK;
    case DeviceState::kError:
      return HAPTICD_FORCE_HEALTH_ERROR;
    case DeviceState::kUnconfigured:
    case DeviceState::kInactive:
      return HAPTICD_FORCE_HEALTH_CONNECTING;
  }
  return HAPTICD_FORCE_HEALTH_ERROR;
}

int status_code(Status s) noexcept {
  switch (s) {
    case Status::kOk:
      return HAPTICD_FORCE_OK;
    case Status::kNotActive:
      return HAPTICD_FORCE_NOT_ACTIVE;
    default:
      return HAPTICD_FORCE_ERROR;
  }
}

/// A bag's recorded wrist poses, served in their recorded timing: the bag's first pose at the
/// first read, then each read the recorded pose at the same time since (linear between two
/// recorded ticks, the orientation normalised-linear), the last one held after the bag's end.
/// Loaded at set-up; reads allocate nothing (an index that only moves forward).
class RecordedWrist {
 public:
  RecordedWrist(const std::string& dir, const hapticd::drivers::ForceDeviceProfile& profile) {
    const auto poses = hapticd::daemon::bag::read_wrist_poses(dir);
    if (poses.empty()) {
      throw std::runtime_error("plugin_config motion=bag:" + dir +
                               ": the bag holds no /hapticd/hand_state message (no wrist pose)");
    }
    poses_.reserve(poses.size());
    for (const auto& r : poses) {
      for (std::size_t i = 0; i < 3; ++i) {
        // The recorded poses were the tracked ones, inside the workspace (a small margin for
        // the tracking's rounding): another device's bag is refused, not served.
        const double lo = profile.workspace_min_m[i], hi = profile.workspace_max_m[i];
        const double margin = 1e-6 + 1e-3 * (hi - lo);
        if (r.position_m[i] < lo - margin || r.position_m[i] > hi + margin) {
          throw std::runtime_error("plugin_config motion=bag:" + dir + ": hand state seq " +
                                   std::to_string(r.seq) + ": wrist position " + "xyz"[i] + " = " +
                                   std::to_string(r.position_m[i]) + " m is outside " +
                                   profile.file + "'s workspace [" + std::to_string(lo) + ", " +
                                   std::to_string(hi) + "]");
        }
      }
      Pose p;
      p.t_ns = r.tick_time_ns - poses.front().tick_time_ns;
      p.position = Eigen::Vector3d(r.position_m[0], r.position_m[1], r.position_m[2]);
      p.orientation = Eigen::Quaterniond(r.orientation_wxyz[0], r.orientation_wxyz[1],
                                         r.orientation_wxyz[2], r.orientation_wxyz[3]);
      poses_.push_back(p);
    }
  }

  /// The recorded pose for a read at `now_ns` (CLOCK_MONOTONIC). Servo thread; no allocation.
  void at(std::uint64_t now_ns, Eigen::Vector3d& position,
          Eigen::Quaterniond& orientation) noexcept {
    if (!started_) {
      started_ = true;
      origin_ns_ = now_ns;
    }
    const std::uint64_t t = now_ns > origin_ns_ ? now_ns - origin_ns_ : 0;
    while (next_ + 1 < poses_.size() && poses_[next_ + 1].t_ns <= t)
      ++next_;
    const Pose& a = poses_[next_];
    if (next_ + 1 == poses_.size() || t <= a.t_ns) {
      position = a.position;
      orientation = a.orientation;
      return;
    }
    const Pose& b = poses_[next_ + 1];
    const double u = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    position = a.position + u * (b.position - a.position);
    Eigen::Vector4d qa = a.orientation.coeffs(), qb = b.orientation.coeffs();
    if (qa.dot(qb) < 0.0) qb = -qb;
    Eigen::Vector4d q = qa + u * (qb - qa);
    q.normalize();
    orientation.coeffs() = q;
  }

 private:
  struct Pose {
    std::uint64_t t_ns = 0;  ///< since the bag's first hand state
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  };
  std::vector<Pose> poses_;
  std::size_t next_ = 0;
  bool started_ = false;
  std::uint64_t origin_ns_ = 0;
};

/// One opened simulated unit. The servo-side calls run on one thread; `health_` mirrors the
/// unit's state for fault_reason on the control thread.
struct Handle {
  std::unique_ptr<sim::SimCyberForce> wrist;
  std::unique_ptr<sim::SimCyberGrasp> fingers;
  std::unique_ptr<RecordedWrist> recorded;  ///< motion=bag:DIR: the poses read() reports
  hapticd::drivers::ForceDevice* device = nullptr;
  std::atomic<int> health{HAPTICD_FORCE_HEALTH_CONNECTING};
  std::atomic<bool> injected{false};  ///< the last error came from inject_fault (sim_fault)

  int observe() noexcept {
    const int h = health_code(device->state());
    health.store(h, std::memory_order_relaxed);
    return h;
  }
};

std::unique_ptr<Handle> make_handle(const char* config, const char* config_dir,
                                    const hapticd_force_profile* p) {
  const SimConfig cfg = parse_config(config, config_dir);
  auto profile = load_profile(p);
  auto h = std::make_unique<Handle>();
  if (profile.kind == hapticd::drivers::ForceDeviceKind::kWrist) {
    sim::WristPath path;
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
    if (cfg.bag) {
      h->recorded = std::make_unique<RecordedWrist>(cfg.motion, profile);
    }
    if (!cfg.motion.empty() && !cfg.bag) {
      const auto motion = sim::load_wrist_motion(cfg.motion, profile);
      path = sim::wrist_motion_path(motion.waypoints);
      orientation = motion.orientation;
      if (motion.hand_stiffness_n_per_m) {
        profile.sim_hand_stiffness_n_per_m = *motion.hand_stiffness_n_per_m;
      }
    } else {
      Eigen::Vector3d centre;
      for (std::size_t i = 0; i < 3; ++i)
        centre[static_cast<Eigen::Index>(i)] =
            0.5 * (profile.workspace_min_m[i] + profile.workspace_max_m[i]);
      path = [centre](double) { return centre; };
    }
    h->wrist = std::make_unique<sim::SimCyberForce>(profile, std::move(path));
    h->wrist->set_orientation(orientation);
    h->device = h->wrist.get();
  } else {
    if (!cfg.motion.empty()) {
      throw std::runtime_error("plugin_config motion=" + cfg.motion +
                               ": only for a wrist device (" + profile.file + " is a finger one)");
    }
    h->fingers = std::make_unique<sim::SimCyberGrasp>(profile);
    h->device = h->fingers.get();
  }
  return h;
}

int sim_check(const char* config, const char* config_dir, const hapticd_force_profile* p, char* err,
              std::size_t len) {
  try {
    (void)make_handle(config, config_dir, p);  // builds the model; opens nothing
    return 0;
  } catch (const std::exception& e) {
    put(err, len, e.what());
    return 1;
  }
}

void* sim_open(const char* config, const char* config_dir, const hapticd_force_profile* p,
               char* err, std::size_t len) {
  try {
    auto h = make_handle(config, config_dir, p);
    if (h->device->configure() != Status::kOk || h->device->activate() != Status::kOk) {
      put(err, len, "the simulated unit refused configure/activate");
      return nullptr;
    }
    h->observe();
    return h.release();
  } catch (const std::exception& e) {
    put(err, len, e.what());
    return nullptr;
  }
}

Handle* of(void* h) noexcept {
  return static_cast<Handle*>(h);
}

int sim_read_wrist(void* handle, hapticd_force_wrist_sample* out) {
  Handle* h = of(handle);
  if (h->wrist == nullptr || out == nullptr) return HAPTICD_FORCE_ERROR;
  hapticd::drivers::WristState s;
  const Status st = h->wrist->read(s);
  h->observe();
  if (st != Status::kOk) return status_code(st);
  // A replayed bag: the recorded pose, not the model's (the unit's state, faults and writes
  // stay the model's).
  if (h->recorded) h->recorded->at(s.host_time_ns, s.position_m, s.orientation);
  out->time_ns = s.host_time_ns;
  for (int i = 0; i < 3; ++i)
    out->position_m[i] = s.position_m[i];
  out->orientation_wxyz[0] = s.orientation.w();
  out->orientation_wxyz[1] = s.orientation.x();
  out->orientation_wxyz[2] = s.orientation.y();
  out->orientation_wxyz[3] = s.orientation.z();
  return HAPTICD_FORCE_OK;
}

int sim_write_wrist(void* handle, const double force_n[3]) {
  Handle* h = of(handle);
  if (h->wrist == nullptr || force_n == nullptr) return HAPTICD_FORCE_ERROR;
  const Status st = h->wrist->write(Eigen::Vector3d(force_n[0], force_n[1], force_n[2]));
  h->observe();
  return status_code(st);
}

int sim_write_fingers(void* handle, const double tension_n[5]) {
  Handle* h = of(handle);
  if (h->fingers == nullptr || tension_n == nullptr) return HAPTICD_FORCE_ERROR;
  std::array<double, 5> t{};
  std::copy(tension_n, tension_n + 5, t.begin());
  const Status st = h->fingers->write(t);
  h->observe();
  return status_code(st);
}

int sim_health(void* handle) {
  return of(handle)->observe();
}

int sim_recover(void* handle) {
  Handle* h = of(handle);
  if (h->device->state() != DeviceState::kError)
    return h->observe() == HAPTICD_FORCE_HEALTH_OK ? HAPTICD_FORCE_OK : HAPTICD_FORCE_NOT_ACTIVE;
  Status st = h->device->reset();
  if (st == Status::kOk) st = h->device->configure();
  if (st == Status::kOk) st = h->device->activate();
  if (h->observe() == HAPTICD_FORCE_HEALTH_OK) h->injected.store(false, std::memory_order_relaxed);
  return status_code(st);
}

void sim_fault_reason(void* handle, char* buf, std::size_t len) {
  const Handle* h = of(handle);
  if (h->health.load(std::memory_order_relaxed) != HAPTICD_FORCE_HEALTH_ERROR) {
    put(buf, len, "");
  } else if (h->injected.load(std::memory_order_relaxed)) {
    put(buf, len, "simulated fault (inject_fault: the sim_fault command)");
  } else {
    put(buf, len, "simulated unit in its error state");
  }
}

void sim_close(void* handle) {
  Handle* h = of(handle);
  if (h == nullptr) return;
  (void)h->device->deactivate();  // output to zero first
  delete h;
}

int sim_inject_fault(void* handle, std::uint64_t duration_ns) {
  Handle* h = of(handle);
  h->injected.store(true, std::memory_order_relaxed);
  if (h->wrist) h->wrist->request_fault(duration_ns);
  if (h->fingers) h->fingers->request_fault(duration_ns);
  return HAPTICD_FORCE_OK;
}

constexpr hapticd_force_calls kTable = {
    HAPTICD_FORCE_ABI_VERSION,
    sizeof(hapticd_force_calls),
    "sim",
    sim_check,
    sim_open,
    sim_read_wrist,
    sim_write_wrist,
    sim_write_fingers,
    sim_health,
    sim_recover,
    sim_fault_reason,
    sim_close,
    sim_inject_fault,
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const hapticd_force_calls* hapticd_force_plugin(
    std::uint32_t daemon_abi_version) {
  return daemon_abi_version == HAPTICD_FORCE_ABI_VERSION ? &kTable : nullptr;
}
