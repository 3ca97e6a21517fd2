#include "hapticd/calibration/calibration_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <stdexcept>

#include "calibration_ini.hpp"

namespace hapticd::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kFormat = 1;

bool clean_text(std::string_view s) {
  if (s.empty() || s.size() > 256) return false;
  if (s.front() == ' ' || s.back() == ' ' || s.front() == '\t' || s.back() == '\t') return false;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) return false;
  }
  return true;
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Largest plausible |gain|: half a radian per 8-bit count is already absurd.
double max_abs_gain(int bits) {
  return bits == 12 ? 0.5 / 16.0 : 0.5;
}

void check_meta_field(std::string_view key, const std::string& v) {
  if (!clean_text(v)) {
    throw std::invalid_argument("calibration metadata '" + std::string(key) + "' = '" + v +
                                "': empty, too long, control characters or edge blanks");
  }
}

}  // namespace

std::string format_calibration(const Calibration& cal) {
  const hand::SensorLayout* layout = hand::layout_for(cal.sensor_count);
  if (layout == nullptr) {
    throw std::invalid_argument("calibration sensor count " + std::to_string(cal.sensor_count));
  }
  if (cal.bits != 8 && cal.bits != 12) {
    throw std::invalid_argument("calibration bits " + std::to_string(cal.bits));
  }
  const CalibrationMeta& m = cal.meta;
  check_meta_field("user", m.user);
  check_meta_field("glove", m.glove);
  check_meta_field("profile", m.profile);
  check_meta_field("method", m.method);
  check_meta_field("created_utc", m.created_utc);
  if (m.hand != "right" && m.hand != "left") {
    throw std::invalid_argument("calibration hand '" + m.hand + "': expected right or left");
  }
  if (!(std::isfinite(cal.dip_per_pip) && cal.dip_per_pip >= 0.0 && cal.dip_per_pip <= 1.5)) {
    throw std::invalid_argument("calibration dip_per_pip " + num(cal.dip_per_pip));
  }
  std::string out;
  out += "# hapticd calibration: one user, one glove. Written by hapticd; edit with care.\n";
  out += "# angle_rad = gain_rad_per_count * (raw - offset_counts)\n";
  out += "[calibration]\n";
  out += "format = " + std::to_string(kFormat) + "\n";
  out += "user = " + m.user + "\n";
  out += "hand = " + m.hand + "\n";
  out += "glove = " + m.glove + "\n";
  out += "sensor_count = " + std::to_string(cal.sensor_count) + "\n";
  out += "bits = " + std::to_string(cal.bits) + "\n";
  out += "profile = " + m.profile + "\n";
  out += "method = " + m.method + "\n";
  out += "created_utc = " + m.created_utc + "\n";
  out += "dip_per_pip = " + num(cal.dip_per_pip) + "\n";
  for (int i = 0; i < layout->count; ++i) {
    const hand::Sensor s = layout->order[static_cast<std::size_t>(i)];
    const auto si = static_cast<std::size_t>(s);
    const double g = cal.gain_rad_per_count[si];
    const double o = cal.offset_counts[si];
    const double r = cal.residual_rad[si];
    if (!std::isfinite(g) || g == 0.0 || std::abs(g) > max_abs_gain(cal.bits) ||
        !std::isfinite(o) || !std::isfinite(r) || r < 0.0) {
      throw std::invalid_argument("calibration of " + std::string(hand::sensor_name(s)) +
                                  ": gain " + num(g) + ", offset " + num(o) + ", residual " +
                                  num(r) + " cannot be written");
    }
    out += "\n[sensor." + std::string(hand::sensor_name(s)) + "]\n";
    out += "gain_rad_per_count = " + num(g) + "\n";
    out += "offset_counts = " + num(o) + "\n";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3f", r / kDeg);
    out += std::string("residual_deg = ") + buf + "\n";
    out += std::string("source = ") +
           (cal.source[si] == SensorSource::kFitted ? "fitted" : "default") + "\n";
  }
  out += "\n# the end marker: a file without it is truncated and rejected\n[end]\n";
  return out;
}

