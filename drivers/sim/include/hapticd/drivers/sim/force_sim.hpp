// Simulated CyberForce (wrist) and CyberGrasp (fingers), behind the real device interfaces.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hapticd/drivers/force_device.hpp"

namespace hapticd::sim {

/// Time source in nanoseconds (CLOCK_MONOTONIC by default; tests pass a manual clock).
using ClockNs = std::function<std::uint64_t()>;

/// A scripted wrist path: the position the simulated user's hand aims for at time t.
using WristPath = std::function<Eigen::Vector3d(double t_s)>;

/// Waypoints (time_s, position) linearly interpolated, looping after the last one.
WristPath waypoint_path(std::vector<std::pair<double, Eigen::Vector3d>> waypoints);

/// One waypoint of a scripted wrist motion file.
struct WristWaypoint {
  std::string name;  ///< the NAME of its [waypoint.NAME] section
  double t_s = 0.0;  ///< time from the start of the loop (s)
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  ///< world frame
};

/// Fastest a scripted wrist motion may move between two waypoints (m/s): a hand exploring by
/// touch is slower, and the force stage treats 5 m/s as a tracking fault.
inline constexpr double kMaxWristMotionSpeed_m_s = 1.0;

/// A scripted wrist motion: where the simulated user's wrist goes, with a fixed orientation.
struct WristMotion {
  std::vector<WristWaypoint> waypoints;
  /// Wrist in world (from [motion] orientation_rpy_deg, R = Rz Ry Rx; default identity: palm up).
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  /// How firmly the simulated user's hand follows this motion (N/m; [motion]
  /// hand_stiffness_n_per_m, 1..kMaxSimHandStiffness_n_per_m): replaces the profile's [sim]
  /// hand_stiffness_n_per_m when set.
  std::optional<double> hand_stiffness_n_per_m;
};

/// The largest simulated grip a motion file may ask for (the profile's own [sim] bound).
inline constexpr double kMaxSimHandStiffness_n_per_m = 1e5;

/// Loads a scripted wrist motion (config/motions/*.ini; the format is documented in
/// config/motions/wrist-explore-demo.ini): an optional [motion] section with
/// `orientation_rpy_deg = r p y` and `hand_stiffness_n_per_m = k` (the user's grip), then sections
/// [waypoint.NAME] in file order, each with `t_s` and `position_m = x y z`. Strict: at least two
/// waypoints, the first at t_s = 0, times strictly increasing, the last waypoint at the first one's
/// position (the motion loops), every position inside `profile`'s workspace, no segment faster than
/// kMaxWristMotionSpeed_m_s, no other section or key. Throws std::runtime_error "file:line: key 'k'
/// = 'v': what".
WristMotion load_wrist_motion(const std::string& path, const drivers::ForceDeviceProfile& profile);

/// The path of loaded waypoints (waypoint_path on their times and positions).
WristPath wrist_motion_path(const std::vector<WristWaypoint>& waypoints);

/// A fault another thread asks a simulated unit for (the soak's fault injection): request() from
/// any thread; the unit's own thread take()s it at its next read or write and then faults, and
/// the fault condition holds (reset() refused) for the requested duration.
class FaultRequest {
 public:
  /// Any thread. A duration of 0 is taken as 1 ns (the unit still faults once).
  void request(std::uint64_t duration_ns) noexcept {
    pending_ns_.store(duration_ns > 0 ? duration_ns : 1, std::memory_order_release);
  }
  /// The unit's thread: true when a fault was requested since the last take; it then holds
  /// from `now_ns` for its duration.
  [[nodiscard]] bool take(std::uint64_t now_ns) noexcept {
    const std::uint64_t d = pending_ns_.exchange(0, std::memory_order_acq_rel);
    if (d == 0) return false;
    until_ns_ = now_ns + d;
    return true;
  }
  /// The unit's thread: the fault condition of the last taken request still holds at `now_ns`.
  [[nodiscard]] bool holds(std::uint64_t now_ns) const noexcept { return now_ns < until_ns_; }

 private:
  std::atomic<std::uint64_t> pending_ns_{0};
  std::uint64_t until_ns_ = 0;
};

/// What a simulated force unit does the same for the wrist and the fingers: the lifecycle, the
/// fault input (inject_fault, request_fault), the preamble of every read and write, read() and
/// the unit's time. `Device` is drivers::WristDevice (`State` drivers::WristState) or
/// drivers::FingerDevice (drivers::FingerState). `Unit`, the class derived from it, supplies
/// its outputs and dynamics as these members (called without a virtual call: the tick's
/// reads and writes go through them):
///   void on_configured(std::uint64_t now_ns) noexcept: configure() succeeded at `now_ns`, the
///        outputs start from zero;
///   void zero_command() noexcept: deactivate(), the commanded output to zero;
///   void zero_outputs() noexcept: a fault or reset(), every output to zero at once;
///   void step(std::uint64_t from_ns, std::uint64_t to_ns) noexcept: the dynamics from
///        `from_ns` to `to_ns` (> from_ns) under the command in force;
///   void report(State& out) const noexcept: what read() reports besides the time.
/// Instantiated for SimCyberForce and SimCyberGrasp in force_sim.cpp.
template <class Unit, class Device, class State>
class SimUnit : public Device {
 public:
  /// The state at the time now (host_time_ns), after the unit has advanced to it.
  drivers::Status read(State& out) noexcept final;
  drivers::Status configure() noexcept final;
  drivers::Status activate() noexcept final { return life_.to_active(); }
  /// The command goes to zero first, whether or not the unit was active.
  drivers::Status deactivate() noexcept final;
  /// Outputs to zero; refused (kFault) while a requested fault's condition still holds.
  drivers::Status reset() noexcept final;
  [[nodiscard]] drivers::DeviceState state() const noexcept final { return life_.state(); }
  [[nodiscard]] const drivers::ForceDeviceProfile& profile() const noexcept final {
    return profile_;
  }

