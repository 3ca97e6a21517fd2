// The force stage as the servo loop drives it: ideal forces -> device adaptation -> passivity ->
// checks, inside an enable / ramp-in / fault-to-zero state machine. One step per servo tick.
//
// Threading: every member is for the servo thread (the daemon forwards enable/disable commands to
// it through its lock-free command queue). step() and the commands are noexcept and allocate
// nothing.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "hapticd/force_control/adaptation.hpp"
#include "hapticd/force_control/command.hpp"
#include "hapticd/force_control/guidance.hpp"
#include "hapticd/force_control/ideal.hpp"
#include "hapticd/force_control/limits.hpp"
#include "hapticd/force_control/passivity.hpp"
#include "hapticd/force_control/settings.hpp"

namespace hapticd::force {

/// Everything the force stage reads per tick. The daemon maps the collision stage's proxies, the
/// hand pose (tendon directions), the sample times and health of the devices and the loop's
/// overrun streak into it; the controller alone decides from them whether there is a fault.
struct ForceInput {
  std::array<FingertipInput, kFingerCount> fingertips{};  ///< thumb..little
  /// The wrist port's velocity: the CyberForce's tracked wrist position, differentiated over its
  /// sample times and filtered (world frame). The wrist passivity port pairs it with the force.
  Eigen::Vector3d wrist_velocity_m_s{Eigen::Vector3d::Zero()};
  std::uint64_t now_ns{0};          ///< CLOCK_MONOTONIC at this tick; the ramps are timed by it
  std::uint64_t glove_time_ns{0};   ///< CLOCK_MONOTONIC sample time of the glove record in use
  std::uint64_t wrist_time_ns{0};   ///< CLOCK_MONOTONIC sample time of the wrist tracking in use
  bool wrist_tracked{true};         ///< a CyberForce tracks the wrist (false: no wrist time check)
  std::uint32_t overrun_streak{0};  ///< consecutive missed deadlines, as the loop counts them
  bool glove_ok{true};              ///< the glove streams and its record passed the calibration
  bool wrist_device_ok{true};       ///< the CyberForce reports no fault
  bool finger_device_ok{true};      ///< the CyberGrasp reports no fault
};

/// A sample time up to this far after the tick's time is not "from the future": the record may
/// arrive between the tick's wake-up and its read of the latest sample, and the servo thread may
/// be preempted in between (1 ms tripped stale_wrist twice in 25 minutes of a soak on a VM with
/// steal time); a stamp further ahead is garbage.
inline constexpr std::uint64_t kSampleTimeSlack_ns = 20'000'000;

/// The fingertip guidance steers: the index (the exploring finger; the CyberForce moves the whole
/// hand, so every fingertip follows).
inline constexpr std::size_t kGuidedFinger = 1;

/// Zero force follows within this of a fault's first sign: the fault ramp (fault_ramp_s, half of
/// it) and the servo's hard stop one period after the ramp. For a silent input the first sign is
/// its last good sample, and the bound is its detection time (stale_input_s, wrist_stale_input_s)
/// plus this (docs/FORCE_CONTROL.md, "Faults").
inline constexpr std::uint64_t kFaultToZero_ns = 10'000'000;

enum class State : std::uint8_t {
  kDisabled,       ///< output zero
  kArming,         ///< enabled; output zero until every fingertip spring is near zero
  kRampingIn,      ///< forces scaled from 0 to 1
  kActive,         ///< full forces
  kStopping,       ///< disabled by request: ramping the last output to zero
  kFaultStopping,  ///< fault: ramping the last output to zero (latched)
  kFaulted,        ///< fault: output zero until clear_fault()
};

enum class FaultReason : std::uint8_t {
  kNone,
  kNonFiniteInput,     ///< NaN or infinity anywhere in the input
  kInputOutOfRange,    ///< position, speed, stiffness, damping or tendon direction out of range
  kStaleInput,         ///< the glove record older than stale_input_s (or from the future)
  kOverrunStreak,      ///< too many consecutive missed deadlines
  kWristDeviceError,   ///< the CyberForce reported a fault
  kFingerDeviceError,  ///< the CyberGrasp reported a fault
  kOutputCheckFailed,  ///< a command failed the final check (never expected; output zeroed)
  kExternal,           ///< trip() from outside (e.g. the daemon's watchdog)
  kGloveError,         ///< the glove is not streaming, or its record failed the calibration
  kStaleWrist,         ///< the wrist tracking older than wrist_stale_input_s (or from the future)
};

/// What step() did, for the loop owner.
enum class StepStatus : std::uint8_t {
  kActive,    ///< forces are rendered (ramping in or full)
  kOff,       ///< output zero (or ramping to zero) by request: disabled, arming, stopping
  kBadInput,  ///< output zero and the input failed its checks while the forces were off
  kFault,     ///< a fault is latched: output ramping to zero or zero
};

enum class EnableResult : std::uint8_t {
  kAccepted,        ///< arming (or re-arming once the current stop ramp ends)
  kAlreadyEnabled,  ///< arming, ramping in or active already
  kRefusedFault,    ///< a fault is latched: clear_fault() first
};

[[nodiscard]] const char* state_name(State s) noexcept;
[[nodiscard]] const char* fault_name(FaultReason f) noexcept;

/// State for diagnostics (published by the daemon), plain data.
struct Diagnostics {
  State state{State::kDisabled};
  FaultReason fault{FaultReason::kNone};        ///< the latched fault (kNone when none)
  FaultReason last_fault{FaultReason::kNone};   ///< the most recent fault, kept after clearing
  FaultReason input_fault{FaultReason::kNone};  ///< this tick's input check
  double ramp_fraction{0.0};                    ///< 0..1: enable ramp, or what is left of a stop
  std::uint64_t tick{0};
  std::uint32_t near_zero_count{0};   ///< consecutive ticks with every fingertip force near zero
  double max_fingertip_force_n{0.0};  ///< largest ideal fingertip force this tick
  double wrist_energy_j{0.0};         ///< passivity observer of the wrist port
  std::array<double, kFingerCount> finger_energy_j{};
  double wrist_heat_fraction{0.0};  ///< heat / continuous budget (1 = at the continuous rating)
  std::array<double, kFingerCount> finger_heat_fraction{};
  std::uint64_t fault_count{0};  ///< faults latched since construction
  // Guidance (set_guidance): how far it is ramped in, and what it did this tick.
  double guide_fraction{0.0};    ///< 0..1: guidance ramping in, on (1), ramping out, off (0)
  bool guide_on{false};          ///< guidance requested on
  double guide_distance_m{0.0};  ///< the guided point's distance from the path (0 when off)
  bool guide_inside{false};      ///< ... within the corridor
  double guide_arc_m{0.0};       ///< ... how far along the path its nearest point is (0 when off)
  double guide_length_m{0.0};    ///< the path's length (0 without a path)
  double guide_force_n{0.0};     ///< |guidance force| added to the wrist's sum (before limits)
  /// The current fault's time zero (0 when none): the step before the one that latched it, when
  /// the last command before the fault left. The fault ramp reaches zero fault_ramp_s after it.
  std::uint64_t fault_time_ns{0};
  /// The timing of the latest fault episode (number fault_count), kept after clearing it: the
  /// daemon reports each episode with the tick at which its command first reached zero.
  std::uint64_t fault_latch_ns{0};  ///< the step (ForceInput::now_ns) that latched it
  /// The sample time of the last good input the fault's check reads, its first sign: the glove
  /// record (stale_input, glove_error) or the wrist sample (stale_wrist, wrist_device_error) in
  /// use at the last step whose input passed every check; for the other faults fault_time_ns.
  std::uint64_t fault_input_ns{0};
  /// The bound from fault_input_ns to zero force: the check's detection time (stale_input_s or
  /// wrist_stale_input_s; 0 for the others) plus kFaultToZero_ns.
  std::uint64_t fault_bound_ns{0};
  double fault_force_n{0.0};  ///< the largest force of the command the fault ramps down from
  /// The glove record's and wrist sample's times at the last step whose input passed every check
  /// (0: none yet).
  std::uint64_t last_good_glove_ns{0};
  std::uint64_t last_good_wrist_ns{0};
};

/// The final check every command passes before it leaves: finite, wrist |F| <= peak, each tension
/// in [0, peak].
[[nodiscard]] bool within_limits(const ForceCommand& cmd, const Limits& limits) noexcept;

class ForceController {
 public:
  /// Throws std::invalid_argument on invalid limits, settings or rate.
  ForceController(const Limits& limits, const Settings& settings, double loop_rate_hz);

