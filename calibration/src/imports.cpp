// Importers for calibration files of other CyberGlove software (spec devices.md).
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "calibration_ini.hpp"
#include "hapticd/calibration/calibration_file.hpp"

namespace hapticd::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Shadow Robot's joint names for the 22 sensors, in 22-sensor record order.
constexpr std::array<std::string_view, hand::kMaxSensors> kShadowNames = {
    "G_ThumbRotate",   "G_ThumbMPJ",  "G_ThumbIJ",   "G_ThumbAb",      "G_IndexMPJ",
    "G_IndexPIJ",      "G_IndexDIJ",  "G_MiddleMPJ", "G_MiddlePIJ",    "G_MiddleDIJ",
    "G_MiddleIndexAb", "G_RingMPJ",   "G_RingPIJ",   "G_RingDIJ",      "G_RingMiddleAb",
    "G_PinkieMPJ",     "G_PinkiePIJ", "G_PinkieDIJ", "G_PinkieRingAb", "G_PalmArch",
    "G_WristPitch",    "G_WristYaw",
};

struct Point {
  double raw;
  double angle_rad;
};

[[noreturn]] void fail(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

double number(const std::string& path, int line, std::string_view tok) {
  const std::string s(common::trim(tok));
  if (s.empty()) fail(path, line, "expected a number, got ''");
  const auto v = common::parse_double(s);
  if (!v) fail(path, line, "'" + s + "' is not a finite number");
  return *v;
}

// Least-squares line angle = g * raw + c through the points; residual RMS.
void fit_line(const std::string& path, int line, const std::string& what,
              const std::vector<Point>& pts, Calibration& cal, std::size_t si) {
  if (pts.size() < 2) fail(path, line, what + ": needs at least two points");
  double mx = 0.0;
  double my = 0.0;
  for (const auto& p : pts) {
    mx += p.raw;
    my += p.angle_rad;
  }
  mx /= static_cast<double>(pts.size());
  my /= static_cast<double>(pts.size());
  double sxx = 0.0;
  double sxy = 0.0;
  for (const auto& p : pts) {
    sxx += (p.raw - mx) * (p.raw - mx);
    sxy += (p.raw - mx) * (p.angle_rad - my);
  }
  if (!(sxx > 1e-9)) fail(path, line, what + ": all points have the same raw value");
  const double g = sxy / sxx;
  if (!(std::abs(g) > 1e-12) || std::abs(g) > 0.5) {
    fail(path, line, what + ": gain " + std::to_string(g) + " rad per count is not plausible");
  }
  const double c = my - g * mx;
  double ss = 0.0;
  for (const auto& p : pts) {
    const double r = g * p.raw + c - p.angle_rad;
    ss += r * r;
  }
  cal.gain_rad_per_count[si] = g;
  cal.offset_counts[si] = -c / g;
  cal.residual_rad[si] = std::sqrt(ss / static_cast<double>(pts.size()));
  cal.source[si] = SensorSource::kFitted;
}

// Parses "[a, b]" at the start of s; returns the rest after it.
std::string_view pair_at(const std::string& path, int line, std::string_view s, Point& p) {
  s = common::trim(s);
  if (s.empty() || s.front() != '[') fail(path, line, "expected '[normalised_raw, degrees]'");
  const std::size_t close = s.find(']');
  if (close == std::string_view::npos) fail(path, line, "unclosed '['");
  const std::string_view inner = s.substr(1, close - 1);
  const std::size_t comma = inner.find(',');
  if (comma == std::string_view::npos || inner.find(',', comma + 1) != std::string_view::npos) {
    fail(path, line, "expected two numbers in '[" + std::string(inner) + "]'");
  }
  const double x = number(path, line, inner.substr(0, comma));
  const double deg = number(path, line, inner.substr(comma + 1));
  if (x < -0.5 || x > 1.5)
    fail(path, line, "normalised raw " + std::to_string(x) + " outside 0..1");
  if (std::abs(deg) > 360.0) fail(path, line, "angle " + std::to_string(deg) + " degrees");
  p.raw = 1.0 + 254.0 * x;
  p.angle_rad = deg * kDeg;
  return s.substr(close + 1);
}

std::size_t shadow_index(const std::string& path, int line, std::string_view name) {
  for (std::size_t i = 0; i < kShadowNames.size(); ++i) {
    if (kShadowNames[i] == name) return i;
  }
  fail(path, line, "unknown joint '" + std::string(name) + "'");
}

std::string_view strip_comment(std::string_view s) {
  const std::size_t h = s.find('#');
  return h == std::string_view::npos ? s : s.substr(0, h);
}

}  // namespace

