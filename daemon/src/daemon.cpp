#include "hapticd/daemon/daemon.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <future>
#include <stdexcept>

#include "daemon_impl.hpp"
#include "hapticd/common/unique_fd.hpp"
#include "log.hpp"

namespace hapticd::daemon {
namespace detail {

namespace {

/// One hand's stages from its modules (the hand's glove config for its calibration).
ServoStages stages_of(ModuleSet& m, const GloveConfig& glove, StateSink* sink) {
  ServoStages stages;
  stages.sink = sink;
  if (glove.transport != GloveTransport::kNone) {
    try {
      stages.sensor = build_sensor_stage(glove, m.glove_sensor_count);
      if (!stages.sensor) log_line(LogLevel::kWarning, "no calibration module: hand uncalibrated");
    } catch (const std::exception& e) {
      // No calibration yet (a new glove): run uncalibrated, no force, until one is loaded.
      log_line(LogLevel::kError, "calibration: %s: hand uncalibrated until a reload", e.what());
    }
  }
  stages.hand = std::move(m.hand);
  stages.touch = std::move(m.touch);
  stages.force = std::move(m.force);
  stages.wrist = m.wrist.get();
  stages.fingers = m.fingers.get();
  return stages;
}

}  // namespace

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
  start_dds_side();
  build_servo();
  start_servo_thread();
  start_publisher_and_acquisition();
}

void Daemon::start_dds_side() {
  if (cfg_.hands.empty()) {
    // The hand for RViz (rt/robot_description, TF) when there is a hand to pose.
    RobotModel robot;
    if (cfg_.glove.transport != GloveTransport::kNone)
      robot = robot_model(cfg_.hand, cfg_.glove.side);
    dds_ = std::make_unique<DdsBridge>(cfg_.dds, joint_names(), cfg_.realtime.publisher_priority,
                                       std::move(robot.links), std::move(robot.urdf));
  } else {
    // Two hands: each hand's topics keyed by its side, its joints named by it (rh_, lh_).
    // For RViz: one URDF of both hands, each hand's frames (rh_, lh_) on TF from its own samples.
    std::array<HandTopics, 2> topics;
    TwoHandRobot robot = two_hand_robot({&cfg_.hands[0].hand, &cfg_.hands[1].hand},
                                        {cfg_.hands[0].side, cfg_.hands[1].side},
                                        dds::PublisherConfig{}.world_frame);
    for (std::size_t i = 0; i < topics.size(); ++i) {
      topics[i].side = cfg_.hands[i].side;
      topics[i].joint_names = joint_names(cfg_.hands[i].side);
      topics[i].links = std::move(robot.links[i]);
    }
    dds_ = std::make_unique<DdsBridge>(cfg_.dds, std::move(topics),
                                       cfg_.realtime.publisher_priority, std::move(robot.urdf));
    other_ = std::make_unique<OtherHand>();
    log_line(LogLevel::kInfo, "two hands: %s and %s in one servo loop (force.fault_zeroes = %s)",
             std::string(hand::side_name(cfg_.hands[0].side)).c_str(),
             std::string(hand::side_name(cfg_.hands[1].side)).c_str(),
             std::string(to_string(cfg_.force.fault_zeroes)).c_str());
  }
  if (cfg_.record.enabled) {
    // Its readers before anything is published: the bag holds the session from its first sample.
    recorder_ = std::make_unique<SelfRecorder>(cfg_.record, dds_->participant());
    recorder_->start();
  }
  publish_scene(describe_scene(modules_.touch ? modules_.touch->scene() : nullptr,
                               scene_in_force_.empty()
                                   ? std::string()
                                   : std::filesystem::absolute(scene_in_force_).string()));
}

void Daemon::build_servo() {
  ServoStages stages = stages_of(modules_, cfg_.glove, dds_.get());
  calibrated_ = stages.sensor != nullptr;
  const auto period_ns = static_cast<std::uint64_t>(std::llround(1e9 / cfg_.loop.rate_hz));
  if (!other_) {
    servo_ = std::make_unique<Servo>(std::move(stages), glove_buffer_,
                                     params_from(cfg_, modules_.fault_ramp_s), period_ns);
  } else {
    // Both hands in the one loop, each its own glove buffer; the tick's hard stop is the
    // shorter of the two force stages' fault ramps (the same settings file for both as shipped).
    std::array<ServoHand, 2> hands;
    hands[0].stages = std::move(stages);
    hands[0].glove = &glove_buffer_;
    hands[1].stages = stages_of(*modules_.other, cfg_.hands[1].glove, dds_->second_hand());
    hands[1].glove = &other_->glove_buffer;
    const double ramp_s = std::min(modules_.fault_ramp_s, modules_.other->fault_ramp_s);
    servo_ = std::make_unique<Servo>(std::move(hands), cfg_.force.fault_zeroes,
                                     params_from(cfg_, ramp_s), period_ns);
  }
  if (cfg_.force.enable_on_start) servo_->request_forces(true);
}

void Daemon::start_servo_thread() {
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
}

void Daemon::enforce_or_warn(const std::string& refused, const std::string& what) const {
  if (refused.empty()) return;
  if (cfg_.realtime.policy == RtPolicy::kEnforce) {
    throw std::runtime_error(what + refused + " (realtime.policy = enforce)");
  }
  log_line(LogLevel::kWarning, "%s%s (policy ignore)", what.c_str(), refused.c_str());
}

void Daemon::start_publisher_and_acquisition() {
  if (dds_) {
    // Below the servo and acquisition threads, above everything else: under load a publisher at
    // normal priority lets the ring fill and hand states go out late (docs/BENCHMARKS.md, DDS).
    enforce_or_warn(dds_->start(), "");
    commands_ = std::make_unique<dds::CommandServer>(dds_->participant(), *this);
  }
  if (modules_.glove) {
    acquisition_ = std::make_unique<Acquisition>(
        std::move(modules_.glove), glove_buffer_,
        static_cast<std::int64_t>(cfg_.glove.read_timeout_ms) * 1'000'000, dds_.get());
    enforce_or_warn(acquisition_->start(cfg_.realtime.acquisition_priority),
                    "acquisition thread: ");
  }
  if (other_ && modules_.other->glove) {
    other_->acquisition = std::make_unique<Acquisition>(
        std::move(modules_.other->glove), other_->glove_buffer,
        static_cast<std::int64_t>(cfg_.hands[1].glove.read_timeout_ms) * 1'000'000,
        dds_->second_hand());
    enforce_or_warn(other_->acquisition->start(cfg_.realtime.acquisition_priority),
                    "acquisition thread (second hand): ");
  }
}

void Daemon::stop_threads() {
  // Forces to zero first, then stop the loop, then close the devices.
  if (servo_) servo_->request_forces(false);
  stop_servo_.store(true, std::memory_order_release);
  if (servo_thread_.joinable()) servo_thread_.join();
  if (servo_) servo_->zero_outputs();
  if (acquisition_) acquisition_->stop();
  if (other_ && other_->acquisition) other_->acquisition->stop();
  commands_.reset();
  if (dds_) {
    if (servo_) publish_faults();  // the episodes the loop timed before it stopped
    publish_status("stopping");
    dds_->stop();
  }
  // After the publisher: the recorder takes what it wrote last, then closes its bag.
  if (recorder_) recorder_->stop();
  if (modules_.wrist) modules_.wrist->close();
  if (modules_.fingers) modules_.fingers->close();
  if (modules_.other) {
    if (modules_.other->wrist) modules_.other->wrist->close();
    if (modules_.other->fingers) modules_.other->fingers->close();
  }
  if (servo_) {
    servo_->log().drain();
    servo_->collect_retired();
  }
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
    publish_faults();
    (void)servo_->status(status_);
    bool other_changed = false;
    if (other_) {
      (void)servo_->status(other_->status, 1);
      other_changed = other_->status.stale != other_->published.stale ||
                      other_->status.calibrated != other_->published.calibrated;
    }
    if (!status_published_ || status_.stale != published_.stale ||
        status_.calibrated != published_.calibrated ||
        status_.forces_enabled != published_.forces_enabled || other_changed ||
        cfg_.glove.calibration_file != published_calibration_file_) {
      // Two hands: stale while either hand is (docs/DDS.md, "Two hands").
      const bool stale = status_.stale || (other_ && other_->status.stale);
      publish_status(stale ? "stale" : "running");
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
  const common::UniqueFd signal_fd(signalfd(-1, &set, SFD_CLOEXEC));
  if (!signal_fd) throw std::runtime_error(std::string("signalfd: ") + std::strerror(errno));
  const int sfd = signal_fd.get();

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

}  // namespace detail

int run(const RunOptions& options) {
  try {
    detail::Daemon d(options);
    return d.run();
  } catch (const std::exception& e) {
    log_line(LogLevel::kError, "%s", e.what());
    return 1;
  }
}

}  // namespace hapticd::daemon
