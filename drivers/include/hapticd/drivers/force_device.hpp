// Force devices: the wrist device (CyberForce-like) and the finger device (CyberGrasp-like).
//
// The daemon reaches a force device through a plug-in (the C ABI of
// hapticd/force_control/force_device_abi.h, docs/FORCE_DEVICES.md): the simulators implement
// these interfaces and are served by the `sim` plug-in; a real unit's plug-in may implement them
// too, constructed from the same ForceDeviceProfile. See docs/DRIVERS.md, "Force devices".
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>

#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/status.hpp"

namespace hapticd::drivers {

/// Wrist state as tracked by the arm, world frame.
struct WristState {
  std::uint64_t host_time_ns = 0;                        ///< CLOCK_MONOTONIC of the reading
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  ///< wrist position, world frame
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< wrist in world
  Eigen::Vector3d velocity_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d applied_force_n = Eigen::Vector3d::Zero();  ///< force the device is applying
};

/// Finger device state: the tension each actuator applies now.
struct FingerState {
  std::uint64_t host_time_ns = 0;
  std::array<double, 5> tension_n{};  ///< thumb, index, middle, ring, little; >= 0
};

/// Common lifecycle of force devices. On deactivate(), fault or error the output is zero force.
class ForceDevice {
 public:
  virtual ~ForceDevice() = default;
  /// unconfigured -> inactive: communication up, state readable.
  virtual Status configure() noexcept = 0;
  /// inactive -> active: commands accepted.
  virtual Status activate() noexcept = 0;
  /// active -> inactive: output set to zero force first.
  virtual Status deactivate() noexcept = 0;
  /// error -> unconfigured, when the fault has cleared.
  virtual Status reset() noexcept = 0;
  [[nodiscard]] virtual DeviceState state() const noexcept = 0;
  [[nodiscard]] virtual const ForceDeviceProfile& profile() const noexcept = 0;
};

/// 6-DOF pose in, 3-DOF force out (newtons, world frame).
class WristDevice : public ForceDevice {
 public:
  /// Latest state. kOk, or kNotActive when unconfigured, kFault in the error state.
  virtual Status read(WristState& out) noexcept = 0;
  /// Command a force. Refused (kInvalidArgument, output set to zero) when not finite; clamped to
  /// the profile's max force norm and actuated axes; kNotActive unless active.
  virtual Status write(const Eigen::Vector3d& force_n) noexcept = 0;
};

/// Five pull-only tensions out (newtons, >= 0).
class FingerDevice : public ForceDevice {
 public:
  virtual Status read(FingerState& out) noexcept = 0;
  /// Refused (all zero) when any value is not finite; negatives clamped to 0, values above the
  /// profile's max_force_n clamped to it; kNotActive unless active.
  virtual Status write(const std::array<double, 5>& tension_n) noexcept = 0;
};

/// Clamp helpers shared by devices and adapters (noexcept, no allocation). Return true when
/// they had to limit the value.
bool clamp_wrist_force(const ForceDeviceProfile& p, Eigen::Vector3d& force_n) noexcept;
bool clamp_finger_tensions(const ForceDeviceProfile& p, std::array<double, 5>& tension_n) noexcept;

}  // namespace hapticd::drivers