Calibration import_shadow_yaml(const std::string& path, const GloveProfile& glove,
                               int sensor_count) {
  const std::string text = common::read_text_file(path, detail::kMaxFileBytes);
  if (!text.empty() && text.back() != '\n') fail(path, 0, "last line has no newline (truncated?)");
  Calibration cal = glove.factory(sensor_count, 8);
  const hand::SensorLayout* layout = hand::layout_for(sensor_count);
  cal.meta.method = "import-shadow";
  cal.meta.profile = "imported";

  std::array<bool, hand::kMaxSensors> seen{};
  int current = -1;  // block form: sensor being read
  int current_line = 0;
  std::vector<Point> pts;
  bool top_key_seen = false;
  int fitted = 0;
  auto flush = [&](int line) {
    if (current < 0) return;
    fit_line(path, current_line, std::string(kShadowNames[static_cast<std::size_t>(current)]), pts,
             cal, static_cast<std::size_t>(current));
    ++fitted;
    current = -1;
    pts.clear();
    (void)line;
  };
  auto claim = [&](int line, std::string_view name) -> std::size_t {
    const std::size_t si = shadow_index(path, line, name);
    if (!layout->has(static_cast<hand::Sensor>(si))) {
      fail(path, line,
           "joint '" + std::string(name) + "' is not on a " + std::to_string(sensor_count) +
               "-sensor glove");
    }
    if (seen[si]) fail(path, line, "joint '" + std::string(name) + "' listed twice");
    seen[si] = true;
    return si;
  };

  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw_line(text.data() + pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (raw_line.size() > detail::kMaxLineBytes) fail(path, line_no, "line too long");
    for (char ch : raw_line) {
      const auto u = static_cast<unsigned char>(ch);
      if ((u < 0x20 && ch != '\t' && ch != '\r') || u == 0x7f) fail(path, line_no, "control byte");
    }
    std::string_view s = common::trim(strip_comment(raw_line));
    if (s.empty() || s == "---") continue;
    if (s.starts_with("- name:")) {
      flush(line_no);
      const std::string_view name = common::trim(s.substr(7));
      current = static_cast<int>(claim(line_no, name));
      current_line = line_no;
      continue;
    }
    if (s == "calibration:" && current >= 0) continue;
    const bool starts_point = s.starts_with("- [") && s.size() > 3 &&
                              !((s[3] >= 'A' && s[3] <= 'Z') || (s[3] >= 'a' && s[3] <= 'z'));
    if (starts_point) {
      if (current < 0) fail(path, line_no, "a point outside a '- name:' joint");
      Point p{};
      const std::string_view rest = pair_at(path, line_no, s.substr(2), p);
      if (!common::trim(rest).empty()) fail(path, line_no, "unexpected text after the point");
      pts.push_back(p);
      continue;
    }
    if (s.starts_with("- [")) {
      // Flow form: - [G_Name, [[x, deg], [x, deg], ...]]
      flush(line_no);
      std::string_view body = s.substr(3);
      const std::size_t comma = body.find(',');
      if (comma == std::string_view::npos)
        fail(path, line_no, "expected '- [G_Joint, [[x, deg], ...]]'");
      const std::size_t si = claim(line_no, common::trim(body.substr(0, comma)));
      body = common::trim(body.substr(comma + 1));
      if (body.empty() || body.front() != '[') fail(path, line_no, "expected '[[x, deg], ...]'");
      body.remove_prefix(1);
      std::vector<Point> flow;
      while (true) {
        Point p{};
        body = common::trim(pair_at(path, line_no, body, p));
        flow.push_back(p);
        if (!body.empty() && body.front() == ',') {
          body.remove_prefix(1);
          continue;
        }
        break;
      }
      if (body != "]]") fail(path, line_no, "expected ']]' at the end of the joint");
      fit_line(path, line_no, std::string(kShadowNames[si]), flow, cal, si);
      ++fitted;
      continue;
    }
    if (!top_key_seen && current < 0 && fitted == 0 && s.back() == ':' &&
        s.find(' ') == std::string_view::npos) {
      top_key_seen = true;  // e.g. "cyberglove_calibration:"
      continue;
    }
    fail(path, line_no, "unexpected '" + std::string(s) + "'");
  }
  flush(line_no);
  if (fitted == 0) fail(path, line_no, "no joints");
  return cal;
}

