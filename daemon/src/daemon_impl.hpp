// The daemon's process (internal to hapticd_daemon): one Daemon object owns the threads, the
// modules and the DDS side. Its pieces: daemon.cpp starts and stops the threads and runs the
// control loop; commands.cpp answers the DDS commands; reload.cpp the SIGHUP reload (with its
// table of restart-only settings); diagnostics.cpp hapticd/status, the loop diagnostics and the
// status file; watchdog.cpp systemd's watchdog.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "acquisition.hpp"
#include "dds_bridge.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/daemon/daemon.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "log.hpp"
#include "modules.hpp"
#include "notify.hpp"
#include "recording.hpp"
#include "restart_only.hpp"
#include "rt.hpp"
#include "scene_view.hpp"
#include "servo.hpp"

namespace hapticd::daemon::detail {

inline ServoParams params_from(const DaemonConfig& cfg, double fault_ramp_s) {
  ServoParams p;
  p.stale_timeout_ns = std::uint64_t{cfg.loop.stale_timeout_ms} * 1'000'000;
  p.fault_ramp_s = fault_ramp_s;
  return p;
}

/// A two-hand configuration with its first hand ([hand.right]) also in glove, hand, wrist and
/// fingers, which the control thread's one-hand paths (status, calibration, diagnostics) read;
/// a one-hand configuration as it is.
inline DaemonConfig with_first_hand(DaemonConfig cfg) {
  if (cfg.hands.empty()) return cfg;
  const auto& u = cfg.hands[0];
  cfg.glove = u.glove;
  cfg.hand = u.hand;
  cfg.wrist = u.wrist;
  cfg.fingers = u.fingers;
  return cfg;
}

/// "absent", "connecting", "ok", "error".
const char* health_name(DeviceHealth h);

class Daemon final : public dds::CommandHandler {
 public:
  explicit Daemon(RunOptions opts)
      : opts_(std::move(opts)),
        cfg_(with_first_hand(load_config(opts_.config_path, opts_.overrides))) {
    set_log_level(cfg_.log.level);
  }

  int run();

