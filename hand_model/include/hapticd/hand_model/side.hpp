// Which hand: right or left. A left hand is a model of its own (kinematics.hpp: the right hand's
// geometry mirrored across the sagittal plane), never a right hand's pose mirrored afterwards.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace hapticd::hand {

enum class Side : std::uint8_t { kRight = 0, kLeft };

/// "right" or "left" (in configs, calibration files, the CLIs and on the wire); "unknown" for a
/// value cast from a number.
std::string_view side_name(Side s) noexcept;

/// Inverse of side_name(); nullopt for anything else (exact, case-sensitive).
std::optional<Side> side_from_name(std::string_view name) noexcept;

/// The other hand.
constexpr Side other_side(Side s) noexcept {
  return s == Side::kRight ? Side::kLeft : Side::kRight;
}

}  // namespace hapticd::hand
