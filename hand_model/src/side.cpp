#include "hapticd/hand_model/side.hpp"

#include <array>

#include "hapticd/common/names.hpp"

namespace hapticd::hand {
namespace {

constexpr std::array<common::Named<Side>, 2> kSideNames = {{
    {Side::kRight, "right"},
    {Side::kLeft, "left"},
}};
static_assert(common::names_each(kSideNames, Side::kLeft));

}  // namespace

std::string_view side_name(Side s) noexcept {
  return common::name_of(kSideNames, s);
}

std::optional<Side> side_from_name(std::string_view name) noexcept {
  return common::from_name(kSideNames, name);
}

}  // namespace hapticd::hand
