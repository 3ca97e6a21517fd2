// The text of the soak's report and of its notes: printf formats, written into a std::string.
#pragma once

#include <cstdint>
#include <string>

namespace hapticd::soak {

/// `fmt` with its arguments, as printf formats them, whatever the length.
[[nodiscard]] std::string printf_text(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

/// A counter as printf's %llu takes it (std::uint64_t is unsigned long on this platform).
[[nodiscard]] constexpr unsigned long long ull(std::uint64_t n) noexcept {
  return n;
}

}  // namespace hapticd::soak
