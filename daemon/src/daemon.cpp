#include "hapticd/daemon/daemon.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <future>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>

#include "acquisition.hpp"
#include "dds_bridge.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "log.hpp"
#include "modules.hpp"
#include "notify.hpp"
#include "rt.hpp"
#include "servo.hpp"

namespace hapticd::daemon {
namespace {

ServoParams params_from(const DaemonConfig& cfg, double fault_ramp_s) {
  ServoParams p;
  p.stale_timeout_ns = std::uint64_t{cfg.loop.stale_timeout_ms} * 1'000'000;
  p.fault_ramp_s = fault_ramp_s;
  return p;
}

/// Writes `text` to `path` atomically: temp file, fsync, rename, fsync of the folder.
void write_file_atomically(const std::string& path, const std::string& text) {
  const std::filesystem::path p(path);
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(tmp + ": " + std::strerror(errno));
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) &&
                  ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  }
  const auto dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
}

/// Settings that only change on a restart: a reload that changes them says so.
std::vector<std::string> restart_only_changes(const DaemonConfig& a, const DaemonConfig& b) {
  std::vector<std::string> out;
  if (a.loop.rate_hz != b.loop.rate_hz) out.emplace_back("loop.rate_hz");
  if (a.realtime.policy != b.realtime.policy ||
      a.realtime.servo_priority != b.realtime.servo_priority ||
      a.realtime.acquisition_priority != b.realtime.acquisition_priority ||
      a.realtime.publisher_priority != b.realtime.publisher_priority ||
      a.realtime.servo_cpus != b.realtime.servo_cpus ||
      a.realtime.lock_memory != b.realtime.lock_memory) {
    out.emplace_back("[realtime]");
  }
  if (a.glove.transport != b.glove.transport || a.glove.device != b.glove.device ||
      a.glove.profile != b.glove.profile || a.glove.host != b.glove.host ||
      a.glove.port != b.glove.port) {
    out.emplace_back("glove connection");
  }
  if (a.wrist.kind != b.wrist.kind || a.wrist.profile != b.wrist.profile ||
      a.wrist.device != b.wrist.device || a.wrist.sim_motion != b.wrist.sim_motion) {
    out.emplace_back("[wrist]");
  }
  if (a.fingers.kind != b.fingers.kind || a.fingers.profile != b.fingers.profile ||
      a.fingers.device != b.fingers.device) {
    out.emplace_back("[fingers]");
  }
  if (a.hand.constraints_file != b.hand.constraints_file || a.hand.length_m != b.hand.length_m ||
      a.hand.breadth_m != b.hand.breadth_m || a.hand.project != b.hand.project) {
    out.emplace_back("[hand]");
  }
  if (a.touch.scene != b.touch.scene) out.emplace_back("touch.scene");
  if (a.dds.domain_id != b.dds.domain_id || a.dds.config_file != b.dds.config_file ||
      a.dds.ros2_mirrors != b.dds.ros2_mirrors) {
    out.emplace_back("[dds]");
  }
  return out;
}

const char* health_name(DeviceHealth h) {
  switch (h) {
    case DeviceHealth::kAbsent:
      return "absent";
    case DeviceHealth::kConnecting:
      return "connecting";
    case DeviceHealth::kOk:
      return "ok";
    case DeviceHealth::kError:
      return "error";
  }
  return "?";
}

class Daemon final : public dds::CommandHandler {
 public:
  explicit Daemon(RunOptions opts)
      : opts_(std::move(opts)), cfg_(load_config(opts_.config_path, opts_.overrides)) {
    set_log_level(cfg_.log.level);
  }

  int run();

