#include "modules.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include "controller_force.hpp"
#include "force_plugin.hpp"
#include "hapticd/calibration/calibration.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/collision/hand_input.hpp"
#include "hapticd/collision/scene.hpp"
#include "hapticd/collision/touch_world.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/transport.hpp"
#include "hapticd/force_control/controller.hpp"
#include "hapticd/force_control/fault_bounds.hpp"
#include "hapticd/force_control/profiles.hpp"
#include "hapticd/force_control/settings.hpp"
#include "hapticd/hand_model/constraints.hpp"
#include "hapticd/hand_model/joints.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "hapticd/hand_model/links.hpp"
#include "hapticd/hand_model/side.hpp"
#include "log.hpp"

namespace hapticd::daemon {
namespace {

// ---- glove: drivers::GloveSession ---------------------------------------------------------------
class SessionGlove final : public GloveSource {
 public:
  SessionGlove(drivers::GloveSession::TransportFactory factory, drivers::GloveSessionConfig c)
      : session_(std::move(factory), c),
        bits_(c.protocol == drivers::GloveProtocol::kBinary8 ? 8 : 12) {}
  ReadStatus read(GloveInput& out, std::int64_t timeout_ns) noexcept override {
    if (stopped_.load(std::memory_order_acquire)) return ReadStatus::kClosed;
    drivers::GloveSample s;
    const drivers::Status st = session_.read(s, timeout_ns);
    if (st == drivers::Status::kNotActive) return ReadStatus::kClosed;
    const auto c = session_.counters();
    out.records = c.records;
    out.dropped_frames = c.dropped_frames;
    out.resyncs = c.resyncs;
    out.reconnects = c.reconnects;
    if (st == drivers::Status::kOk) {
      out.host_time_ns = s.host_time_ns;
      out.seq = s.seq;
      out.sensor_count = s.sensor_count;
      out.raw = s.raw;
      out.bits = bits_;
      out.has_status = s.has_status;
      out.status = s.status;
      return ReadStatus::kRecord;
    }
    return st == drivers::Status::kTimeout ? ReadStatus::kTimeout : ReadStatus::kError;
  }
  [[nodiscard]] DeviceHealth health() const noexcept override {
    switch (session_.state()) {
      case drivers::SessionState::kStreaming:
        return DeviceHealth::kOk;
      case drivers::SessionState::kIdle:
      case drivers::SessionState::kConnecting:
        return DeviceHealth::kConnecting;
      case drivers::SessionState::kReconnecting:
      case drivers::SessionState::kStopped:
        return DeviceHealth::kError;
    }
    return DeviceHealth::kError;
  }
  void stop() noexcept override {
    stopped_.store(true, std::memory_order_release);
    session_.stop();
  }
  [[nodiscard]] std::string last_error() const override { return session_.last_error(); }
  [[nodiscard]] GloveIdentity identity() const override {
    const drivers::GloveInfo gi = session_.info();
    GloveIdentity id;
    if (gi.sensor_count == 0) return id;  // never connected
    if (const auto side = drivers::glove_side(gi)) id.hand = hand::side_name(*side);
    id.info = gi.info.data();
    id.version = gi.version.data();
    return id;
  }

 private:
  drivers::GloveSession session_;
  std::uint8_t bits_;
  std::atomic<bool> stopped_{false};
};

// ---- deadband + calibration ---------------------------------------------------------------------
class CalibrationStage final : public SensorStage {
 public:
  CalibrationStage(calib::Calibration cal, bool deadband)
      : cal_(std::move(cal)), deadband_(deadband) {}
  bool apply(const GloveInput& in, hand::SensorAngles& out) noexcept override {
    if (in.sensor_count != cal_.sensor_count) return false;
    cal_.apply(deadband_ ? in.held : in.raw, out);  // the hold: filtered on acquisition
    return true;
  }

