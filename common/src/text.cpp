#include "hapticd/common/text.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace hapticd::common {
namespace {

// from_chars takes no '+'; strtod did, and some shipped files may carry one.
std::string_view number_text(std::string_view text) noexcept {
  text = trim(text);
  if (text.size() > 1 && text.front() == '+' && text[1] != '-' && text[1] != '+') {
    text.remove_prefix(1);
  }
  return text;
}

}  // namespace

std::string_view trim(std::string_view s) noexcept {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string_view> split_ws(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t'))
      ++i;
    const std::size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t')
      ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

std::vector<std::string_view> split_trimmed(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  while (true) {
    const auto at = s.find(sep);
    out.push_back(trim(s.substr(0, at)));
    if (at == std::string_view::npos) break;
    s.remove_prefix(at + 1);
  }
  return out;
}

std::optional<double> parse_double(std::string_view text) noexcept {
  text = number_text(text);
  if (text.empty()) return std::nullopt;
  double v = 0.0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, v, std::chars_format::general);
  if (ec != std::errc() || p != end || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<long long> parse_int(std::string_view text) noexcept {
  text = number_text(text);
  if (text.empty()) return std::nullopt;
  long long v = 0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, v, 10);
  if (ec != std::errc() || p != end) return std::nullopt;
  return v;
}

std::optional<unsigned long long> parse_uint(std::string_view text) noexcept {
  text = number_text(text);
  if (text.empty() || text.front() == '-') return std::nullopt;
  unsigned long long v = 0;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, v, 10);
  if (ec != std::errc() || p != end) return std::nullopt;
  return v;
}

std::string read_text_file(const std::string& path, std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  std::string text;
  char buf[4096];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    text.append(buf, static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_bytes) {
      throw std::runtime_error(path + ": file larger than " + std::to_string(max_bytes) + " bytes");
    }
  }
  if (in.bad()) throw std::runtime_error(path + ": read error");
  return text;
}

std::string utc_text(std::time_t t, UtcStyle style) {
  std::tm tm{};
  if (::gmtime_r(&t, &tm) == nullptr) return {};
  const long year = 1900L + tm.tm_year;
  if (year < 0 || year > 9999) return {};
  const char sep = style == UtcStyle::kFolderName ? '-' : ':';
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%04ld-%02d-%02dT%02d%c%02d%c%02d%s", year,
                              tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, sep, tm.tm_min, sep, tm.tm_sec,
                              style == UtcStyle::kIso8601NoZone ? "" : "Z");
  return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
}

}  // namespace hapticd::common