 private:
  void start_threads();
  void control_loop(int sfd);
  void feed_watchdog(std::uint64_t now);
  /// While the control thread waits on a long job (a mesh import): watchdog and servo log; false
  /// once SIGTERM or SIGINT is pending, so that the job is abandoned and the daemon stops in time.
  bool keep_alive() noexcept;
  void reload();
  void apply_calibration(const GloveConfig& glove);
  // dds::CommandHandler (called on the control thread by CommandServer::poll).
  dds::CommandResult status() override;
  dds::CommandResult reload_calibration() override;
  dds::CommandResult set_calibration_file(const std::string& path) override;
  dds::CommandResult set_calibration(const std::string& text) override;
  dds::CommandResult load_scene(const std::string& path) override;
  dds::CommandResult set_forces_enabled(bool enabled) override;
  dds::CommandResult sim_fault(const std::string& device, std::uint32_t ms) override;
  void diagnostics(std::uint64_t now_ns);
  void stop_threads();
  void publish_status(const char* state);

  RunOptions opts_;
  DaemonConfig cfg_;
  std::string scene_in_force_;  ///< touch.scene at start, then what load_scene loaded
  Notifier notifier_;
  TripleBuffer<GloveInput> glove_buffer_;
  ModuleSet modules_;
  std::unique_ptr<DdsBridge> dds_;
  std::unique_ptr<dds::CommandServer> commands_;
  std::unique_ptr<Servo> servo_;
  std::unique_ptr<Acquisition> acquisition_;
  std::thread servo_thread_;
  std::atomic<bool> stop_servo_{false};
  RtGrant grant_;
  bool calibrated_ = false;
  // Diagnostics window.
  std::uint64_t window_start_ns_ = 0;
  std::uint64_t window_ticks_ = 0;
  std::uint64_t window_overruns_ = 0;
  std::uint64_t start_ns_ = monotonic_ns();
  ServoStatus published_{};
  std::string published_calibration_file_;
  GloveIdentity glove_id_;   ///< as last read from the acquisition's source (control thread)
  std::string glove_error_;  ///< the glove's last failure as last logged (control thread)
  bool status_published_ = false;
  std::uint64_t watchdog_ticks_ = 0;
  ServoStatus status_{};
};

