#include "hapticd/calibration/profiles.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "calibration_ini.hpp"

namespace hapticd::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double number(const IniFile& f, const IniSection& s, std::string_view key, double lo, double hi) {
  const IniEntry& e = f.require(s, key);
  const double v = f.to_double(e);
  if (v < lo || v > hi) {
    f.fail(e, "out of range " + std::to_string(lo) + " .. " + std::to_string(hi));
  }
  return v;
}

const std::string& text(const IniFile& f, const IniSection& s, std::string_view key) {
  const IniEntry& e = f.require(s, key);
  if (e.value.empty()) f.fail(e, "empty");
  return e.value;
}

// "lo hi" in degrees.
void range_deg(const IniFile& f, const IniEntry& e, double& lo, double& hi) {
  const auto parts = common::split_ws(e.value);
  if (parts.size() != 2) f.fail(e, "expected two numbers 'low high' (degrees)");
  IniEntry a = e;
  a.value = std::string(parts[0]);
  IniEntry b = e;
  b.value = std::string(parts[1]);
  lo = f.to_double(a);
  hi = f.to_double(b);
  if (!(lo < hi) || lo < -180.0 || hi > 180.0) f.fail(e, "need -180 <= low < high <= 180");
}

/// The profile file at `path` read into a P with its `path` set: the calibration files' reader
/// options, `read(f, p)` takes the keys it knows, and any key left over is an error (every
/// profile file is strict).
template <class P>
P read_profile(const std::string& path, void (*read)(const IniFile&, P&)) {
  const IniFile f = IniFile::load(path, detail::kIniOptions);
  P p;
  p.path = path;
  read(f, p);
  f.reject_unused();
  return p;
}

}  // namespace

CaptureSettings CaptureSettings::scaled(int bits) const noexcept {
  CaptureSettings c = *this;
  const double k = GloveProfile::counts_scale(bits);
  c.still_spread_counts *= k;
  c.moved_spread_counts *= k;
  return c;
}

Calibration GloveProfile::factory(int sensor_count, int bits) const {
  if (hand::layout_for(sensor_count) == nullptr) {
    throw std::invalid_argument("sensor count " + std::to_string(sensor_count) +
                                ": a glove has 18 or 22 sensors");
  }
  if (bits != 8 && bits != 12) {
    throw std::invalid_argument("record resolution " + std::to_string(bits) +
                                " bits: expected 8 or 12");
  }
  Calibration c;
  c.sensor_count = sensor_count;
  c.bits = bits;
  c.dip_per_pip = dip_per_pip;
  const double k = counts_scale(bits);
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    c.gain_rad_per_count[i] = sensors[i].gain_rad_per_count / k;
    c.offset_counts[i] = sensors[i].offset_counts * k;
    c.source[i] = SensorSource::kDefault;
  }
  c.meta.method = "factory";
  c.meta.profile = name;
  return c;
}

namespace {

void read_glove_profile(const IniFile& f, GloveProfile& g) {
  const IniSection& glove = f.require_section("glove");
  g.name = text(f, glove, "name");
  g.dip_per_pip = number(f, glove, "dip_per_pip", 0.0, 1.5);

  const IniSection& db = f.require_section("deadband");
  g.deadband_half_width_counts =
      static_cast<int>(f.to_int(f.require(db, "half_width_counts"), 0, 16));

  const IniSection& cap = f.require_section("capture");
  g.capture.window_s = number(f, cap, "window_s", 0.05, 10.0);
  g.capture.still_spread_counts = number(f, cap, "still_spread_counts", 0.0, 255.0);
  g.capture.moved_spread_counts = number(f, cap, "moved_spread_counts", 0.0, 255.0);
  g.capture.capture_s = number(f, cap, "capture_s", 0.05, 30.0);
  g.capture.timeout_s = number(f, cap, "timeout_s", 0.1, 600.0);
  g.capture.trim_fraction = number(f, cap, "trim_fraction", 0.0, 0.5);
  if (g.capture.moved_spread_counts < g.capture.still_spread_counts) {
    f.fail(f.require(cap, "moved_spread_counts"), "must be at least still_spread_counts");
  }

  const IniSection& val = f.require_section("validation");
  g.min_span_counts = number(f, val, "min_span_counts", 0.0, 255.0);
  g.gain_ratio_min = number(f, val, "gain_ratio_min", 0.0, 1.0);
  g.gain_ratio_max = number(f, val, "gain_ratio_max", 1.0, 100.0);
  g.gain_prior_sd_ratio = number(f, val, "gain_prior_sd_ratio", 0.01, 100.0);
  g.outlier_sd = number(f, val, "outlier_sd", 1.0, 100.0);

  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    const auto s = static_cast<hand::Sensor>(i);
    const std::string sec_name = "sensor." + std::string(hand::sensor_name(s));
    const IniSection& sec = f.require_section(sec_name);
    SensorProfile& sp = g.sensors[i];
    sp.say = text(f, sec, "say");
    const double gain_deg = number(f, sec, "gain_deg_per_count", -20.0, 20.0);
    if (gain_deg == 0.0) f.fail(f.require(sec, "gain_deg_per_count"), "zero gain");
    sp.gain_rad_per_count = gain_deg * kDeg;
    sp.offset_counts = number(f, sec, "offset_counts", -255.0, 510.0);
    double lo = 0.0;
    double hi = 0.0;
    range_deg(f, f.require(sec, "range_deg"), lo, hi);
    sp.range_lo_rad = lo * kDeg;
    sp.range_hi_rad = hi * kDeg;
  }
}

}  // namespace