 private:
  /// Builds the modules and starts every thread, in order: the DDS side, the servo, its thread,
  /// the publisher, command service and acquisition threads.
  void start_threads();
  /// The DDS bridge for one or two hands, the daemon's own recorder, the first hapticd/scene.
  void start_dds_side();
  /// The servo over each hand's stages.
  void build_servo();
  /// The servo thread, once its real-time set-up is granted (or refused under policy ignore).
  void start_servo_thread();
  /// The publisher and command service, then each hand's acquisition thread.
  void start_publisher_and_acquisition();
  /// A thread's refused real-time request (`what` prefixes it): throws under realtime.policy =
  /// enforce, else logs it; nothing when `refused` is empty.
  void enforce_or_warn(const std::string& refused, const std::string& what) const;
  void control_loop(int sfd);
  void feed_watchdog(std::uint64_t now);
  /// While the control thread waits on a long job (a mesh import): watchdog and servo log; false
  /// once SIGTERM or SIGINT is pending, so that the job is abandoned and the daemon stops in time.
  bool keep_alive() noexcept;
  void reload();
  /// The calibration of `glove` to the servo's hand `hand` (0 with one hand).
  void apply_calibration(const GloveConfig& glove, std::size_t hand = 0);
  /// The servo's hand (0: the first, cfg_.glove's; 1: modules_.other's) that a command's `hand`
  /// (dds::CommandHandler: "", "left", "right") names, or the reply refusing `command`: with two
  /// hands the hand is required; with one it may be omitted or be the configured side.
  struct HandIndex {
    std::size_t index = 0;
    std::string words;  ///< " (left hand)" with two hands, "" with one: for replies and the log
  };
  [[nodiscard]] std::variant<HandIndex, dds::CommandResult> hand_named(
      const char* command, const std::string& hand) const;
  /// apply_calibration(glove, hand.index) and, once it is in force, its file recorded in cfg_
  /// (that hand's): the reply of `command` (refused, with the calibration in force kept, when it
  /// does not apply).
  dds::CommandResult put_in_force(const GloveConfig& glove, const HandIndex& hand,
                                  const char* command);
  /// The glove configuration of the servo's hand `index` (cfg_.glove for the first).
  [[nodiscard]] const GloveConfig& glove_of(std::size_t index) const {
    return index == 0 ? cfg_.glove : cfg_.hands[index].glove;
  }
  // dds::CommandHandler (called on the control thread by CommandServer::poll).
  dds::CommandResult status() override;
  dds::CommandResult reload_calibration() override;
  dds::CommandResult set_calibration_file(const std::string& path,
                                          const std::string& hand) override;
  dds::CommandResult set_calibration(const std::string& text, const std::string& hand) override;
  dds::CommandResult load_scene(const std::string& path) override;
  dds::CommandResult set_forces_enabled(bool enabled) override;
  dds::CommandResult sim_fault(const std::string& device, std::uint32_t ms,
                               const std::string& hand) override;
  dds::CommandResult set_detail(std::uint32_t level, const std::string& object) override;
  dds::CommandResult set_scale(double factor) override;
  dds::CommandResult guide(const std::string& path, double stiffness_n_per_m, double pull_n,
                           const std::string& hand) override;
  /// Hands `g` to the servo thread for hand `hand` and waits (bounded) until it is in force
  /// (guidance.cpp).
  bool hand_over_guidance(std::unique_ptr<force::Guidance>& g, std::size_t hand);
  /// After a scale change: the guidance in force again, its path through the new view (its ramp
  /// continues). Logged, never throws.
  void follow_view_with_guidance();
  /// Builds the touch stage of `view` of the scene in force and hands it to the servo thread (which
  /// continues the proxies in it); on success `view` is in force and `words` announced on
  /// hapticd/status. The reply of `command`.
  dds::CommandResult show_view(const collision::SceneView& view, const std::string& words,
                               const char* command);
  /// Each hand's touch stage of `view` of `scene` (built here, slow): with two hands one
  /// collision::TouchScene and a world per hand over it (build_touch_stages_two_hands), with one
  /// the first only. Throws as build_touch_stage does.
  using TouchStages = std::array<std::unique_ptr<TouchStage>, 2>;
  [[nodiscard]] TouchStages build_touch_stages(const SharedScene& scene,
                                               const collision::SceneView& view) const;
  /// Hands each hand's prepared touch stage to the servo thread (both offered before either is
  /// waited for: the servo takes them at its next tick, or the two at consecutive ticks) and
  /// waits (bounded) until they are in force; false when the servo thread did not take one.
  bool hand_over_touch(TouchStages& stages);
  void diagnostics(std::uint64_t now_ns);
  void stop_threads();
  void publish_status(const char* state);
  /// hapticd/scene from `scene` (a described scene, or none): the control thread, at start and
  /// after each accepted load_scene.
  void publish_scene(const dds::SceneDescription& scene);
  /// Publishes (hapticd/fault) and logs each fault episode the servo has timed to its zero.
  void publish_faults();

  RunOptions opts_;
  DaemonConfig cfg_;
  std::string scene_in_force_;  ///< touch.scene at start, then what load_scene loaded
  collision::SceneView view_;   ///< the level of each object and the scale in force
  std::string announcement_;    ///< the last change in words, for a spoken client (hapticd/status)
  /// Per servo hand (0 the first): the guidance in force as the file gave it (scene coordinates,
  /// before the view), or none.
  std::array<std::unique_ptr<force::Guidance>, 2> guide_files_;
  Notifier notifier_;
  TripleBuffer<GloveInput> glove_buffer_;
  ModuleSet modules_;
  std::unique_ptr<DdsBridge> dds_;
  std::unique_ptr<dds::CommandServer> commands_;
  std::unique_ptr<SelfRecorder> recorder_;  ///< [record] enabled: the daemon's own bags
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
  std::uint64_t diagnostics_seq_ = 0;  ///< hapticd/diagnostics' seq, one per published window
  std::uint64_t start_ns_ = monotonic_ns();
  ServoStatus published_{};
  std::string published_calibration_file_;
  GloveIdentity glove_id_;   ///< as last read from the acquisition's source (control thread)
  std::string glove_error_;  ///< the glove's last failure as last logged (control thread)
  bool status_published_ = false;
  std::uint64_t watchdog_ticks_ = 0;
  ServoStatus status_{};
  /// Two hands: the second hand's (cfg_.hands[1]) glove buffer, acquisition and status; its
  /// modules are modules_.other. Null with one hand.
  struct OtherHand {
    TripleBuffer<GloveInput> glove_buffer;
    std::unique_ptr<Acquisition> acquisition;
    ServoStatus status{};
    ServoStatus published{};
    std::string glove_error;  ///< its glove's last failure as last logged
  };
  std::unique_ptr<OtherHand> other_;
};

}  // namespace hapticd::daemon::detail
