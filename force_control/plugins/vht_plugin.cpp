// The `vht` force-device plug-in: a CyberGrasp driven through the vendor's VirtualHand SDK, built
// only where the SDK is found (-DHAPTICD_VHT_ROOT=..., docs/FORCE_DEVICES.md). Written against the
// SDK facts of ../shared/spec/devices.md and nothing else; where they are silent it takes the safe
// choice and says so here:
//  - Calls: vhtIOConn::getDefault(NAME) for the grasp and the glove, vhtCyberGrasp(grasp, glove,
//    doConnect = false) then connect() (so a failed connect is this plug-in's to report),
//    setMode(GR_CONTROL_*), getMode(), setForce(double[5]) in 0..1 (it switches the unit to force
//    mode), update(), getLastUpdateTime(), disconnect().
//  - How the SDK reports an error is not stated: every call is made inside try/catch (an exception
//    is an error), a call returning bool false or a negative integer is an error, and the unit is
//    checked by what the spec does state: after each update its mode must still be
//    GR_CONTROL_FORCE (other clients may change it; so may the unit), and getLastUpdateTime() must
//    advance (its units are not stated: only a change is looked for) within stale_periods.
//  - The wrist: no public header declares a CyberForce force call, and the tracker's angles have
//    no stated convention or unit: a wrist profile is refused (not guessed).
//  - The SDK's calls may block (TCP to the Device Manager): they run on an I/O thread of this
//    plug-in at the profile's loop_rate_hz. The servo's calls only store the command and read the
//    state (atomics: no lock, no allocation, no SDK call), so they never block.
//
// plugin_config, items separated by spaces:
//   grasp=NAME             the grasp's registry entry (default RightGrasp)
//   glove=NAME             the glove's registry entry (required: the spec names none)
//   start_mode=idle|rewind the mode set after connect, before the first force (default idle)
//   stop_mode=idle|rewind  the mode set on close and on a fault (default idle)
//   watchdog_periods=N     1..1000 (default 10): no write from the daemon for N periods: zero
//   stale_periods=N        1..10000 (default 50): no new update time for N periods: a fault
//
// Tension N -> command: t / max_force_n of the profile, clamped to 0..1 (NaN: 0).
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>

#include "hapticd/force_control/force_device_abi.h"
#include "plugin_items.hpp"
#include "vht_sdk_includes.hpp"  // generated: the SDK's headers (HAPTICD_VHT_HEADERS)