void Daemon::start_threads() {
  modules_ = build_modules(cfg_);
  scene_in_force_ = cfg_.touch.scene;
  for (const auto& m : modules_.missing) {
    log_line(LogLevel::kWarning,
             "%s configured but not available in this build: running without it", m.c_str());
  }
  if (modules_.glove && !modules_.wrist && !modules_.fingers) {
    log_line(LogLevel::kNotice,
             "glove only: no force device configured (wrist.kind = none, fingers.kind = none): "
             "hand state, no forces");
  }
  dds_ = std::make_unique<DdsBridge>(cfg_.dds, joint_names(), cfg_.realtime.publisher_priority);
  ServoStages stages;
  stages.sink = dds_.get();
  if (cfg_.glove.transport != GloveTransport::kNone) {
    try {
      stages.sensor = build_sensor_stage(cfg_.glove, modules_.glove_sensor_count);
      calibrated_ = stages.sensor != nullptr;
      if (!calibrated_) log_line(LogLevel::kWarning, "no calibration module: hand uncalibrated");
    } catch (const std::exception& e) {
      // No calibration yet (a new glove): run uncalibrated, no force, until one is loaded.
      log_line(LogLevel::kError, "calibration: %s: hand uncalibrated until a reload", e.what());
    }
  }
  stages.hand = std::move(modules_.hand);
  stages.touch = std::move(modules_.touch);
  stages.force = std::move(modules_.force);
  stages.wrist = modules_.wrist.get();
  stages.fingers = modules_.fingers.get();
  const auto period_ns = static_cast<std::uint64_t>(std::llround(1e9 / cfg_.loop.rate_hz));
  servo_ = std::make_unique<Servo>(std::move(stages), glove_buffer_,
                                   params_from(cfg_, modules_.fault_ramp_s), period_ns);
  if (cfg_.force.enable_on_start) servo_->request_forces(true);

  // The servo thread applies its own real-time set-up, then reports back before looping.
  std::promise<RtGrant> granted;
  auto granted_future = granted.get_future();
  servo_thread_ = std::thread([this, &granted] {
    try {
      granted.set_value(apply_servo_realtime(cfg_.realtime));
    } catch (...) {
      granted.set_exception(std::current_exception());
      return;
    }
    servo_->run(stop_servo_);
  });
  pthread_setname_np(servo_thread_.native_handle(), "hapticd-servo");
  try {
    grant_ = granted_future.get();
  } catch (...) {
    servo_thread_.join();
    throw;
  }
  for (const auto& r : grant_.refused) {
    log_line(LogLevel::kWarning, "real-time request refused (policy ignore): %s", r.c_str());
  }
  log_line(LogLevel::kInfo, "servo thread at %.0f Hz: %s", cfg_.loop.rate_hz,
           grant_.describe().c_str());

  if (dds_) {
    // Below the servo and acquisition threads, above everything else: under load a publisher at
    // normal priority lets the ring fill and hand states go out late (docs/BENCHMARKS.md, DDS).
    const auto refused = dds_->start();
    if (!refused.empty()) {
      if (cfg_.realtime.policy == RtPolicy::kEnforce) {
        throw std::runtime_error(refused + " (realtime.policy = enforce)");
      }
      log_line(LogLevel::kWarning, "%s (policy ignore)", refused.c_str());
    }
    commands_ = std::make_unique<dds::CommandServer>(dds_->participant(), *this);
  }
  if (modules_.glove) {
    acquisition_ = std::make_unique<Acquisition>(
        std::move(modules_.glove), glove_buffer_,
        static_cast<std::int64_t>(cfg_.glove.read_timeout_ms) * 1'000'000, dds_.get());
    const auto refused = acquisition_->start(cfg_.realtime.acquisition_priority);
    if (!refused.empty()) {
      if (cfg_.realtime.policy == RtPolicy::kEnforce) {
        throw std::runtime_error("acquisition thread: " + refused + " (realtime.policy = enforce)");
      }
      log_line(LogLevel::kWarning, "acquisition thread: %s (policy ignore)", refused.c_str());
    }
  }
}

void Daemon::stop_threads() {
  // Forces to zero first, then stop the loop, then close the devices.
  if (servo_) servo_->request_forces(false);
  stop_servo_.store(true, std::memory_order_release);
  if (servo_thread_.joinable()) servo_thread_.join();
  if (servo_) servo_->zero_outputs();
  if (acquisition_) acquisition_->stop();
  commands_.reset();
  if (dds_) {
    publish_status("stopping");
    dds_->stop();
  }
  if (modules_.wrist) modules_.wrist->close();
  if (modules_.fingers) modules_.fingers->close();
  if (servo_) {
    servo_->log().drain();
    servo_->collect_retired();
  }
}

