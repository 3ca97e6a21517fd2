#include "force_plugin.hpp"

#include <dlfcn.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "hapticd/drivers/force_device.hpp"
#include "hapticd/force_control/force_device_abi.h"
#include "log.hpp"

#ifndef HAPTICD_PLUGIN_DIR
#define HAPTICD_PLUGIN_DIR "/usr/lib/hapticd"
#endif

namespace hapticd::daemon {
namespace {

constexpr std::uint64_t kRecoverRetryNs = 20'000'000;  ///< recover() at most this often
constexpr std::uint32_t kOverrunsToFault = 3;          ///< consecutive overrunning calls

[[noreturn]] void refuse(const PluginSpec& s, const std::string& what) {
  throw std::runtime_error(s.source + ": key '" + s.section + ".plugin' = '" + s.plugin +
                           "': " + what);
}

std::filesystem::path exe_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : exe.parent_path();
}

std::string file_name_of(const std::string& name) {
  return "hapticd-force-" + name + ".so";
}

bool bare_name(const std::string& v) {
  return !v.empty() && std::all_of(v.begin(), v.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

drivers::ForceDeviceKind expected_kind(const PluginSpec& s) {
  return s.section == "wrist" ? drivers::ForceDeviceKind::kWrist
                              : drivers::ForceDeviceKind::kFinger;
}

/// One dlopen'ed plug-in and its checked table of calls.
class Library {
 public:
  Library(const PluginSpec& s, const drivers::ForceDeviceProfile& profile) {
    if (profile.kind != expected_kind(s)) {
      throw std::runtime_error(s.source + ": key '" + s.section + ".profile' = '" + profile.file +
                               "': " + profile.file + ": not a " +
                               (s.section == "wrist" ? "wrist" : "finger") + " device profile");
    }
    if (s.path.empty()) refuse(s, "no plug-in file");
    dl_ = dlopen(s.path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (dl_ == nullptr) {
      const char* e = dlerror();
      refuse(s, std::string("cannot load ") + s.path + ": " + (e != nullptr ? e : "dlopen failed"));
    }
    try {
      void* sym = dlsym(dl_, HAPTICD_FORCE_PLUGIN_ENTRY);
      if (sym == nullptr) {
        refuse(s, s.path + " exports no " HAPTICD_FORCE_PLUGIN_ENTRY
                           "(): not a hapticd force-device plug-in");
      }
      auto entry = reinterpret_cast<hapticd_force_entry_fn>(sym);
      t_ = entry(HAPTICD_FORCE_ABI_VERSION);
      if (t_ == nullptr) {
        refuse(s, s.path + " does not serve force-device ABI version " +
                      std::to_string(HAPTICD_FORCE_ABI_VERSION));
      }
      if (t_->abi_version != HAPTICD_FORCE_ABI_VERSION) {
        refuse(s, s.path + " is built for force-device ABI version " +
                      std::to_string(t_->abi_version) + ", this hapticd speaks version " +
                      std::to_string(HAPTICD_FORCE_ABI_VERSION));
      }
      if (t_->struct_size < sizeof(hapticd_force_calls)) {
        refuse(s, s.path + ": its table of calls is " + std::to_string(t_->struct_size) +
                      " bytes, ABI version " + std::to_string(HAPTICD_FORCE_ABI_VERSION) + " has " +
                      std::to_string(sizeof(hapticd_force_calls)));
      }
      const bool wrist = expected_kind(s) == drivers::ForceDeviceKind::kWrist;
      const std::pair<const char*, bool> needed[] = {
          {"open", t_->open != nullptr},
          {"health", t_->health != nullptr},
          {"recover", t_->recover != nullptr},
          {"fault_reason", t_->fault_reason != nullptr},
          {"close", t_->close != nullptr},
          {"read_wrist", !wrist || t_->read_wrist != nullptr},
          {"write_wrist", !wrist || t_->write_wrist != nullptr},
          {"write_fingers", wrist || t_->write_fingers != nullptr},
      };
      for (const auto& [call, present] : needed) {
        if (!present) {
          refuse(s,
                 s.path + ": the call " + call + " is NULL (a " + s.section + " device needs it)");
        }
      }
      name_ = t_->name != nullptr ? t_->name : "?";
    } catch (...) {
      dlclose(dl_);
      throw;
    }
  }
  ~Library() { dlclose(dl_); }
  Library(const Library&) = delete;
  Library& operator=(const Library&) = delete;
  [[nodiscard]] const hapticd_force_calls& table() const noexcept { return *t_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

 private:
  void* dl_ = nullptr;
  const hapticd_force_calls* t_ = nullptr;
  std::string name_;
};

/// What a plug-in did wrong, counted on the servo thread, reported on the control thread.
enum Misbehaviour : std::size_t {
  kNonFinitePose,
  kNonUnitOrientation,
  kBadSampleTime,
  kOverrun,
  kBadReturn,
  kMisbehaviourCount,
};
constexpr std::array<const char*, kMisbehaviourCount> kMisbehaviourText = {
    "non-finite pose",
    "orientation not a unit quaternion",
    "sample time 0 or in the future",
    "calls overran the call budget (three or more in a row)",
    "return values outside the ABI's codes",
};

/// One opened device of a plug-in: the handle, the timed calls, the daemon's checks.
class Device {
 public:
  Device(std::unique_ptr<Library> lib, const PluginSpec& spec,
         const drivers::ForceDeviceProfile& profile)
      : lib_(std::move(lib)),
        t_(lib_->table()),
        profile_(profile),
        budget_ns_(std::uint64_t{spec.call_budget_us} * 1000) {
    what_ = spec.section + " plug-in '" + lib_->name() + "' (" + spec.path + ")";
    const hapticd_force_profile abi = abi_profile(profile_);
    std::array<char, 512> err{};
    handle_ = t_.open(spec.config.c_str(), spec.config_dir.c_str(), &abi, err.data(), err.size());
    if (handle_ == nullptr) {
      err.back() = '\0';
      refuse(spec, "open failed: " + std::string(err.data()));
    }
    refresh_health();
  }
  ~Device() { close(); }
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  [[nodiscard]] bool open() const noexcept { return handle_ != nullptr; }
  [[nodiscard]] void* handle() const noexcept { return handle_; }
  [[nodiscard]] const hapticd_force_calls& table() const noexcept { return t_; }
  [[nodiscard]] const drivers::ForceDeviceProfile& profile() const noexcept { return profile_; }

  /// Servo: the start of one of the link's calls (its plug-in calls: health, recover, then the
  /// read or write), timed as one against the budget.
  void begin() noexcept { t0_ns_ = monotonic_ns(); }
  /// Servo: the end of it. A third overrunning link call in a row, and every one after it until
  /// one is in time again, is an error whatever the plug-in returned, and so is the health.
  DeviceStatus end(DeviceStatus st) noexcept {
    end_ns_ = monotonic_ns();
    const std::uint64_t dt = end_ns_ - t0_ns_;
    if (dt > longest_ns_.load(std::memory_order_relaxed)) {
      longest_ns_.store(dt, std::memory_order_relaxed);
    }
    if (dt <= budget_ns_) {
      overrun_streak_ = 0;
      return st;
    }
    if (++overrun_streak_ < kOverrunsToFault) return st;
    count(kOverrun);
    health_.store(DeviceHealth::kError, std::memory_order_relaxed);
    return DeviceStatus::kError;
  }

  /// Servo: a status code of the ABI to the tick's.
  DeviceStatus status(int r) noexcept {
    switch (r) {
      case HAPTICD_FORCE_OK:
        return DeviceStatus::kOk;
      case HAPTICD_FORCE_NOT_ACTIVE:
        return DeviceStatus::kNotActive;
      case HAPTICD_FORCE_ERROR:
        return DeviceStatus::kError;
      default:
        count(kBadReturn);
        return DeviceStatus::kError;
    }
  }

  /// Servo, once per tick: the unit's health, and recover() every kRecoverRetryNs while it is in
  /// error.
  void refresh_health() noexcept {
    if (handle_ == nullptr) return;
    const int h = t_.health(handle_);
    DeviceHealth dh = DeviceHealth::kError;
    switch (h) {
      case HAPTICD_FORCE_HEALTH_OK:
        dh = DeviceHealth::kOk;
        break;
      case HAPTICD_FORCE_HEALTH_CONNECTING:
        dh = DeviceHealth::kConnecting;
        break;
      case HAPTICD_FORCE_HEALTH_ERROR:
        break;
      default:
        count(kBadReturn);
        break;
    }
    if (overrun_streak_ >= kOverrunsToFault) dh = DeviceHealth::kError;
    health_.store(dh, std::memory_order_relaxed);
    if (h != HAPTICD_FORCE_HEALTH_ERROR) return;
    const std::uint64_t now = monotonic_ns();
    if (now - last_recover_ns_ < kRecoverRetryNs) return;
    last_recover_ns_ = now;
    (void)status(t_.recover(handle_));
  }

  [[nodiscard]] DeviceHealth health() const noexcept {
    return health_.load(std::memory_order_relaxed);
  }
  /// Servo: when the last link call ended (CLOCK_MONOTONIC), for the sample-time check.
  [[nodiscard]] std::uint64_t end_ns() const noexcept { return end_ns_; }

  void count(Misbehaviour m) noexcept { counts_[m].fetch_add(1, std::memory_order_relaxed); }

  /// Control thread: misbehaviour counted since the last report, and the unit's fault reason
  /// when it went into error.
  std::string take_report() {
    std::string out;
    for (std::size_t m = 0; m < kMisbehaviourCount; ++m) {
      const std::uint64_t n = counts_[m].load(std::memory_order_relaxed);
      if (n == reported_[m]) continue;
      out += (out.empty() ? "" : "; ") + std::to_string(n - reported_[m]) + " x " +
             kMisbehaviourText[m];
      if (m == kOverrun) {
        out += " (budget " + std::to_string(budget_ns_ / 1000) + " us, longest call " +
               std::to_string(longest_ns_.load(std::memory_order_relaxed) / 1000) + " us)";
      }
      reported_[m] = n;
    }
    const DeviceHealth h = health();
    if (h == DeviceHealth::kError && reported_health_ != DeviceHealth::kError && handle_) {
      std::array<char, 256> reason{};
      t_.fault_reason(handle_, reason.data(), reason.size());
      reason.back() = '\0';
      out += std::string(out.empty() ? "" : "; ") +
             "in error: " + (reason[0] != '\0' ? reason.data() : "(no reason given)");
    }
    reported_health_ = h;
    return out.empty() ? out : what_ + ": " + out;
  }

  /// Control thread, with the servo stopped: the plug-in's close (output to zero, unit idle).
  void close() noexcept {
    if (handle_ == nullptr) return;
    t_.close(handle_);
    handle_ = nullptr;
    health_.store(DeviceHealth::kConnecting, std::memory_order_relaxed);
  }

  /// Any thread: the plug-in's test hook.
  void inject_fault(std::uint64_t ns) noexcept {
    if (handle_ != nullptr && t_.inject_fault != nullptr) (void)t_.inject_fault(handle_, ns);
  }

 private:
  std::unique_ptr<Library> lib_;
  const hapticd_force_calls& t_;
  drivers::ForceDeviceProfile profile_;
  std::uint64_t budget_ns_;
  std::string what_;
  void* handle_ = nullptr;
  std::uint32_t overrun_streak_ = 0;
  std::uint64_t t0_ns_ = 0;
  std::uint64_t end_ns_ = 0;
  std::uint64_t last_recover_ns_ = 0;
  std::atomic<DeviceHealth> health_{DeviceHealth::kConnecting};
  std::atomic<std::uint64_t> longest_ns_{0};
  std::array<std::atomic<std::uint64_t>, kMisbehaviourCount> counts_{};
  std::array<std::uint64_t, kMisbehaviourCount> reported_{};
  DeviceHealth reported_health_ = DeviceHealth::kOk;
};

/// What the two links share: the device, its health, close and report.
template <class Link>
class PluginLink : public Link {
 public:
  explicit PluginLink(std::unique_ptr<Device> d) : dev_(std::move(d)) {}
  [[nodiscard]] DeviceHealth health() const noexcept override { return dev_->health(); }
  void close() noexcept override { dev_->close(); }
  [[nodiscard]] std::string take_report() override { return dev_->take_report(); }

 protected:
  std::unique_ptr<Device> dev_;
};

class PluginWrist final : public PluginLink<WristLink> {
 public:
  using PluginLink::PluginLink;
  DeviceStatus read_pose(WristSample& w) noexcept override {
    if (!dev_->open()) return DeviceStatus::kNotActive;
    dev_->begin();
    dev_->refresh_health();
    hapticd_force_wrist_sample s{};
    const DeviceStatus st = dev_->end(dev_->status(dev_->table().read_wrist(dev_->handle(), &s)));
    if (st != DeviceStatus::kOk) return st;
    const Eigen::Vector3d p(s.position_m[0], s.position_m[1], s.position_m[2]);
    const Eigen::Quaterniond q(s.orientation_wxyz[0], s.orientation_wxyz[1], s.orientation_wxyz[2],
                               s.orientation_wxyz[3]);
    if (!p.allFinite() || !q.coeffs().allFinite()) {
      dev_->count(kNonFinitePose);
      return DeviceStatus::kError;
    }
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      dev_->count(kNonUnitOrientation);
      return DeviceStatus::kError;
    }
    if (s.time_ns == 0 || s.time_ns > dev_->end_ns()) {
      dev_->count(kBadSampleTime);
      return DeviceStatus::kError;
    }
    w.pose = Eigen::Isometry3d::Identity();
    w.pose.translation() = p;
    w.pose.linear() = q.normalized().toRotationMatrix();
    w.time_ns = s.time_ns;
    return DeviceStatus::kOk;
  }
  DeviceStatus write_force(const Eigen::Vector3d& force_n) noexcept override {
    if (!dev_->open()) return DeviceStatus::kNotActive;
    dev_->begin();
    Eigen::Vector3d f = force_n;
    const bool refused = !f.allFinite();
    if (refused) {
      f.setZero();
    } else {
      (void)drivers::clamp_wrist_force(dev_->profile(), f);
    }
    const double a[3] = {f.x(), f.y(), f.z()};
    const DeviceStatus st = dev_->end(dev_->status(dev_->table().write_wrist(dev_->handle(), a)));
    return refused ? DeviceStatus::kError : st;
  }
};

class PluginFingers final : public PluginLink<FingerLink> {
 public:
  using PluginLink::PluginLink;
  DeviceStatus write_tensions(const std::array<double, kFingerCount>& tension_n) noexcept override {
    if (!dev_->open()) return DeviceStatus::kNotActive;
    dev_->begin();
    dev_->refresh_health();
    std::array<double, kFingerCount> t = tension_n;
    const bool refused =
        !std::all_of(t.begin(), t.end(), [](double x) { return std::isfinite(x); });
    if (refused) {
      t.fill(0.0);
    } else {
      (void)drivers::clamp_finger_tensions(dev_->profile(), t);
    }
    const DeviceStatus st =
        dev_->end(dev_->status(dev_->table().write_fingers(dev_->handle(), t.data())));
    return refused ? DeviceStatus::kError : st;
  }
};

std::unique_ptr<Device> open_device(const PluginSpec& spec,
                                    const drivers::ForceDeviceProfile& profile) {
  return std::make_unique<Device>(std::make_unique<Library>(spec, profile), spec, profile);
}

std::function<void(std::uint64_t)> fault_hook(Device* d) {
  if (d->table().inject_fault == nullptr) return {};
  return [d](std::uint64_t ns) { d->inject_fault(ns); };
}

}  // namespace

hapticd_force_profile abi_profile(const drivers::ForceDeviceProfile& p) {
  hapticd_force_profile a{};
  a.file = p.file.c_str();
  a.model = p.model.c_str();
  a.kind = p.kind == drivers::ForceDeviceKind::kWrist ? HAPTICD_FORCE_WRIST : HAPTICD_FORCE_FINGERS;
  a.channels = static_cast<std::uint32_t>(p.channels);
  a.max_force_n = p.max_force_n;
  a.continuous_force_n = p.continuous_force_n;
  a.max_stiffness_n_per_m = p.max_stiffness_n_per_m;
  a.loop_rate_hz = p.loop_rate_hz;
  for (std::size_t i = 0; i < 3; ++i) {
    a.workspace_min_m[i] = p.workspace_min_m[i];
    a.workspace_max_m[i] = p.workspace_max_m[i];
    a.actuated_axes[i] = p.actuated_axes[i] ? 1 : 0;
  }
  a.pull_only = p.pull_only ? 1 : 0;
  return a;
}

std::string resolve_plugin_path(const std::string& name) {
  const std::string file = file_name_of(name);
  for (const std::filesystem::path& dir : {exe_dir(), std::filesystem::path(HAPTICD_PLUGIN_DIR)}) {
    if (dir.empty()) continue;
    std::error_code ec;
    const auto p = dir / file;
    if (std::filesystem::is_regular_file(p, ec)) return p.string();
  }
  return {};
}

PluginSpec plugin_spec(const DaemonConfig& cfg, const ForceDeviceConfig& dev) {
  PluginSpec s;
  s.section = &dev == &cfg.wrist ? "wrist" : "fingers";
  s.source = cfg.source;
  s.config_dir = dev.config_dir;
  s.call_budget_us = dev.plugin_call_budget_us;
  if (dev.kind == ForceDeviceSource::kSim) {
    s.plugin = "sim";
    if (!dev.sim_motion.empty()) s.config = "motion=" + dev.sim_motion;
  } else {
    s.plugin = dev.plugin;
    s.config = dev.plugin_config;
  }
  if (bare_name(s.plugin)) {
    s.path = resolve_plugin_path(s.plugin);
    if (s.path.empty()) {
      refuse(s, "no " + file_name_of(s.plugin) + " next to this executable (" + exe_dir().string() +
                    ") or in " HAPTICD_PLUGIN_DIR);
    }
  } else {
    s.path = s.plugin;
  }
  return s;
}

void check_force_plugin(const PluginSpec& spec, const drivers::ForceDeviceProfile& profile) {
  const Library lib(spec, profile);
  if (lib.table().check == nullptr) return;
  const hapticd_force_profile abi = abi_profile(profile);
  std::array<char, 512> err{};
  if (lib.table().check(spec.config.c_str(), spec.config_dir.c_str(), &abi, err.data(),
                        err.size()) != 0) {
    err.back() = '\0';
    refuse(spec, "plugin_config '" + spec.config + "' refused: " + std::string(err.data()));
  }
}

OpenedWrist open_wrist_plugin(const PluginSpec& spec, const drivers::ForceDeviceProfile& profile) {
  auto d = open_device(spec, profile);
  OpenedWrist w;
  w.inject_fault = fault_hook(d.get());
  w.link = std::make_unique<PluginWrist>(std::move(d));
  return w;
}

OpenedFingers open_finger_plugin(const PluginSpec& spec,
                                 const drivers::ForceDeviceProfile& profile) {
  auto d = open_device(spec, profile);
  OpenedFingers f;
  f.inject_fault = fault_hook(d.get());
  f.link = std::make_unique<PluginFingers>(std::move(d));
  return f;
}

}  // namespace hapticd::daemon
