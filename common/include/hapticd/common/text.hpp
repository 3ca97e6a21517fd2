// Text helpers for set-up code: trimming, splitting, the one number parser, bounded file reads.
//
// Numbers are parsed with std::from_chars: the whole text must be the number (no trailing text,
// no leading blanks once trimmed), decimal only (no hex floats, no "0x"), independent of the
// locale, and a double must be finite. One leading '+' is accepted, as strtod did.
#pragma once

#include <cstddef>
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

/// The whole of a (small) file; throws std::runtime_error "path: cannot open: reason", "path:
/// read error" or "path: file larger than N bytes".
[[nodiscard]] std::string read_text_file(const std::string& path, std::size_t max_bytes);

}  // namespace hapticd::common