  /// One servo tick. Writes the command to send (always; zero when off or faulted).
  StepStatus step(const ForceInput& in, ForceCommand& out) noexcept;

  EnableResult enable() noexcept;
  /// Ramps to zero over the fault ramp time, then disabled. No effect on a latched fault.
  void disable() noexcept;
  /// Leaves kFaulted for kDisabled (enable() then re-arms). False while still ramping to zero.
  bool clear_fault() noexcept;
  /// Latches a fault from outside the input (e.g. a device write failed).
  void trip(FaultReason reason) noexcept;
  /// Guidance in force from the next step (null: none). The object must outlive its use: until
  /// the next set_guidance call. One that is `on` ramps in over ramp_in_s from zero (or from where
  /// the ramp is, when it `continues` the one in force); one that is off ramps the guidance out
  /// over ramp_in_s along its path. The fixture's stiffness and damping are limited to the
  /// device's (as an object's). The guided point is the index fingertip's tracked point
  /// (kGuidedFinger).
  void set_guidance(const Guidance* guidance) noexcept;
  /// Set-up only: the bound a wrist device error is judged against (diagnostics' fault_bound_ns
  /// and the fault event), from its first sign to zero force; by default the in-process bound.
  /// A wrist behind a link gives its force::device_fault_bound_ns (fault_bounds.hpp).
  void set_wrist_device_fault_bound_ns(std::uint64_t bound_ns) noexcept {
    wrist_device_bound_ns_ = bound_ns;
  }