void Daemon::apply_calibration(const GloveConfig& glove) {
  std::unique_ptr<SensorStage> stage = build_sensor_stage(glove, modules_.glove_sensor_count);
  // The servo thread takes it between two ticks; wait (bounded) for a previous swap.
  for (int i = 0; i < 100 && !servo_->offer_sensor_stage(stage); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (stage) throw std::runtime_error("the servo thread did not take the new calibration");
  calibrated_ = true;
  log_line(LogLevel::kNotice, "calibration %s handed to the servo thread",
           glove.calibration_file.c_str());
}

dds::CommandResult Daemon::status() {
  const auto& st = servo_->stats();
  // Read afresh (a connect may be newer than the last status published); glove_id_, which
  // decides when hapticd/status is republished, is the diagnostics' to update.
  const GloveIdentity id = acquisition_ ? acquisition_->identity() : GloveIdentity{};
  nlohmann::ordered_json reply;
  reply["state"] = status_.stale ? "stale" : "running";
  reply["stale"] = status_.stale;
  reply["calibrated"] = status_.calibrated;
  reply["calibration_file"] = cfg_.glove.calibration_file;
  reply["forces_enabled"] = status_.forces_enabled;
  reply["force_fault"] = status_.force_fault;
  reply["glove"] = health_name(status_.glove);
  reply["glove_hand"] = id.hand;
  reply["glove_info"] = id.info;
  reply["glove_version"] = id.version;
  reply["glove_records"] = status_.glove_records;
  reply["ticks"] = st.ticks.load();
  reply["overruns"] = st.overruns.load();
  reply["wakeup_p99_us"] = std::round(st.wakeup_latency.quantile_ns(0.99) * 1e-2) / 10.0;
  reply["rt"] = grant_.describe();
  // A glove's info string is raw bytes: invalid UTF-8 is replaced, never a throw.
  return dds::CommandResult::success(
      reply.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

dds::CommandResult Daemon::reload_calibration() {
  if (cfg_.glove.transport == GloveTransport::kNone) {
    return dds::CommandResult::failure("no glove configured");
  }
  try {
    apply_calibration(cfg_.glove);
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "reload_calibration refused, the calibration in force stays: %s",
             e.what());
    return dds::CommandResult::failure(std::string("calibration in force stays: ") + e.what());
  }
  return dds::CommandResult::success("calibration reloaded: " + cfg_.glove.calibration_file);
}

dds::CommandResult Daemon::set_calibration_file(const std::string& path) {
  if (cfg_.glove.transport == GloveTransport::kNone) {
    return dds::CommandResult::failure("no glove configured");
  }
  GloveConfig g = cfg_.glove;
  g.calibration_file = std::filesystem::absolute(path).lexically_normal().string();
  try {
    apply_calibration(g);
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "set_calibration_file refused, the calibration in force stays: %s",
             e.what());
    return dds::CommandResult::failure(std::string("calibration in force stays: ") + e.what());
  }
  cfg_.glove.calibration_file = g.calibration_file;
  return dds::CommandResult::success("calibration in force: " + g.calibration_file);
}

dds::CommandResult Daemon::set_calibration(const std::string& text) {
  if (cfg_.glove.transport == GloveTransport::kNone) {
    return dds::CommandResult::failure("no glove configured");
  }
  GloveConfig g = cfg_.glove;
  try {
    // All of it checked before anything is written: a refused calibration changes nothing.
    const calib::Calibration cal = calib::parse_calibration(text, "set_calibration");
    // The user's name becomes a file name: letters, digits, '_', '.', '-', not a leading '.'.
    const std::string& user = cal.meta.user;
    const bool plain = std::all_of(user.begin(), user.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.' || c == '-';
    });
    if (user.empty() || user.size() > 64 || user.front() == '.' || !plain) {
      throw std::runtime_error("set_calibration: key 'calibration.user' = '" + user +
                               "': 1..64 of A-Z a-z 0-9 _ . - (not starting with '.')");
    }
    if (modules_.glove_sensor_count != 0 && cal.sensor_count != modules_.glove_sensor_count) {
      throw std::runtime_error("set_calibration: a calibration for " +
                               std::to_string(cal.sensor_count) + " sensors, the glove has " +
                               std::to_string(modules_.glove_sensor_count));
    }
    g.calibration_file =
        (std::filesystem::path(cfg_.glove.calibration_dir) / (user + "-" + cal.meta.hand + ".ini"))
            .string();
    std::filesystem::create_directories(cfg_.glove.calibration_dir);
    calib::write_file_atomically(g.calibration_file, text);
    apply_calibration(g);
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "set_calibration refused, the calibration in force stays: %s",
             e.what());
    return dds::CommandResult::failure(std::string("calibration in force stays: ") + e.what());
  }
  cfg_.glove.calibration_file = g.calibration_file;
  return dds::CommandResult::success("calibration in force: " + g.calibration_file);
}

