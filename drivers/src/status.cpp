#include "hapticd/drivers/status.hpp"

#include <array>

#include "hapticd/common/names.hpp"

namespace hapticd::drivers {
namespace {

// Index-ordered: position i names the enumerator numbered i (status.hpp numbers both from 0).
constexpr std::array<std::string_view, 9> kStatusNames = {
    "ok",         "timeout",          "disconnected", "protocol_error", "device_error",
    "not_active", "invalid_argument", "fault",        "io_error",
};
static_assert(kStatusNames.size() == static_cast<std::size_t>(Status::kIoError) + 1);

constexpr std::array<std::string_view, 4> kDeviceStateNames = {
    "unconfigured",
    "inactive",
    "active",
    "error",
};
static_assert(kDeviceStateNames.size() == static_cast<std::size_t>(DeviceState::kError) + 1);

}  // namespace

std::string_view status_name(Status s) noexcept {
  return common::name_at(kStatusNames, s);
}

std::string_view device_state_name(DeviceState s) noexcept {
  return common::name_at(kDeviceStateNames, s);
}

}  // namespace hapticd::drivers