  [[nodiscard]] State state() const noexcept { return diag_.state; }
  [[nodiscard]] const Diagnostics& diagnostics() const noexcept { return diag_; }
  /// The ramps at the nominal loop rate, in ticks. They are timed by ForceInput::now_ns: a tick
  /// that comes late sends what the ramp is at its time (zero once the ramp's time is over).
  [[nodiscard]] std::uint32_t ramp_in_ticks() const noexcept { return ramp_in_ticks_; }
  [[nodiscard]] std::uint32_t fault_ramp_ticks() const noexcept { return fault_ramp_ticks_; }
  [[nodiscard]] const Limits& limits() const noexcept { return adapter_.limits(); }
  [[nodiscard]] double period_s() const noexcept { return adapter_.period_s(); }

 private:
  FaultReason check_input(const ForceInput& in) const noexcept;
  void enter_fault(FaultReason reason, std::uint64_t now_ns) noexcept;
  void start_ramp_down() noexcept;
  void ramp_down(std::uint64_t now_ns, ForceCommand& out) noexcept;
  void send(const ForceCommand& cmd, ForceCommand& out) noexcept;
  void send_zero(ForceCommand& out) noexcept;
  void finish_step(std::uint64_t now_ns) noexcept;
  void update_diagnostics() noexcept;
  void advance_guide_ramp(std::uint64_t now_ns) noexcept;
  Eigen::Vector3d guidance_force(const ForceInput& in,
                                 const std::array<Eigen::Vector3d, kFingerCount>& tip_forces,
                                 std::uint16_t& wrist_flags) noexcept;

  Settings settings_;
  Adapter adapter_;
  PassivityPort wrist_port_;
  std::array<PassivityPort, kFingerCount> finger_ports_;
  std::uint32_t ramp_in_ticks_;
  std::uint32_t fault_ramp_ticks_;
  std::uint64_t stale_ns_;
  std::uint64_t wrist_stale_ns_;
  std::uint64_t wrist_device_bound_ns_;
  std::uint64_t ramp_in_ns_;
  std::uint64_t fault_ramp_ns_;
  std::uint64_t last_now_ns_{0};     ///< the previous step's time: when the last command left
  std::uint64_t step_now_ns_{0};     ///< this step's time (the last step's, between steps)
  std::uint64_t ramp_origin_ns_{0};  ///< the enable ramp's time zero
  std::uint64_t down_origin_ns_{0};  ///< the stop/fault ramp's time zero
  bool enable_pending_{false};
  const Guidance* guide_{nullptr};
  GuideSettings guide_limited_{};  ///< guide_'s settings within the device's limits
  bool guide_stiffness_limited_{false};
  std::size_t guide_segment_{0};  ///< the last tick's nearest segment (GuidePath::nearest's hint)
  ForceCommand down_start_{};
  Diagnostics diag_{};
};

}  // namespace hapticd::force