  /// Fault input: the unit reports a fault (e.g. e-stop); outputs go to zero until reset().
  void inject_fault() noexcept;
  /// Any thread (the device's user keeps calling read/write on its own thread): at its next
  /// read or write the unit faults as inject_fault() does, and the fault condition persists for
  /// `duration_ns`: reset() is refused (kFault) until it has passed.
  void request_fault(std::uint64_t duration_ns) noexcept { fault_request_.request(duration_ns); }

 protected:
  enum class Io { kRead, kWrite };
  /// Throws std::invalid_argument unless `profile` is of `kind`.
  SimUnit(drivers::ForceDeviceProfile profile, drivers::ForceDeviceKind kind, ClockNs clock);
  /// Every read and write starts here: the time now (into `now_ns`), a requested fault taken,
  /// the state checked (a read in any configured state, a write when active: else kNotActive,
  /// or kFault in the error state), then the unit advanced to now. kOk when the call may go on.
  drivers::Status begin_io(Io io, std::uint64_t& now_ns) noexcept;
  /// The unit's dynamics stepped from its last time to `now_ns` (nothing when not later).
  void advance(std::uint64_t now_ns) noexcept {
    if (now_ns <= last_ns_) return;
    unit().step(last_ns_, now_ns);
    last_ns_ = now_ns;
  }
  /// The unit's time starts again at `now_ns` (nothing is stepped up to it).
  void restart_time(std::uint64_t now_ns) noexcept { last_ns_ = now_ns; }

 private:
  Unit& unit() noexcept { return static_cast<Unit&>(*this); }
  const Unit& unit() const noexcept { return static_cast<const Unit&>(*this); }
  /// Faults when a request is pending, after the unit has moved until `now_ns`.
  void take_fault_request(std::uint64_t now_ns) noexcept;

  drivers::ForceDeviceProfile profile_;
  ClockNs clock_;
  drivers::Lifecycle life_;
  FaultRequest fault_request_;
  std::uint64_t last_ns_ = 0;  ///< the time the unit has advanced to
};

/// CyberForce model: the wrist is a point mass (profile sim_mass_kg) with damping, pulled toward
/// the scripted path by the user's hand (a spring, sim_hand_stiffness_n_per_m), and pushed by
/// the commanded force (clamped to the profile). The tracked pose is kept inside the workspace.
/// So a rendered contact force pushes the simulated hand back out of the surface it presses
/// into (it settles where the hand's spring balances the contact force), as a real user's hand
/// yields to the arm; the force a tick writes acts from then until the next write. Configured
/// again after a fault, the arm stays where the user's hand holds it and the script runs on.
class SimCyberForce final
    : public SimUnit<SimCyberForce, drivers::WristDevice, drivers::WristState> {
 public:
  SimCyberForce(drivers::ForceDeviceProfile profile, WristPath path, ClockNs clock = {});

  drivers::Status write(const Eigen::Vector3d& force_n) noexcept override;

  /// The fixed wrist orientation read() reports (default identity). Set-up only.
  void set_orientation(const Eigen::Quaterniond& q) noexcept { orientation_ = q.normalized(); }
  [[nodiscard]] const Eigen::Vector3d& commanded_force_n() const noexcept { return force_n_; }

 private:
  friend class SimUnit;  // its hooks
  void on_configured(std::uint64_t now_ns) noexcept;
  void zero_command() noexcept { force_n_.setZero(); }
  void zero_outputs() noexcept { force_n_.setZero(); }
  void step(std::uint64_t from_ns, std::uint64_t to_ns) noexcept;
  void report(drivers::WristState& out) const noexcept;
  bool configured_once_ = false;
  WristPath path_;
  Eigen::Vector3d pos_m_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d vel_m_s_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_n_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation_ = Eigen::Quaterniond::Identity();
  std::uint64_t start_ns_ = 0;
};

/// CyberGrasp model: five pull-only actuators, each a first-order lag (sim_time_constant_s)
/// toward its commanded tension, saturated to [0, max_force_n]. deactivate() zeroes the command
/// (the tension decays); a fault drops the tension at once.
class SimCyberGrasp final
    : public SimUnit<SimCyberGrasp, drivers::FingerDevice, drivers::FingerState> {
 public:
  explicit SimCyberGrasp(drivers::ForceDeviceProfile profile, ClockNs clock = {});

  drivers::Status write(const std::array<double, 5>& tension_n) noexcept override;

 private:
  friend class SimUnit;  // its hooks
  void on_configured(std::uint64_t now_ns) noexcept;
  void zero_command() noexcept { cmd_n_.fill(0.0); }
  void zero_outputs() noexcept;
  void step(std::uint64_t from_ns, std::uint64_t to_ns) noexcept;
  void report(drivers::FingerState& out) const noexcept { out.tension_n = actual_n_; }
  std::array<double, 5> cmd_n_{};
  std::array<double, 5> actual_n_{};
};

extern template class SimUnit<SimCyberForce, drivers::WristDevice, drivers::WristState>;
extern template class SimUnit<SimCyberGrasp, drivers::FingerDevice, drivers::FingerState>;

}  // namespace hapticd::sim
