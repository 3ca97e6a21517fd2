// What the force-device plug-ins of this tree share (internal to force_control/plugins): the
// message copied into the ABI's err / reason buffers, and a whole-number plugin_config item.
#pragma once

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>

#include "hapticd/common/text.hpp"

namespace hapticd::force::plugins {

/// `what` into the caller's buffer (NUL-terminated, truncated to `len`); nothing for a NULL one.
inline void put(char* buf, std::size_t len, const std::string& what) noexcept {
  if (buf == nullptr || len == 0) return;
  std::snprintf(buf, len, "%s", what.c_str());
}

/// The value of plugin_config item `item` as a whole number in lo..hi; throws naming the item.
inline std::uint32_t number(const std::string& item, std::string_view value, unsigned long long lo,
                            unsigned long long hi) {
  const auto v = hapticd::common::parse_uint(value);
  if (!v || *v < lo || *v > hi) {
    throw std::runtime_error("plugin_config item '" + item + "': must be a whole number in " +
                             std::to_string(lo) + ".." + std::to_string(hi));
  }
  return static_cast<std::uint32_t>(*v);
}

}  // namespace hapticd::force::plugins