 private:
  calib::Calibration cal_;
  bool deadband_;
};

// ---- projection, joints, forward kinematics -----------------------------------------------------
class HandModelStage final : public HandStage {
 public:
  /// The hand model of `side` (the glove's, glove.side): a left glove poses a left hand.
  HandModelStage(const HandConfig& cfg, hand::Side side)
      : set_(hand::ConstraintSet::load(cfg.constraints_file)),
        projector_(set_),
        project_(cfg.project),
        geometry_(hand::HandGeometry::from_hand_size(cfg.length_m, cfg.breadth_m, side)) {}
  void update(const hand::SensorAngles& measured, const Eigen::Isometry3d& wrist,
              HandOutput& out) noexcept override {
    if (project_) {
      hand::ProjectionReport rep;
      projector_.project(measured, out.projected_rad, rep);
      out.projection_distance_rad = rep.distance_rad;
      out.active_constraints = rep.active_mask | rep.violated_mask;
    } else {
      out.projected_rad = measured;
      out.projection_distance_rad = 0.0;
      out.active_constraints = 0;
    }
    hand::joints_from_sensor_angles(out.projected_rad, out.joints_rad);
    (void)hand::forward_kinematics(geometry_, out.joints_rad, wrist, out.pose);
  }

 private:
  hand::ConstraintSet set_;
  hand::Projector projector_;
  bool project_;
  hand::HandGeometry geometry_;
};

// ---- touch: collision::TouchWorld ---------------------------------------------------------------
// One view (levels, scale) of a loaded scene, which the stages of every view share (immutable).
class CollisionTouch final : public TouchStage {
 public:
  CollisionTouch(SharedScene scene, const collision::SceneView& view)
      : scene_(std::move(scene)), view_(view), world_(collision::scene_at(*scene_, view_)) {}
  /// Over a touch scene another hand's stage shares (the view of `scene` it was built from).
  CollisionTouch(SharedScene scene, const collision::SceneView& view,
                 std::shared_ptr<const collision::TouchScene> touch_scene)
      : scene_(std::move(scene)), view_(view), world_(std::move(touch_scene)) {}
  void update(const HandOutput& hand, TouchOutput& out) noexcept override {
    collision::hand_input_from_pose(hand.pose, in_);
    if (!primed_) {
      world_.reset(in_);
      primed_ = true;
    }
    (void)world_.update(in_);
    out.contacts = world_.contacts().count;
    out.fingers = world_.proxies();
  }
  /// The loaded scene at its full detail and scale (the view in force is in the status reply).
  [[nodiscard]] const collision::Scene* scene() const noexcept override { return scene_.get(); }
  /// Another view of the same scene: its proxies follow the view change and are re-seated outside
  /// this world's surfaces (collision::TouchWorld::reseat). Another scene: false (start afresh).
  bool continue_from(const TouchStage& previous) noexcept override {
    const auto* p = dynamic_cast<const CollisionTouch*>(&previous);
    if (p == nullptr || p->scene_ != scene_ || !p->primed_) return false;
    (void)world_.reseat(p->world_.proxies(), collision::view_change(p->view_, view_));
    in_ = p->in_;
    primed_ = true;
    return true;
  }

