// The hand state the servo thread produces each tick and hands to the publisher (plain data).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>

#include "stages.hpp"

namespace hapticd::daemon {

struct HandStateRecord {
  std::uint64_t seq = 0;             ///< tick counter
  std::uint64_t glove_seq = 0;       ///< record the angles come from
  std::uint64_t sample_time_ns = 0;  ///< arrival of that record (CLOCK_MONOTONIC)
  std::uint64_t tick_time_ns = 0;    ///< start of this tick (CLOCK_MONOTONIC)
  bool stale = true;                 ///< no fresh glove record, or a device in error
  bool calibrated = false;           ///< angles come from a loaded calibration
  std::uint8_t sensor_count = 0;
  hand::RawCounts raw{};              ///< the record's raw counts (record order)
  hand::SensorAngles measured_rad{};  ///< calibrated, before projection (Sensor order)
  HandOutput hand;                    ///< projection, joints, capsules, fingertips
  /// The wrist pose that posed the hand (world frame; identity without a wrist device).
  Eigen::Vector3d wrist_position_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond wrist_orientation = Eigen::Quaterniond::Identity();
  TouchOutput touch;
  ForceOutput force;
};

/// Where the servo thread puts the hand state: the publish ring of the DDS layer.
class StateSink {
 public:
  virtual ~StateSink() = default;
  /// Never blocks: a full ring drops the record.
  virtual void push(const HandStateRecord& state) noexcept = 0;
};

}  // namespace hapticd::daemon
