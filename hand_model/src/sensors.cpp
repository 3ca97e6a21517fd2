#include "hapticd/hand_model/sensors.hpp"

#include "hapticd/common/names.hpp"

namespace hapticd::hand {
namespace {

constexpr std::array<std::string_view, kMaxSensors> kNames = {
    "thumb_rotation",
    "thumb_mp",
    "thumb_ip",
    "thumb_index_abduction",
    "index_mp",
    "index_pip",
    "index_dip",
    "middle_mp",
    "middle_pip",
    "middle_dip",
    "middle_index_abduction",
    "ring_mp",
    "ring_pip",
    "ring_dip",
    "ring_middle_abduction",
    "little_mp",
    "little_pip",
    "little_dip",
    "little_ring_abduction",
    "palm_arch",
    "wrist_pitch",
    "wrist_yaw",
};

constexpr SensorLayout make_layout(bool with_dip) {
  SensorLayout l{};
  std::uint8_t n = 0;
  for (std::size_t i = 0; i < kMaxSensors; ++i) {
    const auto s = static_cast<Sensor>(i);
    const bool dip = s == Sensor::kIndexDip || s == Sensor::kMiddleDip || s == Sensor::kRingDip ||
                     s == Sensor::kLittleDip;
    if (dip && !with_dip) continue;
    l.order[n++] = s;
  }
  l.count = n;
  return l;
}

constexpr SensorLayout kLayout18 = make_layout(false);
constexpr SensorLayout kLayout22 = make_layout(true);
static_assert(kLayout18.count == 18 && kLayout22.count == 22);

}  // namespace

std::string_view sensor_name(Sensor s) noexcept {
  return common::name_at(kNames, s);
}

std::optional<Sensor> sensor_from_name(std::string_view name) noexcept {
  return common::from_name_at<Sensor>(kNames, name);
}

int SensorLayout::index_of(Sensor s) const noexcept {
  for (int i = 0; i < count; ++i) {
    if (order[static_cast<std::size_t>(i)] == s) return i;
  }
  return -1;
}

const SensorLayout* layout_for(int sensor_count) noexcept {
  if (sensor_count == 18) return &kLayout18;
  if (sensor_count == 22) return &kLayout22;
  return nullptr;
}

}  // namespace hapticd::hand
