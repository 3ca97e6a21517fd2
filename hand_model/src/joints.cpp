#include "hapticd/hand_model/joints.hpp"

#include <cmath>

#include "hapticd/common/names.hpp"

namespace hapticd::hand {
namespace {

constexpr std::array<std::string_view, kJointCount> kNames = {
    "thumb_tm_rotation",   "thumb_mp_flexion",  "thumb_ip_flexion",   "thumb_index_abduction",
    "index_mp_abduction",  "index_mp_flexion",  "index_pip_flexion",  "index_dip_flexion",
    "middle_mp_abduction", "middle_mp_flexion", "middle_pip_flexion", "middle_dip_flexion",
    "ring_mp_abduction",   "ring_mp_flexion",   "ring_pip_flexion",   "ring_dip_flexion",
    "little_mp_abduction", "little_mp_flexion", "little_pip_flexion", "little_dip_flexion",
    "palm_arch",           "wrist_pitch",       "wrist_yaw",
};

constexpr JointSource one(Sensor s) {
  return JointSource{1, {s, s}, {1.0, 0.0}};
}

constexpr std::array<JointSource, kJointCount> make_sources() {
  std::array<JointSource, kJointCount> t{};
  auto at = [&t](Joint j) -> JointSource& { return t[static_cast<std::size_t>(j)]; };
  at(Joint::kThumbTmRotation) = one(Sensor::kThumbRotation);
  at(Joint::kThumbMpFlexion) = one(Sensor::kThumbMp);
  at(Joint::kThumbIpFlexion) = one(Sensor::kThumbIp);
  at(Joint::kThumbIndexAbduction) = one(Sensor::kThumbIndexAbduction);
  at(Joint::kIndexMpAbduction) = one(Sensor::kMiddleIndexAbduction);
  at(Joint::kIndexMpFlexion) = one(Sensor::kIndexMp);
  at(Joint::kIndexPipFlexion) = one(Sensor::kIndexPip);
  at(Joint::kIndexDipFlexion) = one(Sensor::kIndexDip);
  at(Joint::kMiddleMpAbduction) = JointSource{};
  at(Joint::kMiddleMpFlexion) = one(Sensor::kMiddleMp);
  at(Joint::kMiddlePipFlexion) = one(Sensor::kMiddlePip);
  at(Joint::kMiddleDipFlexion) = one(Sensor::kMiddleDip);
  at(Joint::kRingMpAbduction) = one(Sensor::kRingMiddleAbduction);
  at(Joint::kRingMpFlexion) = one(Sensor::kRingMp);
  at(Joint::kRingPipFlexion) = one(Sensor::kRingPip);
  at(Joint::kRingDipFlexion) = one(Sensor::kRingDip);
  at(Joint::kLittleMpAbduction) =
      JointSource{2, {Sensor::kRingMiddleAbduction, Sensor::kLittleRingAbduction}, {1.0, 1.0}};
  at(Joint::kLittleMpFlexion) = one(Sensor::kLittleMp);
  at(Joint::kLittlePipFlexion) = one(Sensor::kLittlePip);
  at(Joint::kLittleDipFlexion) = one(Sensor::kLittleDip);
  at(Joint::kPalmArch) = one(Sensor::kPalmArch);
  at(Joint::kWristPitch) = one(Sensor::kWristPitch);
  at(Joint::kWristYaw) = one(Sensor::kWristYaw);
  return t;
}

constexpr std::array<JointSource, kJointCount> kSources = make_sources();

constexpr std::array<std::array<Sensor, 2>, 4> kPipDip = {{
    {Sensor::kIndexPip, Sensor::kIndexDip},
    {Sensor::kMiddlePip, Sensor::kMiddleDip},
    {Sensor::kRingPip, Sensor::kRingDip},
    {Sensor::kLittlePip, Sensor::kLittleDip},
}};

}  // namespace

std::string_view joint_name(Joint j) noexcept {
  return common::name_at(kNames, j);
}

std::optional<Joint> joint_from_name(std::string_view name) noexcept {
  return common::from_name_at<Joint>(kNames, name);
}

JointSource joint_source(Joint j) noexcept {
  const auto i = static_cast<std::size_t>(j);
  return i < kSources.size() ? kSources[i] : JointSource{};
}

void joints_from_sensor_angles(const SensorAngles& sensors, JointAngles& joints) noexcept {
  for (std::size_t j = 0; j < kJointCount; ++j) {
    const JointSource& src = kSources[j];
    double v = 0.0;
    for (std::uint8_t t = 0; t < src.terms; ++t)
      v += src.coeff[t] * sensors[static_cast<std::size_t>(src.sensor[t])];
    joints[j] = v;
  }
}

bool derive_missing_dips(int sensor_count, SensorAngles& angles, double dip_per_pip) noexcept {
  if (sensor_count != 18 && sensor_count != 22) return false;
  if (!std::isfinite(dip_per_pip) || dip_per_pip < 0.0) return false;
  if (sensor_count == 22) return true;
  for (const auto& [pip, dip] : kPipDip)
    angles[static_cast<std::size_t>(dip)] = dip_per_pip * angles[static_cast<std::size_t>(pip)];
  return true;
}

}  // namespace hapticd::hand