namespace {

using Clock = std::chrono::steady_clock;  // CLOCK_MONOTONIC

using hapticd::force::plugins::put;

std::int64_t now_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

struct VhtConfig {
  std::string grasp = "RightGrasp";
  std::string glove;
  int start_mode = GR_CONTROL_IDLE;
  int stop_mode = GR_CONTROL_IDLE;
  std::uint32_t watchdog_periods = 10;
  std::uint32_t stale_periods = 50;
};

using hapticd::force::plugins::ConfigItem;
using hapticd::force::plugins::take_config_items;
using hapticd::force::plugins::whole_number;

int mode_of(const std::string& item, std::string_view value) {
  if (value == "idle") return GR_CONTROL_IDLE;
  if (value == "rewind") return GR_CONTROL_REWIND;
  throw std::runtime_error("plugin_config item '" + item + "': must be idle or rewind");
}

VhtConfig parse_config(const char* config, const hapticd_force_profile* p) {
  if (p == nullptr) throw std::runtime_error("no device profile");
  if (p->kind != HAPTICD_FORCE_FINGERS) {
    throw std::runtime_error(
        std::string("the vht plug-in serves a CyberGrasp (finger profile) only; ") +
        (p->file != nullptr ? p->file : "the profile") +
        " is a wrist one: no public SDK header declares a CyberForce force call and the "
        "tracker's angle convention is not stated (docs/FORCE_DEVICES.md)");
  }
  if (!(p->max_force_n > 0.0) || !std::isfinite(p->max_force_n) || !(p->loop_rate_hz >= 10.0) ||
      !(p->loop_rate_hz <= 10'000.0)) {
    throw std::runtime_error("the profile's max_force_n must be > 0 and loop_rate_hz 10..10000");
  }
  VhtConfig c;
  const auto name = [](std::string& out) {
    return [&out](const ConfigItem& i) {
      if (i.value.empty()) return false;
      out = i.value;
      return true;
    };
  };
  const auto mode = [](int& out) {
    return [&out](const ConfigItem& i) {
      out = mode_of(i.item, i.value);
      return true;
    };
  };
  take_config_items(config, "vht",
                    {{"grasp", "NAME", name(c.grasp)},
                     {"glove", "NAME", name(c.glove)},
                     {"start_mode", "idle|rewind", mode(c.start_mode)},
                     {"stop_mode", "idle|rewind", mode(c.stop_mode)},
                     {"watchdog_periods", "N", whole_number(c.watchdog_periods, 1, 1000)},
                     {"stale_periods", "N", whole_number(c.stale_periods, 1, 10000)}});
  if (c.glove.empty()) {
    throw std::runtime_error(
        "plugin_config has no glove=NAME (the glove's entry in the SDK's registry, which "
        "vhtCyberGrasp takes beside the grasp's)");
  }
  return c;
}

/// One SDK call: true when it neither threw nor returned a failure (bool false, an integer < 0).
/// `what` names the call in the reason when it failed.
template <class F>
bool sdk(F&& f, const char* what, std::string& why) {
  try {
    using R = decltype(f());
    if constexpr (std::is_void_v<R>) {
      f();
      return true;
    } else if constexpr (std::is_same_v<R, bool>) {
      if (f()) return true;
      why = std::string(what) + " returned false";
      return false;
    } else if constexpr (std::is_integral_v<R>) {
      const auto r = f();
      if (r >= 0) return true;
      why = std::string(what) + " returned error code " + std::to_string(r);
      return false;
    } else {
      (void)f();
      return true;
    }
  } catch (const std::exception& e) {
    why = std::string(what) + " threw: " + e.what();
  } catch (...) {
    why = std::string(what) + " threw an exception";
  }
  return false;
}

/// One opened CyberGrasp. The servo's calls touch only the atomics; the I/O thread makes every
/// SDK call after open and before close.
class Handle {
 public:
  Handle(VhtConfig cfg, const hapticd_force_profile& p)
      : cfg_(std::move(cfg)),
        max_force_n_(p.max_force_n),
        period_(std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / p.loop_rate_hz))) {}

  ~Handle() {
    stop_thread();
    if (grasp_) {
      std::string why;
      double zero[5] = {0, 0, 0, 0, 0};
      (void)sdk([&] { return grasp_->setForce(zero); }, "setForce", why);
      (void)sdk([&] { return grasp_->setMode(cfg_.stop_mode); }, "setMode", why);
      (void)sdk([&] { return grasp_->disconnect(); }, "disconnect", why);
      grasp_.reset();
    }
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  /// The control thread, at start: connect and bring the unit to force mode at zero.
  void open() {
    std::string why;
    vhtIOConn* grasp_conn = nullptr;
    vhtIOConn* glove_conn = nullptr;
    if (!sdk([&] { return grasp_conn = vhtIOConn::getDefault(cfg_.grasp.c_str()), 0; },
             "vhtIOConn::getDefault", why) ||
        grasp_conn == nullptr) {
      throw std::runtime_error("grasp=" + cfg_.grasp + ": no such entry in the SDK's registry" +
                               (why.empty() ? "" : " (" + why + ")"));
    }
    if (!sdk([&] { return glove_conn = vhtIOConn::getDefault(cfg_.glove.c_str()), 0; },
             "vhtIOConn::getDefault", why) ||
        glove_conn == nullptr) {
      throw std::runtime_error("glove=" + cfg_.glove + ": no such entry in the SDK's registry" +
                               (why.empty() ? "" : " (" + why + ")"));
    }
    try {
      grasp_ = std::make_unique<vhtCyberGrasp>(grasp_conn, glove_conn, false);
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("vhtCyberGrasp threw: ") + e.what());
    }
    if (!activate(why)) {
      std::string ignored;
      (void)sdk([&] { return grasp_->disconnect(); }, "disconnect", ignored);
      grasp_.reset();
      throw std::runtime_error("the CyberGrasp at " + cfg_.grasp + ": " + why);
    }
    health_.store(HAPTICD_FORCE_HEALTH_OK, std::memory_order_release);
    last_write_ns_.store(now_ns(), std::memory_order_relaxed);
    thread_ = std::thread([this] { run(); });
  }