dds::CommandResult Daemon::load_scene(const std::string& path) {
  const std::string file = std::filesystem::absolute(path).lexically_normal().string();
  std::unique_ptr<TouchStage> stage;
  try {
    // Loads the meshes and builds the touch world here, on the control thread.
    // The import may take up to touch.mesh_import_timeout_s per mesh: meanwhile keep feeding the
    // systemd watchdog (WatchdogSec is far shorter) while the servo loop ticks, drain its log, and
    // give up at SIGTERM (systemd's stop timeout, and the user, would not wait for the import).
    stage = build_touch_stage(file, cfg_.touch, [this] { return keep_alive(); });
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "load_scene refused, the scene in force stays: %s", e.what());
    return dds::CommandResult::failure(std::string("scene in force stays (") +
                                       (scene_in_force_.empty() ? "none" : scene_in_force_) +
                                       "): " + e.what());
  }
  // The servo thread takes it between two ticks; wait (bounded) for a previous swap.
  for (int i = 0; i < 100 && !servo_->offer_touch_stage(stage); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (stage) {
    return dds::CommandResult::failure("scene in force stays: the servo thread did not take " +
                                       file + " (a previous swap is pending)");
  }
  for (int i = 0; i < 500 && !servo_->touch_swap_done(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  servo_->collect_retired();  // the old world, freed here once the servo thread let go of it
  scene_in_force_ = file;     // touch.scene in the file stays what a restart loads
  log_line(LogLevel::kNotice, "scene %s handed to the servo thread", file.c_str());
  publish_status(status_.stale ? "stale" : "running");
  return dds::CommandResult::success("scene in force: " + file +
                                     (status_.forces_enabled ? " (forces re-arming)" : ""));
}

dds::CommandResult Daemon::set_forces_enabled(bool enabled) {
  servo_->request_forces(enabled);
  log_line(LogLevel::kNotice, "forces %s by command", enabled ? "enabled" : "disabled");
  return dds::CommandResult::success(
      enabled ? "forces enabling (ramp in once springs are near zero)" : "forces ramping to zero");
}

dds::CommandResult Daemon::sim_fault(const std::string& device, std::uint32_t ms) {
  const auto& inject = device == "wrist" ? modules_.wrist_sim_fault : modules_.fingers_sim_fault;
  if (!inject) {
    return dds::CommandResult::failure("sim_fault " + device + ": the " + device +
                                       " device is not simulated");
  }
  inject(std::uint64_t{ms} * 1'000'000);
  log_line(LogLevel::kWarning, "sim_fault: simulated %s device fault for %u ms", device.c_str(),
           ms);
  return dds::CommandResult::success("simulated " + device + " device fault for " +
                                     std::to_string(ms) + " ms");
}

void Daemon::reload() {
  notifier_.reloading();
  log_line(LogLevel::kNotice, "SIGHUP: reloading %s", opts_.config_path.c_str());
  DaemonConfig next;
  try {
    next = load_config(opts_.config_path, opts_.overrides);
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "reload refused, the configuration in force stays: %s", e.what());
    notifier_.status("running (reload failed)");
    return;
  }
  for (const auto& k : restart_only_changes(cfg_, next)) {
    log_line(LogLevel::kWarning, "reload: %s changed: takes effect on restart", k.c_str());
  }
  if (next.glove.transport != GloveTransport::kNone) {
    try {
      apply_calibration(next.glove);
    } catch (const std::exception& e) {
      log_line(LogLevel::kError, "reload refused, the calibration in force stays: %s", e.what());
      notifier_.status("running (reload failed)");
      return;
    }
  }
  servo_->set_params(params_from(next, modules_.fault_ramp_s));
  set_log_level(next.log.level);
  // Restart-only settings keep their running values.
  auto keep = cfg_;
  cfg_ = next;
  cfg_.loop.rate_hz = keep.loop.rate_hz;
  cfg_.realtime = keep.realtime;
  cfg_.wrist = keep.wrist;
  cfg_.fingers = keep.fingers;
  cfg_.hand = keep.hand;
  cfg_.touch = keep.touch;
  cfg_.dds = keep.dds;
  cfg_.glove.transport = keep.glove.transport;
  cfg_.glove.device = keep.glove.device;
  cfg_.glove.profile = keep.glove.profile;
  cfg_.glove.host = keep.glove.host;
  cfg_.glove.port = keep.glove.port;
  log_line(LogLevel::kNotice, "reload done (calibration %s)", cfg_.glove.calibration_file.c_str());
  notifier_.status("running");
}

void Daemon::publish_status(const char* state) {
  if (!dds_) return;
  dds::DaemonStatus ds;
  ds.state = state;
  ds.version = HAPTICD_VERSION;  // the CMake project's version
  ds.calibrated = status_.calibrated;
  ds.calibration_file = cfg_.glove.calibration_file;
  ds.scene_file = scene_in_force_;
  ds.forces_enabled = status_.forces_enabled;
  ds.stale = status_.stale;
  ds.glove_sensor_count = modules_.glove_sensor_count;
  ds.uptime_ns = monotonic_ns() - start_ns_;
  ds.glove_hand = glove_id_.hand;
  ds.glove_info = glove_id_.info;
  ds.glove_version = glove_id_.version;
  if (!dds_->publish_status(ds)) log_line(LogLevel::kWarning, "status: DDS write failed");
  published_ = status_;
  published_calibration_file_ = cfg_.glove.calibration_file;
  status_published_ = true;
}

void Daemon::diagnostics(std::uint64_t now_ns) {
  // The glove's identity changes only at a connect: looked at once a period, republished on change.
  if (acquisition_) {
    GloveIdentity id = acquisition_->identity();
    if (id != glove_id_) {
      glove_id_ = std::move(id);
      publish_status(status_.stale ? "stale" : "running");
    }
    // Why the glove fails (a wrong glove's identity, a missing tty...), once per new reason.
    std::string why = acquisition_->glove_error();
    if (why != glove_error_) {
      if (!why.empty()) log_line(LogLevel::kWarning, "glove: %s", why.c_str());
      glove_error_ = std::move(why);
    }
  }
  const auto& st = servo_->stats();
  const std::uint64_t ticks = st.ticks.load(std::memory_order_relaxed);
  const double window_s = static_cast<double>(now_ns - window_start_ns_) * 1e-9;
  const double rate = window_s > 0 ? static_cast<double>(ticks - window_ticks_) / window_s : 0.0;
  const std::uint64_t overruns = st.overruns.load(std::memory_order_relaxed);
  if (dds_) {
    dds_->publish(make_diagnostics(st, grant_, cfg_.realtime.policy == RtPolicy::kEnforce,
                                   now_ns - window_start_ns_, ticks - window_ticks_,
                                   overruns - window_overruns_));
  }
  window_start_ns_ = now_ns;
  window_ticks_ = ticks;
  window_overruns_ = overruns;
  double max_tension = 0.0;
  for (double t : status_.finger_tension_n)
    max_tension = std::max(max_tension, t);
  const auto& w = status_.wrist_force_n;
  const double wrist_n = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  char line[512];
  std::snprintf(line, sizeof line,
                "rate_hz=%.1f ticks=%llu overruns=%llu skipped=%llu wakeup_p50_us=%.1f "
                "wakeup_p99_us=%.1f compute_p50_us=%.1f stale=%d calibrated=%d glove=%s "
                "glove_records=%llu forces=%d force_fault=%s wrist_force_n=%.2f max_finger_n=%.2f "
                "contacts=%u "
                "rt=\"%s\"",
                rate, static_cast<unsigned long long>(ticks),
                static_cast<unsigned long long>(st.overruns.load()),
                static_cast<unsigned long long>(st.skipped_periods.load()),
                st.wakeup_latency.quantile_ns(0.5) * 1e-3,
                st.wakeup_latency.quantile_ns(0.99) * 1e-3, st.compute.quantile_ns(0.5) * 1e-3,
                status_.stale ? 1 : 0, status_.calibrated ? 1 : 0, health_name(status_.glove),
                static_cast<unsigned long long>(status_.glove_records),
                status_.forces_enabled ? 1 : 0, status_.force_fault, wrist_n, max_tension,
                status_.contacts, grant_.describe().c_str());
  log_line(LogLevel::kDebug, "%s", line);
  if (!opts_.status_file.empty()) {
    try {
      write_file_atomically(opts_.status_file, std::string(line) + "\n");
    } catch (const std::exception& e) {
      log_line(LogLevel::kWarning, "status file: %s", e.what());
    }
  }
}

void Daemon::feed_watchdog(std::uint64_t now) {
  // The watchdog is fed only while the servo loop is ticking.
  const std::uint64_t ticks = servo_->stats().ticks.load(std::memory_order_relaxed);
  notifier_.watchdog(now, ticks != watchdog_ticks_);
  if (ticks != watchdog_ticks_) watchdog_ticks_ = ticks;
}

bool Daemon::keep_alive() noexcept {
  servo_->log().drain();
  feed_watchdog(monotonic_ns());
  // Blocked in every thread, a stop signal stays pending until control_loop reads its signalfd.
  sigset_t pending;
  sigemptyset(&pending);
  if (::sigpending(&pending) != 0) return true;
  return sigismember(&pending, SIGTERM) != 1 && sigismember(&pending, SIGINT) != 1;
}

void Daemon::control_loop(int sfd) {
  const std::uint64_t diag_ns = std::uint64_t{cfg_.loop.diagnostics_period_ms} * 1'000'000;
  std::uint64_t next_diag = monotonic_ns();
  window_start_ns_ = next_diag;
  for (;;) {
    pollfd pfd{sfd, POLLIN, 0};
    // With DDS the command server waits for requests; the signalfd is then only polled.
    if (commands_) (void)commands_->poll(std::chrono::milliseconds(10));
    const int pr = ::poll(&pfd, 1, commands_ ? 0 : 20);
    servo_->log().drain();
    servo_->collect_retired();
    (void)servo_->status(status_);
    if (!status_published_ || status_.stale != published_.stale ||
        status_.calibrated != published_.calibrated ||
        status_.forces_enabled != published_.forces_enabled ||
        cfg_.glove.calibration_file != published_calibration_file_) {
      publish_status(status_.stale ? "stale" : "running");
    }
    const std::uint64_t now = monotonic_ns();
    feed_watchdog(now);
    if (now >= next_diag) {
      diagnostics(now);
      next_diag = now + diag_ns;
    }
    if (pr > 0 && (pfd.revents & POLLIN) != 0) {
      signalfd_siginfo si{};
      if (::read(sfd, &si, sizeof si) != sizeof si) continue;
      if (si.ssi_signo == SIGHUP) {
        reload();
      } else if (si.ssi_signo == SIGTERM || si.ssi_signo == SIGINT) {
        log_line(LogLevel::kNotice, "%s: stopping", si.ssi_signo == SIGTERM ? "SIGTERM" : "SIGINT");
        return;
      }
    }
  }
}

int Daemon::run() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  // Blocked before any thread starts, so every thread inherits the mask; only signalfd sees them.
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  const int sfd = signalfd(-1, &set, SFD_CLOEXEC);
  if (sfd < 0) throw std::runtime_error(std::string("signalfd: ") + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{sfd};

  log_line(LogLevel::kInfo, "starting with %s", cfg_.source.c_str());
  try {
    start_threads();
  } catch (...) {
    stop_threads();
    throw;
  }
  notifier_.ready("running");
  control_loop(sfd);
  notifier_.stopping();
  stop_threads();
  log_line(LogLevel::kInfo, "stopped cleanly after %llu ticks",
           static_cast<unsigned long long>(servo_->stats().ticks.load()));
  return 0;
}

}  // namespace

int run(const RunOptions& options) {
  try {
    Daemon d(options);
    return d.run();
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "%s", e.what());
    return 1;
  }
}

}  // namespace hapticd::daemon