 private:
  SharedScene scene_;
  collision::SceneView view_;
  collision::TouchWorld world_;
  collision::HandInput in_{};
  bool primed_ = false;
};

// ---- force: force::ForceController (controller_force.hpp) ------------------------------------

/// Every force device the daemon drives goes through a plug-in (the simulator too).
bool uses_plugin(const ForceDeviceConfig& d) noexcept {
  return d.kind == ForceDeviceSource::kSim || d.kind == ForceDeviceSource::kPlugin;
}

}  // namespace

std::uint64_t wrist_device_fault_bound_ns(const ForceDeviceConfig& wrist,
                                          const drivers::ForceDeviceProfile& profile,
                                          const force::Settings& settings) {
  force::DeviceFaultTiming t;
  const std::string file = std::filesystem::path(wrist.plugin).filename().string();
  if (wrist.kind == ForceDeviceSource::kPlugin && (file == "udp" || file == "hapticd-force-udp.so"))
    t.link = force::DeviceLink::kUdp;
  t.wrist = true;
  // The bridge serves the device at the profile's rate (hapticd-force-bridge takes the profile).
  t.bridge_period_ns = static_cast<std::uint64_t>(std::llround(1e9 / profile.loop_rate_hz));
  t.wrist_stale_ns = static_cast<std::uint64_t>(std::llround(settings.wrist_stale_input_s * 1e9));
  return force::device_fault_bound_ns(t);
}

void check_device_kinds(const DaemonConfig& cfg) {
  for (const auto* d : {&cfg.wrist, &cfg.fingers}) {
    if (d->kind != ForceDeviceSource::kHardware) continue;
    // drivers/force_device.hpp: the vendor protocol is not public; a hardware adapter plugs in
    // here.
    throw std::runtime_error(cfg.source + ": key '" + (d == &cfg.wrist ? "wrist" : "fingers") +
                             ".kind' = 'hardware': no force-device driver in this build (use "
                             "plugin, sim or none)");
  }
}

DaemonConfig one_hand_of(const DaemonConfig& cfg, const HandUnitConfig& unit) {
  DaemonConfig one = cfg;
  one.hands.clear();
  one.glove = unit.glove;
  one.hand = unit.hand;
  one.wrist = unit.wrist;
  one.fingers = unit.fingers;
  return one;
}

namespace {
void check_one_hand(const DaemonConfig& cfg);
ModuleSet build_hand(const DaemonConfig& cfg);
}  // namespace

void check_modules(const DaemonConfig& cfg) {
  if (cfg.hands.empty()) {
    check_one_hand(cfg);
    return;
  }
  // Each hand's parts as a one-hand start would load them, the hand named in the message.
  for (const auto& unit : cfg.hands) {
    try {
      check_one_hand(one_hand_of(cfg, unit));
    } catch (const std::exception& e) {
      throw std::runtime_error("[hand." + std::string(hand::side_name(unit.side)) +
                               "]: " + e.what());
    }
  }
}

namespace {

void check_one_hand(const DaemonConfig& cfg) {
  check_device_kinds(cfg);
  if (cfg.glove.transport != GloveTransport::kNone) {
    (void)drivers::load_glove_profile(cfg.glove.profile);
    (void)hand::ConstraintSet::load(cfg.hand.constraints_file);
  }
  std::optional<drivers::ForceDeviceProfile> wp, fp;
  if (uses_plugin(cfg.wrist)) {
    wp = drivers::load_force_device_profile(cfg.wrist.profile);
    check_force_plugin(plugin_spec(cfg, cfg.wrist), *wp);
  }
  if (uses_plugin(cfg.fingers)) {
    fp = drivers::load_force_device_profile(cfg.fingers.profile);
    check_force_plugin(plugin_spec(cfg, cfg.fingers), *fp);
  }
  if (wp || fp) {
    (void)force::limits_from_profiles(wp ? &*wp : nullptr, fp ? &*fp : nullptr,
                                      force::load_settings(cfg.force.settings_file));
  }
}

}  // namespace

ModuleSet build_modules(const DaemonConfig& cfg) {
  if (cfg.hands.empty()) {
    ModuleSet m = build_hand(cfg);
    if (!cfg.touch.scene.empty()) {
      m.scene = load_touch_scene(cfg.touch.scene, cfg.touch);
      m.touch = build_touch_stage(m.scene, {});
    }
    return m;
  }
  // Two hands: each its own glove, model, controller and devices (built as a one-hand start
  // builds them, the section named in an error); one scene, one TouchScene, a world per hand.
  std::array<ModuleSet, 2> hands;
  for (std::size_t i = 0; i < hands.size(); ++i) {
    const auto& unit = cfg.hands[i];
    try {
      hands[i] = build_hand(one_hand_of(cfg, unit));
    } catch (const std::exception& e) {
      throw std::runtime_error("[hand." + std::string(hand::side_name(unit.side)) +
                               "]: " + e.what());
    }
  }
  if (!cfg.touch.scene.empty()) {
    hands[0].scene = load_touch_scene(cfg.touch.scene, cfg.touch);
    hands[1].scene = hands[0].scene;
    auto touch = build_touch_stages_two_hands(hands[0].scene, {});
    hands[0].touch = std::move(touch[0]);
    hands[1].touch = std::move(touch[1]);
  }
  ModuleSet m = std::move(hands[0]);
  m.other = std::make_unique<ModuleSet>(std::move(hands[1]));
  return m;
}

namespace {

ModuleSet build_hand(const DaemonConfig& cfg) {
  ModuleSet m;
  // Glove.
  if (cfg.glove.transport != GloveTransport::kNone) {
    const auto profile = drivers::load_glove_profile(cfg.glove.profile);
    m.glove_sensor_count = static_cast<std::uint8_t>(profile.sensor_count);
    auto sc = drivers::session_config_from(profile);
    sc.expected_sensor_count = profile.sensor_count;
    sc.expected_info = cfg.glove.expected_info;
    sc.expected_version = cfg.glove.expected_version;
    sc.expected_side = cfg.glove.side;
    sc.expected_side_source = cfg.glove.side_source;
    drivers::GloveSession::TransportFactory factory;
    switch (cfg.glove.transport) {
      case GloveTransport::kSerial:
        factory = [dev = cfg.glove.device, baud = profile.baud] {
          return drivers::make_serial_transport(dev, baud);
        };
        break;
      case GloveTransport::kTcp:
        factory = [host = cfg.glove.host, port = cfg.glove.port] {
          return drivers::make_tcp_listener_transport(host, port, 200'000'000);
        };
        break;
      case GloveTransport::kUsb:
        // glove.device = serial:FT1234AB: the bridge by its serial number (config_validate.cpp).
        factory = [baud = profile.baud, dev = cfg.glove.device] {
          drivers::UsbFtdiOptions o;
          o.baud = baud;
          if (dev.starts_with("serial:")) o.serial = dev.substr(7);
          return drivers::make_usb_ftdi_transport(o);
        };
        break;
      case GloveTransport::kNone:
        break;
    }
    m.glove = std::make_unique<SessionGlove>(std::move(factory), sc);
  }
  // Hand model.
  if (cfg.glove.transport != GloveTransport::kNone) {
    m.hand = std::make_unique<HandModelStage>(cfg.hand, cfg.glove.side);
  }
  // Force devices.
  std::optional<drivers::ForceDeviceProfile> wp, fp;
  check_device_kinds(cfg);
  if (uses_plugin(cfg.wrist)) {
    wp = drivers::load_force_device_profile(cfg.wrist.profile);
    auto opened = open_wrist_plugin(plugin_spec(cfg, cfg.wrist), *wp);
    m.wrist = std::move(opened.link);
    m.wrist_sim_fault = std::move(opened.inject_fault);
  }
  if (uses_plugin(cfg.fingers)) {
    fp = drivers::load_force_device_profile(cfg.fingers.profile);
    auto opened = open_finger_plugin(plugin_spec(cfg, cfg.fingers), *fp);
    m.fingers = std::move(opened.link);
    m.fingers_sim_fault = std::move(opened.inject_fault);
  }
  if (wp || fp) {
    const auto settings = force::load_settings(cfg.force.settings_file);
    m.fault_ramp_s = settings.fault_ramp_s;
    const auto limits =
        force::limits_from_profiles(wp ? &*wp : nullptr, fp ? &*fp : nullptr, settings);
    auto force = std::make_unique<ControllerForce>(limits, settings, cfg.loop.rate_hz);
    if (wp)
      force->set_wrist_device_fault_bound_ns(wrist_device_fault_bound_ns(cfg.wrist, *wp, settings));
    m.force = std::move(force);
  }
  return m;
}

}  // namespace

SharedScene load_touch_scene(const std::string& scene_file, const TouchSceneConfig& touch,
                             std::function<bool()> while_waiting) {
  // Never assimp in the daemon: a hostile mesh could hang or crash it (docs/TOUCH.md, "Loading
  // meshes").
  collision::MeshLimits limits = touch.mesh;
  if (limits.importer_path.empty()) limits.importer_path = collision::default_mesh_importer();
  if (limits.importer_path.empty()) {
    throw std::runtime_error(scene_file +
                             ": cannot find hapticd-mesh-import (/proc/self/exe unreadable); set "
                             "touch.mesh_importer");
  }
  limits.on_wait = std::move(while_waiting);
  return std::make_shared<const collision::Scene>(collision::load_scene(scene_file, limits));
}

std::unique_ptr<TouchStage> build_touch_stage(SharedScene scene, const collision::SceneView& view) {
  if (!scene) throw std::runtime_error("no scene loaded");
  return std::make_unique<CollisionTouch>(std::move(scene), view);
}

std::array<std::unique_ptr<TouchStage>, 2> build_touch_stages_two_hands(
    SharedScene scene, const collision::SceneView& view) {
  if (!scene) throw std::runtime_error("no scene loaded");
  const auto touch_scene = collision::TouchScene::build(collision::scene_at(*scene, view));
  return {std::make_unique<CollisionTouch>(scene, view, touch_scene),
          std::make_unique<CollisionTouch>(scene, view, touch_scene)};
}

std::unique_ptr<TouchStage> build_touch_stage(const std::string& scene_file,
                                              const TouchSceneConfig& touch,
                                              std::function<bool()> while_waiting) {
  return build_touch_stage(load_touch_scene(scene_file, touch, std::move(while_waiting)), {});
}

void check_calibration_side(const calib::Calibration& cal, const GloveConfig& glove,
                            const std::string& origin) {
  if (cal.meta.hand == hand::side_name(glove.side)) return;
  throw std::runtime_error(
      origin + ": key 'calibration.hand' = '" + cal.meta.hand + "': a calibration of the " +
      cal.meta.hand + " hand, but the glove is bound as " +
      std::string(hand::side_name(glove.side)) + " (" + glove.side_source + ")");
}

std::unique_ptr<SensorStage> build_sensor_stage(const GloveConfig& glove, int sensor_count) {
  calib::Calibration cal;
  try {
    cal = calib::load_calibration(glove.calibration_file);
  } catch (const std::exception& e) {
    // Another CyberGlove software's calibration given as it is: say how to convert it.
    const std::string& f = glove.calibration_file;
    const bool yaml = f.ends_with(".yaml") || f.ends_with(".yml");
    if (!yaml && !f.ends_with(".cal")) throw;
    throw std::runtime_error(std::string(e.what()) + " (" + f + " looks like " +
                             (yaml ? "a Shadow Robot YAML" : "an asr .cal") +
                             " calibration: hapticd reads its own format; convert it with "
                             "hapticd-calibrate import " +
                             f + " --out USER.ini and name that file)");
  }
  check_calibration_side(cal, glove, glove.calibration_file);
  if (sensor_count != 0 && cal.sensor_count != sensor_count) {
    throw std::runtime_error(glove.calibration_file + ": calibration for " +
                             std::to_string(cal.sensor_count) + " sensors, the glove has " +
                             std::to_string(sensor_count));
  }
  return std::make_unique<CalibrationStage>(std::move(cal), glove.deadband);
}

std::array<std::string, kJointCount> joint_names() {
  std::array<std::string, kJointCount> names;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    names[i] = hand::ros_name(hand::joint_name(static_cast<hand::Joint>(i)), hand::Side::kRight);
  }
  return names;
}

