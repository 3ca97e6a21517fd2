// Builds the modules the servo tick glues from the configuration: adapters from the seams in
// stages.hpp / acquisition.hpp onto the modules' public headers. Set-up code: throws with the
// file, key and value on a bad file.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "acquisition.hpp"
#include "hapticd/calibration/calibration.hpp"
#include "hapticd/collision/scene.hpp"
#include "hapticd/daemon/config.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/force_control/settings.hpp"
#include "hapticd/hand_model/links.hpp"
#include "stages.hpp"

namespace hapticd::daemon {

/// A loaded scene with all its levels of detail, shared (read-only) by the touch stages that show
/// it at one level and scale each.
using SharedScene = std::shared_ptr<const collision::Scene>;

struct ModuleSet {
  std::unique_ptr<GloveSource> glove;
  std::unique_ptr<WristLink> wrist;
  std::unique_ptr<FingerLink> fingers;
  std::unique_ptr<HandStage> hand;
  std::unique_ptr<TouchStage> touch;
  SharedScene scene;  ///< the scene `touch` shows (at level 0, scale 1); null without one
  std::unique_ptr<ForceStage> force;
  std::uint8_t glove_sensor_count = 0;  ///< from the glove profile (0: no glove)
  double fault_ramp_s = 0.02;           ///< the force stage's fault ramp (the tick's hard stop)
  std::vector<std::string> missing;     ///< configured parts this build cannot provide
  /// Plug-ins with a fault hook only (the `sim` plug-in's inject_fault; else empty): fault the
  /// device for the given time (ns), from any thread (the sim_fault command). The link recovers
  /// the device once the fault clears (force_plugin.cpp).
  std::function<void(std::uint64_t)> wrist_sim_fault, fingers_sim_fault;
  /// Two hands: the second hand of DaemonConfig::hands (these fields are the first's): its glove,
  /// model, force controller and devices, and a touch stage of its own over the same
  /// collision::TouchScene as `touch` (one scene built once, a TouchWorld per hand); its `scene`
  /// is this one's. Null with one hand.
  std::unique_ptr<ModuleSet> other;
};

/// One hand of a two-hand configuration as a one-hand configuration (its glove, model and devices
/// in glove, hand, wrist and fingers, `hands` empty): what each hand's modules are built from.
DaemonConfig one_hand_of(const DaemonConfig& cfg, const HandUnitConfig& unit);

/// What build_modules refuses before it opens anything: a device kind this build cannot drive
/// (kind = hardware for the wrist or the fingers). Throws the message the start would; `hapticd
/// --check` calls it so that a configuration it passes also starts.
void check_device_kinds(const DaemonConfig& cfg);

/// The bound a wrist device error is judged against, from its first sign to zero force
/// (force/fault_bounds.hpp): behind the udp plug-in, the in-process bound plus the bridge's link
/// detection time (the bridge at the profile's loop_rate_hz, the settings' wrist_stale_input_s);
/// in process otherwise. build_modules gives it to the force controller, so the daemon's own
/// fault events judge a bridged wrist as hapticd-soak does.
std::uint64_t wrist_device_fault_bound_ns(const ForceDeviceConfig& wrist,
                                          const drivers::ForceDeviceProfile& profile,
                                          const force::Settings& settings);

/// What `hapticd --check` resolves of the modules without opening a device or importing a mesh:
/// check_device_kinds, then the glove profile, the constraints, the force-device profiles, the
/// wrist motion and the force settings and limits, each loaded as build_modules loads it (same
/// errors). Of a two-hand configuration, each hand's (the message names its section).
void check_modules(const DaemonConfig& cfg);

/// Everything but the sensor stage (that one is rebuilt on every calibration reload). Of a
/// two-hand configuration, the first hand's in the fields and the second's in `other`.
ModuleSet build_modules(const DaemonConfig& cfg);

/// A calibration is for one hand (its `hand`): throws naming `origin`, the file's hand and where
/// glove.side binds the glove to the other one.
void check_calibration_side(const calib::Calibration& cal, const GloveConfig& glove,
                            const std::string& origin);

/// Deadband + calibration from the calibration file (check_calibration_side included). Throws on a
/// bad file or a calibration for another sensor count.
std::unique_ptr<SensorStage> build_sensor_stage(const GloveConfig& glove, int sensor_count);

/// The touch stage of a scene file (loads the meshes and builds the touch world: slow, allocates;
/// never on the servo thread). Each mesh is imported by touch.mesh_importer (or the
/// hapticd-mesh-import next to this executable), bounded by touch.mesh_import_timeout_s and
/// mesh_import_memory_mib; `while_waiting` (may be empty) runs about every 100 ms meanwhile, and
/// its false abandons the load. Throws naming the file, line and key on a bad scene.
std::unique_ptr<TouchStage> build_touch_stage(const std::string& scene_file,
                                              const TouchSceneConfig& touch,
                                              std::function<bool()> while_waiting = {});

/// Loads a scene file and all its levels of detail (what build_touch_stage(file, ...) does before
/// it builds the world; same limits and errors).
SharedScene load_touch_scene(const std::string& scene_file, const TouchSceneConfig& touch,
                             std::function<bool()> while_waiting = {});

/// The touch stage of `scene` as `view` shows it (levels, scale): builds its world here (slow,
/// allocates; never on the servo thread). Offered to the servo in place of a stage of the same
/// scene, it continues that stage's proxies (TouchStage::continue_from). Throws SceneError on a
/// level an object lacks or a scale out of range.
std::unique_ptr<TouchStage> build_touch_stage(SharedScene scene, const collision::SceneView& view);

/// Two hands' touch stages of `scene` as `view` shows it: one collision::TouchScene built here,
/// a TouchWorld of its own for each hand over it (slow, allocates; never on the servo thread).
std::array<std::unique_ptr<TouchStage>, 2> build_touch_stages_two_hands(
    SharedScene scene, const collision::SceneView& view);

/// Names of the hand's joints in model order on the wire (hand::ros_name), for the DDS messages
/// of a one-hand daemon (unprefixed, as they always were).
std::array<std::string, kJointCount> joint_names();
/// The same for one hand of a two-hand daemon: prefixed by its side (hand::ros_name_of_side:
/// rh_, lh_).
std::array<std::string, kJointCount> joint_names(hand::Side side);

/// The hand the daemon poses (the [hand] size, right-handed) as a link tree and its URDF, joint
/// limits from the constraint file's ranges: for rt/robot_description, rt/tf and rt/tf_static.
/// Throws what the constraint file's load throws.
struct RobotModel {
  hand::HandLinks links;
  std::string urdf;
};
RobotModel robot_model(const HandConfig& cfg, hand::Side side);

/// A two-hand daemon's robot for RViz: each hand's link tree named by its side
/// (hand::side_prefixed: rh_..., lh_...) for its own rt/tf and rt/tf_static, and ONE URDF of both
/// hands (hand::urdf_two_hands, root link `world_frame`) for rt/robot_description. Throws what
/// robot_model throws.
struct TwoHandRobot {
  std::array<hand::HandLinks, 2> links;
  std::string urdf;
};
TwoHandRobot two_hand_robot(const std::array<const HandConfig*, 2>& cfg,
                            const std::array<hand::Side, 2>& side, const std::string& world_frame);

}  // namespace hapticd::daemon
