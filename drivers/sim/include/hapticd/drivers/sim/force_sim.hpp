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

/// CyberForce model: the wrist is a point mass (profile sim_mass_kg) with damping, pulled toward
/// the scripted path by the user's hand (a spring, sim_hand_stiffness_n_per_m), and pushed by
/// the commanded force (clamped to the profile). The tracked pose is kept inside the workspace.
/// So a rendered contact force pushes the simulated hand back out of the surface it presses
/// into (it settles where the hand's spring balances the contact force), as a real user's hand
/// yields to the arm; the force a tick writes acts from then until the next write.
class SimCyberForce final : public drivers::WristDevice {
 public:
  SimCyberForce(drivers::ForceDeviceProfile profile, WristPath path, ClockNs clock = {});

  drivers::Status configure() noexcept override;
  drivers::Status activate() noexcept override;
  drivers::Status deactivate() noexcept override;
  drivers::Status reset() noexcept override;
  [[nodiscard]] drivers::DeviceState state() const noexcept override { return life_.state(); }
  [[nodiscard]] const drivers::ForceDeviceProfile& profile() const noexcept override {
    return profile_;
  }
  drivers::Status read(drivers::WristState& out) noexcept override;
  drivers::Status write(const Eigen::Vector3d& force_n) noexcept override;

  /// The fixed wrist orientation read() reports (default identity). Set-up only.
  void set_orientation(const Eigen::Quaterniond& q) noexcept { orientation_ = q.normalized(); }

  /// Fault input: the unit reports a fault (e.g. e-stop); outputs go to zero until reset().
  void inject_fault() noexcept;
  /// Any thread (the device's user keeps calling read/write on its own thread): at its next
  /// read or write the unit faults as inject_fault() does, and the fault condition persists for
  /// `duration_ns`: reset() is refused (kFault) until it has passed.
  void request_fault(std::uint64_t duration_ns) noexcept;
  [[nodiscard]] const Eigen::Vector3d& commanded_force_n() const noexcept { return force_n_; }

 private:
  void take_fault_request(std::uint64_t now_ns) noexcept;
  void advance(std::uint64_t now_ns) noexcept;
  FaultRequest fault_request_;
  bool configured_once_ = false;
  drivers::ForceDeviceProfile profile_;
  WristPath path_;
  ClockNs clock_;
  drivers::Lifecycle life_;
  Eigen::Vector3d pos_m_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d vel_m_s_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_n_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation_ = Eigen::Quaterniond::Identity();
  std::uint64_t start_ns_ = 0;
  std::uint64_t last_ns_ = 0;
};

/// CyberGrasp model: five pull-only actuators, each a first-order lag (sim_time_constant_s)
/// toward its commanded tension, saturated to [0, max_force_n].
class SimCyberGrasp final : public drivers::FingerDevice {
 public:
  explicit SimCyberGrasp(drivers::ForceDeviceProfile profile, ClockNs clock = {});

  drivers::Status configure() noexcept override;
  drivers::Status activate() noexcept override;
  drivers::Status deactivate() noexcept override;
  drivers::Status reset() noexcept override;
  [[nodiscard]] drivers::DeviceState state() const noexcept override { return life_.state(); }
  [[nodiscard]] const drivers::ForceDeviceProfile& profile() const noexcept override {
    return profile_;
  }
  drivers::Status read(drivers::FingerState& out) noexcept override;
  drivers::Status write(const std::array<double, 5>& tension_n) noexcept override;
  void inject_fault() noexcept;
  /// As SimCyberForce::request_fault.
  void request_fault(std::uint64_t duration_ns) noexcept;

 private:
  void take_fault_request(std::uint64_t now_ns) noexcept;
  FaultRequest fault_request_;
  void advance(std::uint64_t now_ns) noexcept;
  drivers::ForceDeviceProfile profile_;
  ClockNs clock_;
  drivers::Lifecycle life_;
  std::array<double, 5> cmd_n_{};
  std::array<double, 5> actual_n_{};
  std::uint64_t last_ns_ = 0;
};

}  // namespace hapticd::sim