std::array<std::string, kJointCount> joint_names(hand::Side side) {
  std::array<std::string, kJointCount> names;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    names[i] = hand::ros_name_of_side(hand::joint_name(static_cast<hand::Joint>(i)), side);
  }
  return names;
}

namespace {

hand::JointLimits joint_limits(const HandConfig& cfg) {
  const hand::ConstraintSet set = hand::ConstraintSet::load(cfg.constraints_file);
  hand::JointLimits limits{};
  for (std::size_t j = 0; j < kJointCount; ++j)
    limits[j] = set.joint_range_rad(static_cast<hand::Joint>(j));
  return limits;
}

}  // namespace

RobotModel robot_model(const HandConfig& cfg, hand::Side side) {
  const hand::HandGeometry g =
      hand::HandGeometry::from_hand_size(cfg.length_m, cfg.breadth_m, side);
  const hand::JointLimits limits = joint_limits(cfg);
  RobotModel m;
  m.links = hand::hand_links(g);
  m.urdf = hand::urdf(m.links, g, limits);
  return m;
}

TwoHandRobot two_hand_robot(const std::array<const HandConfig*, 2>& cfg,
                            const std::array<hand::Side, 2>& side, const std::string& world_frame) {
  std::array<hand::HandGeometry, 2> g;
  std::array<hand::JointLimits, 2> limits{};
  TwoHandRobot r;
  std::array<hand::UrdfHand, 2> parts;
  for (std::size_t i = 0; i < 2; ++i) {
    g[i] = hand::HandGeometry::from_hand_size(cfg[i]->length_m, cfg[i]->breadth_m, side[i]);
    limits[i] = joint_limits(*cfg[i]);
    r.links[i] = hand::side_prefixed(hand::hand_links(g[i]));
    parts[i] = {&r.links[i], &g[i], &limits[i]};
  }
  r.urdf = hand::urdf_two_hands(parts, world_frame);
  return r;
}

}  // namespace hapticd::daemon