GloveProfile load_glove_profile(const std::string& path) {
  return read_profile<GloveProfile>(path, read_glove_profile);
}

const PoseTarget* Pose::target(hand::Sensor s) const noexcept {
  for (const auto& t : targets) {
    if (t.sensor == s) return &t;
  }
  return nullptr;
}

const Pose* PoseProfile::find(std::string_view id) const noexcept {
  for (const auto& p : poses) {
    if (p.id == id) return &p;
  }
  return nullptr;
}

namespace {

// "value" or "value +- sd", degrees.
void parse_target(const IniFile& f, const IniEntry& e, double default_sd_deg, PoseTarget& t) {
  const auto parts = common::split_ws(e.value);
  double v = 0.0;
  double sd = default_sd_deg;
  IniEntry tmp = e;
  if (parts.size() == 1 || (parts.size() == 3 && parts[1] == "+-")) {
    tmp.value = std::string(parts[0]);
    v = f.to_double(tmp);
    if (parts.size() == 3) {
      tmp.value = std::string(parts[2]);
      sd = f.to_double(tmp);
    }
  } else {
    f.fail(e, "expected 'degrees' or 'degrees +- sd_degrees'");
  }
  if (v < -180.0 || v > 180.0) f.fail(e, "target outside -180 .. 180 degrees");
  if (!(sd > 0.0) || sd > 90.0) f.fail(e, "sd must be in (0, 90] degrees");
  t.angle_rad = v * kDeg;
  t.sd_rad = sd * kDeg;
}

void read_pose_profile(const IniFile& f, PoseProfile& p) {
  const IniSection& prof = f.require_section("profile");
  p.name = text(f, prof, "name");
  p.title = text(f, prof, "title");
  const double default_sd_deg = number(f, prof, "default_sd_deg", 0.1, 90.0);
  const IniEntry& poses = f.require(prof, "poses");
  const auto ids = common::split_ws(poses.value);
  if (ids.empty()) f.fail(poses, "no poses");
  for (const auto id : ids) {
    for (const auto& q : p.poses) {
      if (q.id == id) f.fail(poses, "pose '" + std::string(id) + "' listed twice");
    }
    const std::string sec_name = "pose." + std::string(id);
    const IniSection* sec = f.find_section(sec_name);
    if (sec == nullptr) f.fail(poses, "no section [" + sec_name + "]");
    Pose pose;
    pose.id = std::string(id);
    pose.name = text(f, *sec, "name");
    pose.say = text(f, *sec, "say");
    for (const bool primary : {true, false}) {
      const IniSection* ts = f.find_section(sec_name + (primary ? ".targets" : ".implied"));
      if (ts == nullptr) continue;
      for (const auto& e : ts->entries) {
        e.used = true;
        const auto s = hand::sensor_from_name(e.key);
        if (!s) f.fail(e, "unknown sensor name");
        if (pose.target(*s) != nullptr) {
          f.fail(e, "sensor has a target twice in pose " + pose.id);
        }
        PoseTarget t;
        t.sensor = *s;
        t.primary = primary;
        parse_target(f, e, default_sd_deg, t);
        pose.targets.push_back(t);
      }
    }
    p.poses.push_back(std::move(pose));
  }
}

}  // namespace

PoseProfile load_pose_profile(const std::string& path) {
  return read_profile<PoseProfile>(path, read_pose_profile);
}

}  // namespace hapticd::calib