  /// Opens (AbiTable): the config checked for the profile (parse_config), then open().
  static void check_config(const char* config, const char* /*config_dir*/,
                           const hapticd_force_profile* p) {
    (void)parse_config(config, p);
  }
  static std::unique_ptr<Handle> create(const char* config, const char* /*config_dir*/,
                                        const hapticd_force_profile* p) {
    auto h = std::make_unique<Handle>(parse_config(config, p), *p);
    h->open();
    return h;
  }

  // --- servo side: no SDK call, no lock, no allocation ---
  // A wrist profile is refused by check and open (parse_config), with the reason: these exist
  // so that the loader lets that reason through rather than refusing the NULL calls first.
  int read_wrist(hapticd_force_wrist_sample* /*out*/) noexcept { return HAPTICD_FORCE_ERROR; }
  int write_wrist(const double* /*force_n*/) noexcept { return HAPTICD_FORCE_ERROR; }
  int write_fingers(const double* tension_n) noexcept { return write(tension_n); }
  int write(const double tension_n[5]) noexcept {
    for (std::size_t i = 0; i < 5; ++i)
      command_[i].store(tension_n[i], std::memory_order_relaxed);
    last_write_ns_.store(now_ns(), std::memory_order_release);
    return status();
  }
  int health() const noexcept { return health_.load(std::memory_order_acquire); }
  int recover() noexcept {
    if (health() == HAPTICD_FORCE_HEALTH_OK) return HAPTICD_FORCE_OK;
    recover_wanted_.store(true, std::memory_order_release);
    return HAPTICD_FORCE_NOT_ACTIVE;
  }
  int status() const noexcept {
    switch (health()) {
      case HAPTICD_FORCE_HEALTH_OK:
        return HAPTICD_FORCE_OK;
      case HAPTICD_FORCE_HEALTH_CONNECTING:
        return HAPTICD_FORCE_NOT_ACTIVE;
      default:
        return HAPTICD_FORCE_ERROR;
    }
  }

  // --- control side ---
  /// At close (AbiTable deletes the handle after it): the destructor does it all (the I/O thread
  /// stopped, zero, stop_mode, disconnect).
  void close() noexcept {}
  void fault_reason(char* buf, std::size_t len) {
    std::lock_guard lk(reason_mu_);
    put(buf, len, health() == HAPTICD_FORCE_HEALTH_ERROR ? reason_ : std::string());
  }

 private:
  /// Connects and enters force mode at zero: connect, the start mode (REWIND or IDLE), one
  /// update, setForce(0): the mode must then read GR_CONTROL_FORCE.
  bool activate(std::string& why) {
    if (!sdk([&] { return grasp_->connect(); }, "connect", why)) return false;
    if (!sdk([&] { return grasp_->setMode(cfg_.start_mode); }, "setMode", why)) return false;
    if (!sdk([&] { return grasp_->update(); }, "update", why)) return false;
    double zero[5] = {0, 0, 0, 0, 0};
    if (!sdk([&] { return grasp_->setForce(zero); }, "setForce", why)) return false;
    int mode = -1;
    if (!sdk([&] { return mode = grasp_->getMode(), 0; }, "getMode", why)) return false;
    if (mode != GR_CONTROL_FORCE) {
      why = "setForce did not put the unit in force mode (getMode = " + std::to_string(mode) + ")";
      return false;
    }
    double t = 0.0;
    if (!sdk([&] { return t = static_cast<double>(grasp_->getLastUpdateTime()), 0; },
             "getLastUpdateTime", why)) {
      return false;
    }
    last_update_ = t;
    same_update_periods_ = 0;
    return true;
  }

  /// The I/O thread: one SDK exchange per period while OK; in error, a reconnection when the
  /// daemon's recover() asked for one.
  void run() {
    auto next = Clock::now() + period_;
    while (!stop_.load(std::memory_order_acquire)) {
      if (health() == HAPTICD_FORCE_HEALTH_OK) {
        tick();
      } else if (recover_wanted_.exchange(false, std::memory_order_acq_rel)) {
        reconnect();
      }
      std::this_thread::sleep_until(next);
      next += period_;
      const auto t = Clock::now();
      if (t > next + 10 * period_) next = t + period_;  // far behind (a blocked call): resync
    }
  }

