// Force-device fakes for tests of the servo (daemon/src: include it with daemon/src on the include
// path): they record what the servo writes and report the health a test sets.
#pragma once

#include <Eigen/Core>
#include <array>

#include "stages.hpp"

namespace hapticd::test {

/// The finger device: records the last tensions written.
struct RecordingFingers final : daemon::FingerLink {
  daemon::DeviceStatus write_tensions(
      const std::array<double, daemon::kFingerCount>& t) noexcept override {
    tension_n = t;
    return daemon::DeviceStatus::kOk;
  }
  [[nodiscard]] daemon::DeviceHealth health() const noexcept override { return health_state; }
  void close() noexcept override {}
  daemon::DeviceHealth health_state = daemon::DeviceHealth::kOk;
  std::array<double, daemon::kFingerCount> tension_n{};
};

/// The wrist device's output side: records the last force written and answers with
/// `write_status`; a test's fake derives from it for the pose it reads.
struct RecordingWrist : daemon::WristLink {
  daemon::DeviceStatus write_force(const Eigen::Vector3d& f) noexcept override {
    force_n = f;
    return write_status;
  }
  [[nodiscard]] daemon::DeviceHealth health() const noexcept override { return health_state; }
  void close() noexcept override {}
  daemon::DeviceStatus write_status = daemon::DeviceStatus::kOk;
  daemon::DeviceHealth health_state = daemon::DeviceHealth::kOk;
  Eigen::Vector3d force_n = Eigen::Vector3d::Zero();
};

}  // namespace hapticd::test
