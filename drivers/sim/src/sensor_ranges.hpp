// The anatomical ranges (degrees) the simulated glove is built from, per sensor, in one place:
// the range a random glove's span is sized for (GloveSensorModel::random_glove) and the range
// the random motion moves in (RandomMotion). Internal to drivers_sim.
#pragma once

#include "hapticd/hand_model/sensors.hpp"

namespace hapticd::sim::detail {

struct SensorRangeDeg {
  double sweep;      ///< what the sensor sweeps: a random glove's span covers this many degrees
  double motion_lo;  ///< the random motion's lowest angle
  double motion_hi;  ///< and its highest
};

constexpr SensorRangeDeg sensor_range_deg(hand::Sensor s) noexcept {
  using hand::Sensor;
  switch (s) {
    case Sensor::kThumbRotation:
      return {30.0, 0.0, 30.0};
    case Sensor::kThumbMp:
      return {45.0, 0.0, 45.0};
    case Sensor::kThumbIp:
      return {135.0, 0.0, 90.0};
    case Sensor::kThumbIndexAbduction:
      return {90.0, 0.0, 90.0};
    case Sensor::kIndexPip:
    case Sensor::kMiddlePip:
    case Sensor::kRingPip:
    case Sensor::kLittlePip:
      return {110.0, 0.0, 110.0};
    case Sensor::kMiddleIndexAbduction:
    case Sensor::kRingMiddleAbduction:
    case Sensor::kLittleRingAbduction:
      return {30.0, 0.0, 15.0};
    case Sensor::kPalmArch:
      return {25.0, 0.0, 25.0};
    case Sensor::kWristPitch:
      return {140.0, -60.0, 60.0};
    case Sensor::kWristYaw:
      return {50.0, -20.0, 30.0};
    default:
      return {90.0, 0.0, 90.0};  // MP and DIP flexion (the motion leaves DIPs to be derived)
  }
}

}  // namespace hapticd::sim::detail
