// The seams between the servo tick and the modules it glues (hand_model, calibration, drivers,
// collision, force_control, dds). The tick only sees these interfaces; daemon/src/modules.cpp
// implements them on the modules' public headers. Every per-tick method is noexcept, allocates
// nothing and never blocks. Tests replace them with fakes (a mock of the internal seam).
// The stages' results are the modules' own types (hand::HandPose, collision::ProxyState,
// force::ForceCommand, Eigen vectors), each written once by its module; the DDS conversion
// (dds_bridge.cpp, to_samples) is the one place that turns them into wire arrays.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>

#include "hapticd/collision/touch_world.hpp"
#include "hapticd/force_control/command.hpp"
#include "hapticd/force_control/controller.hpp"
#include "hapticd/force_control/guidance.hpp"
#include "hapticd/hand_model/joints.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "hapticd/hand_model/sensors.hpp"

namespace hapticd::daemon {

// The hand's counts are hand_model's (one set for every module).
using hand::kFingerCount;   ///< thumb, index, middle, ring, little
using hand::kJointCount;    ///< model-order joints (hand::Joint)
using hand::kPhalanxCount;  ///< 5 fingers x 3 phalanges

/// Device state as the daemon sees it.
enum class DeviceHealth : std::uint8_t {
  kAbsent = 0,  ///< not configured
  kConnecting,  ///< configured, not (yet / any more) delivering
  kOk,
  kError,
};

/// The latest glove record, handed from the acquisition thread to the servo thread.
struct GloveInput {
  std::uint64_t host_time_ns = 0;  ///< CLOCK_MONOTONIC arrival of the record
  std::uint64_t seq = 0;           ///< record sequence number (0: none yet)
  std::uint8_t sensor_count = 0;   ///< 18 or 22
  hand::RawCounts raw{};           ///< record order
  std::uint8_t bits = 8;           ///< resolution of raw: 8, or 12 (a CyberGlove III's records)
  /// raw through the +/-1 count deadband (calib::Deadband at this resolution), which the
  /// acquisition thread runs on every record in arrival order: the filter's state follows the
  /// glove's record stream, not which records the servo's ticks happened to take (a recorded
  /// session replayed through a second daemon filters the same).
  hand::RawCounts held{};
  bool has_status = false;  ///< the record carried the glove's status byte
  std::uint8_t status = 0;
  DeviceHealth health = DeviceHealth::kAbsent;
  std::uint64_t records = 0, dropped_frames = 0, resyncs = 0, reconnects = 0;
};

/// Deadband and calibration: raw counts (record order), or their deadband hold (GloveInput::held),
/// to angles (Sensor order, rad).
class SensorStage {
 public:
  virtual ~SensorStage() = default;
  /// Runs on each new record. Returns false when the record is rejected (angles untouched).
  virtual bool apply(const GloveInput& in, hand::SensorAngles& angles_rad) noexcept = 0;
};

/// Result of the hand stage.
struct HandOutput {
  hand::SensorAngles projected_rad{};  ///< after the constraint projection
  hand::JointAngles joints_rad{};      ///< model-order joints
  double projection_distance_rad = 0.0;
  std::uint32_t active_constraints = 0;  ///< bit k-1 = constraint k active
  /// Forward kinematics (hand_model) as it posed the hand: the phalanx capsules and fingertips in
  /// the world frame, and each distal phalanx's back-of-finger normal (fingertip_dorsal_world), the
  /// CyberGrasp's pull.
  hand::HandPose pose{};
};

/// Sensor-to-joint mapping, constraint projection and forward kinematics (hand_model).
class HandStage {
 public:
  virtual ~HandStage() = default;
  virtual void update(const hand::SensorAngles& measured_rad,
                      const Eigen::Isometry3d& wrist_in_world, HandOutput& out) noexcept = 0;
};

/// Result of the touch stage: each fingertip's god-object proxy as collision left it (its
/// contact is valid when in_contact), and the number of contacts (proxies and phalanges).
struct TouchOutput {
  std::array<collision::ProxyState, kFingerCount> fingers{};
  std::uint32_t contacts = 0;
};

/// The touch stage (collision). The boundary: hand pose in, proxies and contacts out.
class TouchStage {
 public:
  virtual ~TouchStage() = default;
  virtual void update(const HandOutput& hand, TouchOutput& out) noexcept = 0;
  /// The scene this stage touches (for hapticd/scene, read on the control thread before the
  /// stage goes to the servo thread; the scene is immutable); null when it has none.
  [[nodiscard]] virtual const collision::Scene* scene() const noexcept { return nullptr; }
  /// Called on the servo thread when this stage replaces `previous` (between two ticks, before
  /// `previous` is handed back): true when it continues previous's proxies (another level or scale
  /// of the same scene: the proxies are re-seated outside the new surfaces and the forces follow
  /// their rate limits), false when it starts afresh (another scene: forces re-arm). noexcept, no
  /// allocation.
  virtual bool continue_from(const TouchStage& previous) noexcept {
    (void)previous;
    return false;
  }
};

/// Force output of a tick: the controller's command (newtons; the wrist force in the world frame,
/// the tensions thumb..little; its force::SaturationBit flags say which actuator was limited, and
/// force::kSatActuator which of them count as saturation), then the controller's state.
struct ForceOutput {
  force::ForceCommand command{};
  bool enabled = false;  ///< forces are enabled (may still be ramping)
  double ramp = 0.0;     ///< 0..1, the enable/fault ramp
  /// The force stage's fault verdict: a fault is latched (its output ramps to zero from
  /// fault_time_ns on), which one (force::fault_name names it; kNone when none) and when.
  bool fault = false;
  force::FaultReason fault_reason = force::FaultReason::kNone;
  std::uint64_t fault_time_ns = 0;
  /// Guidance (force::Diagnostics' guide_*): its ramp (0 off .. 1 on), the guided fingertip's
  /// distance from the path, whether it is inside the corridor, how far along the path it is
  /// and the path's length (in the scene's view in force).
  double guide_ramp = 0.0;
  double guide_distance_m = 0.0;
  bool guide_inside = false;
  double guide_arc_m = 0.0;
  double guide_length_m = 0.0;
  /// The latest fault episode as the force stage timed it (force::Diagnostics), kept after it
  /// clears: its number (0: none yet), the tick that latched it, the sample time of the last
  /// good input its check reads, the bound from that to zero force, and the force it ramps from.
  std::uint64_t fault_seq = 0;
  std::uint64_t fault_latch_ns = 0;
  std::uint64_t fault_input_ns = 0;
  std::uint64_t fault_bound_ns = 0;
  double fault_force_n = 0.0;
};

/// One fault episode of the force stage, timed by the daemon: what the force stage knew when it
/// latched the fault, and the tick whose command to the devices was first all zero after it. The
/// servo thread hands it to the control thread (which publishes it on hapticd/fault) once that
/// zero is sent. Plain data.
struct FaultEpisode {
  std::uint64_t seq = 0;  ///< the force stage's fault count
  force::FaultReason reason = force::FaultReason::kNone;
  std::uint64_t fault_time_ns = 0;  ///< the fault's time zero (the last command before it left)
  std::uint64_t latch_ns = 0;       ///< the tick that latched it
  std::uint64_t input_ns = 0;       ///< the sample time of the last good input its check reads
  std::uint64_t bound_ns = 0;       ///< from input_ns to zero force
  std::uint64_t zero_ns = 0;        ///< the first tick that sent all-zero force (0: none)
  double force_n = 0.0;             ///< the largest force the fault ramped down from
  std::uint8_t hand = 0;  ///< which hand's force stage (the servo's hand index; 0 with one hand)
};

/// Everything the force stage's fault checks read besides the hand and touch, as the tick measured
/// it. The tick and the adapters only report these; the force controller alone decides from them
/// whether there is a fault, and when it began (docs/FORCE_CONTROL.md, "Faults").
struct ForceSignals {
  std::uint64_t now_ns = 0;         ///< this tick, CLOCK_MONOTONIC
  std::uint64_t glove_time_ns = 0;  ///< sample time of the glove record in use (0: none yet)
  bool glove_ok = false;            ///< the glove streams and its record passed the calibration
  bool wrist_tracked = false;       ///< a CyberForce tracks the wrist
  std::uint64_t wrist_time_ns = 0;  ///< sample time of the wrist tracking in use
  Eigen::Vector3d wrist_position_m = Eigen::Vector3d::Zero();  ///< tracked, world frame
  bool wrist_ok = true;              ///< the CyberForce's health, read and last write all good
  bool fingers_ok = true;            ///< the CyberGrasp's health and last write good
  std::uint32_t overrun_streak = 0;  ///< consecutive missed deadlines before this tick
};

/// Force control (force_control): enable, ramp in, fault to zero, clamp to the device profiles.
class ForceStage {
 public:
  virtual ~ForceStage() = default;
  virtual void set_enabled(bool on) noexcept = 0;
  /// Two hands, force.fault_zeroes = both: the servo holds this hand's forces off while the other
  /// hand is in fault (true; it then calls set_enabled(false)) and lets them go again (false;
  /// then set_enabled as requested). A held hand still faults on its own bad input, as it would
  /// with its forces on: a glove unplugged while held must latch, or the other hand, held only
  /// while this one reads as faulted, would be let go with this hand's glove gone.
  virtual void set_held(bool held) noexcept { (void)held; }
  /// The guidance in force from the next compute (null: none; `off` ramps the last one out). The
  /// object stays valid until the next call (the servo owns it). noexcept, no allocation.
  virtual void set_guidance(const force::Guidance* guidance) noexcept { (void)guidance; }
  /// One tick: `hand` gives the fingers' tendon directions (HandOutput::pose,
  /// fingertip_dorsal_world), `signals` the fault checks' inputs. Sets out.fault (and the reason)
  /// when a fault is latched.
  virtual void compute(const HandOutput& hand, const TouchOutput& touch,
                       const ForceSignals& signals, ForceOutput& out) noexcept = 0;
};

/// Device status codes of the per-tick calls.
enum class DeviceStatus : std::uint8_t { kOk = 0, kNotActive, kError };

/// One wrist tracking sample of the CyberForce.
struct WristSample {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< wrist in the world frame
  std::uint64_t time_ns = 0;  ///< CLOCK_MONOTONIC when the device measured it
};

/// The tick's link to the wrist device (drivers::WristDevice behind it): 6-DOF pose in, 3-DOF
/// force out (CyberForce).
class WristLink {
 public:
  virtual ~WristLink() = default;
  virtual DeviceStatus read_pose(WristSample& sample) noexcept = 0;
  virtual DeviceStatus write_force(const Eigen::Vector3d& force_n) noexcept = 0;
  /// kOk while the device is active; kError in its error state; kConnecting while it is being
  /// brought (back) up.
  [[nodiscard]] virtual DeviceHealth health() const noexcept = 0;
  virtual void close() noexcept = 0;
  /// Control thread: what went wrong since the last call, one line naming the device's source
  /// (a plug-in's misbehaviour or fault reason, force_plugin.hpp); empty when nothing did.
  [[nodiscard]] virtual std::string take_report() { return {}; }
};

/// The tick's link to the finger device (drivers::FingerDevice behind it): five pull-only
/// tensions out (CyberGrasp).
class FingerLink {
 public:
  virtual ~FingerLink() = default;
  virtual DeviceStatus write_tensions(
      const std::array<double, kFingerCount>& tension_n) noexcept = 0;
  [[nodiscard]] virtual DeviceHealth health() const noexcept = 0;  ///< as WristLink::health
  virtual void close() noexcept = 0;
  [[nodiscard]] virtual std::string take_report() { return {}; }  ///< as WristLink::take_report
};

}  // namespace hapticd::daemon
