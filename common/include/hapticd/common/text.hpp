// Text helpers for set-up code: trimming, splitting, the one number parser, bounded file reads.
//
// Numbers are parsed with std::from_chars: the whole text must be the number (no trailing text,
// no leading blanks once trimmed), decimal only (no hex floats, no "0x"), independent of the
// locale, and a double must be finite. One leading '+' is accepted, as strtod did.
#pragma once

#include <cstddef>
#include <ctime>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hapticd::common {

/// s without leading and trailing spaces, tabs, CR and LF.
[[nodiscard]] std::string_view trim(std::string_view s) noexcept;

/// Splits on runs of spaces and tabs; no empty pieces.
[[nodiscard]] std::vector<std::string_view> split_ws(std::string_view s);

/// Splits on `sep`, each piece trimmed; "a, b," gives {"a", "b", ""}.
[[nodiscard]] std::vector<std::string_view> split_trimmed(std::string_view s, char sep);

/// A finite decimal number that is the whole of `text` (trimmed first); nullopt otherwise.
[[nodiscard]] std::optional<double> parse_double(std::string_view text) noexcept;

/// A decimal integer that is the whole of `text` (trimmed first) and fits; nullopt otherwise.
[[nodiscard]] std::optional<long long> parse_int(std::string_view text) noexcept;

/// Like parse_int, for values that must not be negative (no '-').
[[nodiscard]] std::optional<unsigned long long> parse_uint(std::string_view text) noexcept;

/// How utc_text writes an instant (all UTC, to the second).
enum class UtcStyle {
  kIso8601,        ///< 2026-12-17T11:35:02Z: reports, calibrations, JSON
  kIso8601NoZone,  ///< 2026-12-17T11:35:02: DDS Security permissions' validity (UTC by the spec)
  kFolderName,     ///< 2026-12-17T11-35-02Z: no colons, a folder name every tool takes
};

/// `t` (seconds since the epoch) in UTC as `style` says; "" when `t` has no calendar time in UTC
/// or its year is not 0000-9999. The one UTC formatter: reports' and calibrations' stamps,
/// session folder names, certificates.
[[nodiscard]] std::string utc_text(std::time_t t, UtcStyle style);

/// The whole of a (small) file; throws std::runtime_error "path: cannot open: reason", "path:
/// read error" or "path: file larger than N bytes".
[[nodiscard]] std::string read_text_file(const std::string& path, std::size_t max_bytes);

}  // namespace hapticd::common