Calibration parse_calibration(std::string_view text, const std::string& path) {
  const IniFile f = IniFile::parse(text, path, detail::kIniOptions);
  if (f.sections().empty() || f.sections().back().name != "end") {
    throw std::runtime_error(path + ": no final [end] section (truncated file?)");
  }
  if (!f.sections().back().entries.empty()) {
    f.fail(f.sections().back().entries.front(), "no keys allowed in [end]");
  }
  (void)f.find_section("end");
  Calibration cal;
  const IniSection& c = f.require_section("calibration");
  (void)f.to_int(f.require(c, "format"), kFormat, kFormat);
  auto text_key = [&](std::string_view key) -> std::string {
    const IniEntry& e = f.require(c, key);
    if (!clean_text(e.value)) f.fail(e, "empty or not plain text");
    return e.value;
  };
  cal.meta.user = text_key("user");
  cal.meta.hand = text_key("hand");
  if (cal.meta.hand != "right" && cal.meta.hand != "left") {
    f.fail(*c.find("hand"), "expected right or left");
  }
  cal.meta.glove = text_key("glove");
  const IniEntry& count = f.require(c, "sensor_count");
  cal.sensor_count = static_cast<int>(f.to_int(count, 18, 22));
  const hand::SensorLayout* layout = hand::layout_for(cal.sensor_count);
  if (layout == nullptr) f.fail(count, "expected 18 or 22");
  const IniEntry& bits = f.require(c, "bits");
  cal.bits = static_cast<int>(f.to_int(bits, 8, 12));
  if (cal.bits != 8 && cal.bits != 12) f.fail(bits, "expected 8 or 12");
  cal.meta.profile = text_key("profile");
  cal.meta.method = text_key("method");
  cal.meta.created_utc = text_key("created_utc");
  const IniEntry& dpp = f.require(c, "dip_per_pip");
  cal.dip_per_pip = f.to_double(dpp);
  if (cal.dip_per_pip < 0.0 || cal.dip_per_pip > 1.5) f.fail(dpp, "out of range 0 .. 1.5");

  const double max_raw = cal.bits == 12 ? 4094.0 : 255.0;
  for (int i = 0; i < layout->count; ++i) {
    const hand::Sensor s = layout->order[static_cast<std::size_t>(i)];
    const auto si = static_cast<std::size_t>(s);
    const IniSection& sec = f.require_section("sensor." + std::string(hand::sensor_name(s)));
    const IniEntry& ge = f.require(sec, "gain_rad_per_count");
    const double g = f.to_double(ge);
    if (g == 0.0 || std::abs(g) > max_abs_gain(cal.bits)) {
      f.fail(ge,
             "gain must be non-zero and at most " + num(max_abs_gain(cal.bits)) + " rad per count");
    }
    const IniEntry& oe = f.require(sec, "offset_counts");
    const double o = f.to_double(oe);
    if (o < -4.0 * max_raw || o > 5.0 * max_raw) f.fail(oe, "offset far outside the raw range");
    const IniEntry& re = f.require(sec, "residual_deg");
    const double r = f.to_double(re);
    if (r < 0.0 || r > 360.0) f.fail(re, "residual out of range 0 .. 360 degrees");
    const IniEntry& se = f.require(sec, "source");
    if (se.value != "fitted" && se.value != "default") f.fail(se, "expected fitted or default");
    cal.gain_rad_per_count[si] = g;
    cal.offset_counts[si] = o;
    cal.residual_rad[si] = r * kDeg;
    cal.source[si] = se.value == "fitted" ? SensorSource::kFitted : SensorSource::kDefault;
  }
  f.reject_unused();
  return cal;
}

Calibration load_calibration(const std::string& path) {
  return parse_calibration(common::read_text_file(path, detail::kMaxFileBytes), path);
}

void save_calibration(const std::string& path, const Calibration& cal) {
  const std::string text = format_calibration(cal);
  // What we write must read back: never produce a file we would reject.
  (void)parse_calibration(text, path);
  write_file_atomically(path, text);
}

void write_file_atomically(const std::string& path, std::string_view content,
                           const AtomicWriteHooks* hooks) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string tmp =
      (dir / ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()))).string();
  auto fail = [&](const std::string& step) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": " + step + ": " + std::strerror(err));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail("cannot create temporary file " + tmp);
  std::size_t done = 0;
  const std::size_t half = content.size() / 2;
  bool hooked = false;
  while (done < content.size()) {
    std::size_t chunk = content.size() - done;
    if (!hooked && hooks != nullptr && done < half) chunk = half - done;
    const ssize_t n = ::write(fd, content.data() + done, chunk);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      fail("write");
    }
    done += static_cast<std::size_t>(n);
    if (!hooked && hooks != nullptr && done >= half) {
      hooked = true;
      if (hooks->after_partial_write != nullptr) hooks->after_partial_write(hooks->ctx);
    }
  }
  if (::fsync(fd) != 0) {
    ::close(fd);
    fail("fsync");
  }
  if (::close(fd) != 0) fail("close");
  if (::rename(tmp.c_str(), path.c_str()) != 0) fail("rename");
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) {
    throw std::runtime_error(path + ": cannot open directory to fsync: " + std::strerror(errno));
  }
  const int rc = ::fsync(dfd);
  const int err = errno;
  ::close(dfd);
  if (rc != 0) throw std::runtime_error(path + ": fsync of directory: " + std::strerror(err));
}

}  // namespace hapticd::calib