  void tick() {
    std::string why;
    if (!sdk([&] { return grasp_->update(); }, "update", why)) return fault(why, true);
    double t = 0.0;
    if (!sdk([&] { return t = static_cast<double>(grasp_->getLastUpdateTime()), 0; },
             "getLastUpdateTime", why)) {
      return fault(why, true);
    }
    if (t != last_update_) {
      last_update_ = t;
      same_update_periods_ = 0;
    } else if (++same_update_periods_ >= cfg_.stale_periods) {
      return fault("the unit's update time has not advanced for " +
                       std::to_string(cfg_.stale_periods) +
                       " periods (stale_periods): connection to the Device Manager lost?",
                   true);
    }
    int mode = -1;
    if (!sdk([&] { return mode = grasp_->getMode(), 0; }, "getMode", why)) return fault(why, true);
    if (mode != GR_CONTROL_FORCE) {
      // Another client or the unit left force mode: setForce would take it back, so nothing is
      // written to the unit until the daemon recovers it.
      return fault("the unit left force mode (getMode = " + std::to_string(mode) +
                       ": another client, or the unit itself)",
                   false);
    }
    double f[5];
    const std::int64_t since_write = now_ns() - last_write_ns_.load(std::memory_order_acquire);
    const bool silent = since_write > static_cast<std::int64_t>(cfg_.watchdog_periods) *
                                          std::chrono::nanoseconds(period_).count();
    for (std::size_t i = 0; i < 5; ++i) {
      const double v = command_[i].load(std::memory_order_relaxed) / max_force_n_;
      f[i] = silent || !std::isfinite(v) ? 0.0 : std::clamp(v, 0.0, 1.0);
    }
    if (!sdk([&] { return grasp_->setForce(f); }, "setForce", why)) return fault(why, true);
  }

  /// Health to error with `why`; when `zero`, the unit is commanded zero and put in stop_mode
  /// (best effort: the link may be gone).
  void fault(const std::string& why, bool zero) {
    {
      std::lock_guard lk(reason_mu_);
      reason_ = why;
    }
    health_.store(HAPTICD_FORCE_HEALTH_ERROR, std::memory_order_release);
    for (auto& c : command_)
      c.store(0.0, std::memory_order_relaxed);
    if (!zero) return;
    std::string ignored;
    double z[5] = {0, 0, 0, 0, 0};
    (void)sdk([&] { return grasp_->setForce(z); }, "setForce", ignored);
    (void)sdk([&] { return grasp_->setMode(cfg_.stop_mode); }, "setMode", ignored);
  }

  void reconnect() {
    std::string why;
    (void)sdk([&] { return grasp_->disconnect(); }, "disconnect", why);
    why.clear();
    if (activate(why)) {
      for (auto& c : command_)
        c.store(0.0, std::memory_order_relaxed);
      last_write_ns_.store(now_ns(), std::memory_order_relaxed);
      health_.store(HAPTICD_FORCE_HEALTH_OK, std::memory_order_release);
      return;
    }
    std::lock_guard lk(reason_mu_);
    reason_ = "recovery failed: " + why;
  }

  void stop_thread() {
    stop_.store(true, std::memory_order_release);
    if (thread_.joinable()) thread_.join();
  }

  const VhtConfig cfg_;
  const double max_force_n_;
  const Clock::duration period_;
  std::unique_ptr<vhtCyberGrasp> grasp_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> recover_wanted_{false};
  std::atomic<int> health_{HAPTICD_FORCE_HEALTH_CONNECTING};
  std::array<std::atomic<double>, 5> command_{};
  std::atomic<std::int64_t> last_write_ns_{0};
  std::mutex reason_mu_;  ///< the I/O thread and fault_reason (control): never the servo
  std::string reason_;
  double last_update_ = 0.0;  ///< the I/O thread's
  std::uint32_t same_update_periods_ = 0;
};

// inject_fault is NULL: no test hook into a real unit.
constexpr hapticd_force_calls kTable = hapticd::force::plugins::AbiTable<Handle>::calls("vht");

}  // namespace

extern "C" __attribute__((visibility("default"))) const hapticd_force_calls* hapticd_force_plugin(
    std::uint32_t daemon_abi_version) {
  return daemon_abi_version == HAPTICD_FORCE_ABI_VERSION ? &kTable : nullptr;
}