std::string format_shadow_yaml(const Calibration& cal, const GloveProfile& glove) {
  if (cal.bits != 8) {
    throw std::invalid_argument(
        "shadow-yaml holds 8-bit records (normalised raw (raw - 1) / 254); this calibration is " +
        std::to_string(cal.bits) + "-bit");
  }
  const hand::SensorLayout* layout = hand::layout_for(cal.sensor_count);
  if (layout == nullptr) {
    throw std::invalid_argument("calibration has " + std::to_string(cal.sensor_count) +
                                " sensors (18 or 22)");
  }
  std::string out = "# hapticd calibration";
  if (!cal.meta.user.empty()) out += " of " + cal.meta.user;
  if (!cal.meta.hand.empty()) out += ", " + cal.meta.hand + " hand";
  if (!cal.meta.glove.empty()) out += ", glove " + cal.meta.glove;
  out += "\n# per joint: [normalised raw = (raw - 1) / 254, degrees]\ncyberglove_calibration:\n";
  int written = 0;
  char buf[160];
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    const auto s = static_cast<hand::Sensor>(i);
    if (!layout->has(s) || cal.source[i] != SensorSource::kFitted) continue;
    const double g = cal.gain_rad_per_count[i];
    if (!std::isfinite(g) || g == 0.0 || !std::isfinite(cal.offset_counts[i])) {
      throw std::invalid_argument("sensor " + std::string(kShadowNames[i]) +
                                  ": gain or offset not finite / zero");
    }
    out += "  - name: " + std::string(kShadowNames[i]) + "\n    calibration:\n";
    for (const double a : {glove.sensors[i].range_lo_rad, glove.sensors[i].range_hi_rad}) {
      const double raw = cal.offset_counts[i] + a / g;
      std::snprintf(buf, sizeof buf, "      - [%.9g, %.9g]\n", (raw - 1.0) / 254.0, a / kDeg);
      out += buf;
    }
    ++written;
  }
  if (written == 0) throw std::invalid_argument("no fitted sensor to export");
  return out;
}

Calibration import_asr_cal(const std::string& path, const GloveProfile& glove) {
  const std::string text = common::read_text_file(path, 64 * 1024);
  if (!text.empty() && text.back() != '\n') fail(path, 0, "last line has no newline (truncated?)");
  Calibration cal = glove.factory(22, 8);
  cal.meta.method = "import-asr";
  cal.meta.profile = "imported";
  int line_no = 0;
  std::size_t sensor = 0;
  std::size_t pos = 0;
  std::vector<std::array<Point, 2>> rows;
  bool twelve_bit = false;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view line = common::trim(std::string_view(text).substr(pos, nl - pos));
    pos = nl + 1;
    ++line_no;
    if (line.empty()) continue;
    if (sensor >= hand::kMaxSensors) fail(path, line_no, "more than 22 sensor lines");
    const auto parts = common::split_ws(line);
    if (parts.size() != 2) fail(path, line_no, "expected 'angle_rad:raw angle_rad:raw'");
    std::array<Point, 2> row{};
    for (std::size_t k = 0; k < 2; ++k) {
      const std::size_t colon = parts[k].find(':');
      if (colon == std::string_view::npos) fail(path, line_no, "expected 'angle_rad:raw'");
      row[k].angle_rad = number(path, line_no, parts[k].substr(0, colon));
      row[k].raw = number(path, line_no, parts[k].substr(colon + 1));
      if (std::abs(row[k].angle_rad) > 2.0 * std::numbers::pi) {
        fail(path, line_no, "angle beyond 2 pi radians");
      }
      if (row[k].raw < 0.0 || row[k].raw > 4095.0) fail(path, line_no, "raw outside 0..4095");
      twelve_bit = twelve_bit || row[k].raw > 255.0;
    }
    if (row[0].raw == row[1].raw) fail(path, line_no, "both points have the same raw value");
    rows.push_back(row);
    ++sensor;
  }
  if (sensor != hand::kMaxSensors) {
    fail(path, line_no, "expected 22 sensor lines, found " + std::to_string(sensor));
  }
  if (twelve_bit) {
    cal = glove.factory(22, 12);
    cal.meta.method = "import-asr";
    cal.meta.profile = "imported";
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& [a, b] = rows[i];
    const double g = (b.angle_rad - a.angle_rad) / (b.raw - a.raw);
    if (g == 0.0) {
      // Both angles equal: keep the factory default for this sensor.
      continue;
    }
    cal.gain_rad_per_count[i] = g;
    cal.offset_counts[i] = a.raw - a.angle_rad / g;
    cal.residual_rad[i] = 0.0;
    cal.source[i] = SensorSource::kFitted;
  }
  return cal;
}

}  // namespace hapticd::calib
