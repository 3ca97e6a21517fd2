#include "hapticd/drivers/sim/motion.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "hapticd/common/ini.hpp"
#include "hapticd/common/text.hpp"
#include "sensor_ranges.hpp"

namespace hapticd::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
using hand::Sensor;

std::size_t idx(Sensor s) {
  return static_cast<std::size_t>(s);
}

// Calls fn(where, line) for each line of the text file at `path`, its '#' comment cut; `where`
// is "path:N: ", the start of any error fn throws about that line.
template <class F>
void for_each_line(const std::string& path, F&& fn) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open for reading");
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    fn(path + ":" + std::to_string(no) + ": ", line);
  }
}

double smoothstep(double x) {
  return 0.5 - 0.5 * std::cos(std::numbers::pi * std::clamp(x, 0.0, 1.0));
}

}  // namespace

// ---- keyframes
// -----------------------------------------------------------------------------------

KeyframeMotion::KeyframeMotion(std::vector<Keyframe> frames, bool loop)
    : frames_(std::move(frames)), loop_(loop) {
  if (frames_.empty()) throw std::invalid_argument("KeyframeMotion: no keyframes");
  for (const auto& f : frames_) {
    if (!(f.move_s >= 0.0) || !(f.hold_s >= 0.0) || !std::isfinite(f.move_s + f.hold_s)) {
      throw std::invalid_argument("KeyframeMotion: keyframe '" + f.name + "' has a bad duration");
    }
    for (double a : f.angles_rad) {
      if (!std::isfinite(a))
        throw std::invalid_argument("KeyframeMotion: '" + f.name + "' not finite");
    }
    total_s_ += f.move_s + f.hold_s;
  }
}

std::size_t KeyframeMotion::frame_at(double t_s) const noexcept {
  if (!(t_s > 0.0) || total_s_ <= 0.0) return 0;
  if (loop_) t_s = std::fmod(t_s, total_s_);
  double acc = 0.0;
  for (std::size_t i = 0; i < frames_.size(); ++i) {
    acc += frames_[i].move_s + frames_[i].hold_s;
    if (t_s < acc) return i;
  }
  return frames_.size() - 1;
}

void KeyframeMotion::angles_at(double t_s, hand::SensorAngles& out) const noexcept {
  if (!(t_s > 0.0) || total_s_ <= 0.0) {
    out = frames_.front().angles_rad;
    return;
  }
  if (loop_) t_s = std::fmod(t_s, total_s_);
  double acc = 0.0;
  for (std::size_t i = 0; i < frames_.size(); ++i) {
    const auto& f = frames_[i];
    const auto& prev = frames_[i == 0 ? (loop_ ? frames_.size() - 1 : 0) : i - 1].angles_rad;
    if (t_s < acc + f.move_s) {
      const double a = smoothstep((t_s - acc) / f.move_s);
      for (std::size_t k = 0; k < out.size(); ++k)
        out[k] = prev[k] + a * (f.angles_rad[k] - prev[k]);
      return;
    }
    acc += f.move_s;
    if (t_s < acc + f.hold_s) {
      out = f.angles_rad;
      return;
    }
    acc += f.hold_s;
  }
  out = frames_.back().angles_rad;
}

std::vector<Keyframe> load_pose_keyframes(const std::string& path, double move_s, double hold_s) {
  const auto ini = common::IniFile::load(path);
  std::vector<std::string> names;
  if (const auto* e = ini.find("profile", "poses")) {
    std::istringstream ss(e->value);
    for (std::string n; ss >> n;)
      names.push_back(n);
  } else {
    for (const auto& s : ini.sections()) {
      if (s.name.starts_with("pose.") && s.name.find('.', 5) == std::string::npos)
        names.push_back(s.name.substr(5));
    }
  }
  if (names.empty()) throw std::runtime_error(path + ": no poses ([profile] poses = ...)");
  std::vector<Keyframe> out;
  for (const auto& n : names) {
    Keyframe k;
    k.name = n;
    k.move_s = move_s;
    k.hold_s = hold_s;
    bool any = false;
    for (const char* part : {".implied", ".targets"}) {  // targets win over implied values
      const std::string section = "pose." + n + part;
      const common::IniSection* sec = ini.find_section(section);
      if (sec == nullptr) continue;
      for (const auto& e : sec->entries) {
        const auto s = hand::sensor_from_name(e.key);
        if (!s) ini.fail(e, "not a sensor name");
        const auto pm = e.value.find("+-");
        const auto v = common::parse_double(common::trim(std::string_view(e.value).substr(0, pm)));
        if (!v || *v < -180.0 || *v > 180.0) ini.fail(e, "not an angle in degrees");
        k.angles_rad[idx(*s)] = *v * kDeg;
        any = true;
      }
    }
    if (!any) throw std::runtime_error(path + ": pose '" + n + "' has no [pose." + n + ".targets]");
    out.push_back(std::move(k));
  }
  return out;
}

std::vector<Keyframe> load_motion_script(const std::string& path) {
  std::vector<Keyframe> out;
  hand::SensorAngles cur{};
  for_each_line(path, [&](const std::string& where, const std::string& line) {
    std::istringstream ss(line);
    std::string move, hold, name;
    if (!(ss >> move)) return;
    if (!(ss >> hold >> name))
      throw std::runtime_error(where + "expected 'move_s hold_s name ...'");
    const auto m = common::parse_double(move);
    const auto h = common::parse_double(hold);
    if (!m || !h || *m < 0 || *h < 0) {
      throw std::runtime_error(where + "durations '" + move + "' '" + hold + "' must be >= 0 s");
    }
    for (std::string tok; ss >> tok;) {
      const auto eq = tok.find('=');
      const auto s = hand::sensor_from_name(tok.substr(0, eq));
      if (eq == std::string::npos || !s) {
        throw std::runtime_error(where + "'" + tok + "': expected sensor=degrees");
      }
      const auto v = common::parse_double(tok.substr(eq + 1));
      if (!v || *v < -180 || *v > 180) throw std::runtime_error(where + "'" + tok + "': bad angle");
      cur[idx(*s)] = *v * kDeg;
    }
    out.push_back(Keyframe{name, cur, *m, *h});
  });
  if (out.empty()) throw std::runtime_error(path + ": no keyframes");
  return out;
}

// ---- random ------------------------------------------------------------------------------------

RandomMotion::RandomMotion(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> freq(0.05, 0.6);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  std::uniform_real_distribution<double> amp(0.2, 1.0);
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    const detail::SensorRangeDeg r = detail::sensor_range_deg(static_cast<Sensor>(i));
    lo_[i] = r.motion_lo * kDeg;
    hi_[i] = r.motion_hi * kDeg;
    double total = 0.0;
    for (auto& w : waves_[i]) {
      w = Wave{amp(rng), freq(rng), phase(rng)};
      total += w.amp;
    }
    for (auto& w : waves_[i])
      w.amp /= total;  // sum of amplitudes = 1
  }
}

void RandomMotion::angles_at(double t_s, hand::SensorAngles& out) const noexcept {
  if (!std::isfinite(t_s)) t_s = 0.0;
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    double x = 0.0;
    for (const auto& w : waves_[i])
      x += w.amp * std::sin(2.0 * std::numbers::pi * w.freq_hz * t_s + w.phase);
    out[i] = lo_[i] + (hi_[i] - lo_[i]) * 0.5 * (1.0 + x);  // x in [-1, 1]
  }
  // Constraint 9: DIP = 2/3 PIP.
  out[idx(Sensor::kIndexDip)] = 2.0 / 3.0 * out[idx(Sensor::kIndexPip)];
  out[idx(Sensor::kMiddleDip)] = 2.0 / 3.0 * out[idx(Sensor::kMiddlePip)];
  out[idx(Sensor::kRingDip)] = 2.0 / 3.0 * out[idx(Sensor::kRingPip)];
  out[idx(Sensor::kLittleDip)] = 2.0 / 3.0 * out[idx(Sensor::kLittlePip)];
  // Constraint 10: spreads shrink as the fingers flex (15 deg * (1 - MP / 90 deg)).
  auto limit = [&](Sensor spread, Sensor a, Sensor b) {
    const double mp = std::max(out[idx(a)], out[idx(b)]);
    const double cap = 15.0 * kDeg * std::max(0.0, 1.0 - mp / (90.0 * kDeg));
    out[idx(spread)] = std::min(out[idx(spread)], cap);
  };
  limit(Sensor::kMiddleIndexAbduction, Sensor::kMiddleMp, Sensor::kIndexMp);
  limit(Sensor::kRingMiddleAbduction, Sensor::kRingMp, Sensor::kMiddleMp);
  limit(Sensor::kLittleRingAbduction, Sensor::kLittleMp, Sensor::kRingMp);
}

// ---- CSV replay
// ------------------------------------------------------------------------------------

CsvReplayMotion CsvReplayMotion::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open for reading");
  CsvReplayMotion m;
  std::string line;
  int no = 0;
  struct Col {
    int sensor;  // -1: time
    double scale;
  };
  std::vector<Col> cols;
  while (std::getline(in, line)) {
    ++no;
    if (common::trim(line).empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');)
      cells.emplace_back(common::trim(c));
    const auto where = path + ":" + std::to_string(no) + ": ";
    if (cols.empty()) {
      if (cells.empty() || cells[0] != "time_s")
        throw std::runtime_error(where + "first column must be time_s");
      cols.push_back({-1, 1.0});
      for (std::size_t i = 1; i < cells.size(); ++i) {
        std::string name = cells[i];
        double scale = 1.0;
        if (name.ends_with("_deg")) {
          name.resize(name.size() - 4);
          scale = kDeg;
        } else if (name.ends_with("_rad")) {
          name.resize(name.size() - 4);
        }
        const auto s = hand::sensor_from_name(name);
        if (!s) throw std::runtime_error(where + "column '" + cells[i] + "' is not a sensor name");
        cols.push_back({static_cast<int>(*s), scale});
      }
      continue;
    }
    if (cells.size() != cols.size()) {
      throw std::runtime_error(where + "expected " + std::to_string(cols.size()) +
                               " columns, got " + std::to_string(cells.size()));
    }
    hand::SensorAngles row{};
    double t = 0.0;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const auto v = common::parse_double(cells[i]);
      if (!v)
        throw std::runtime_error(where + "column " + std::to_string(i + 1) + " = '" + cells[i] +
                                 "': not a number");
      if (cols[i].sensor < 0) {
        t = *v;
      } else {
        row[static_cast<std::size_t>(cols[i].sensor)] = *v * cols[i].scale;
      }
    }
    if (!m.times_.empty() && !(t > m.times_.back())) {
      throw std::runtime_error(where + "time_s = " + cells[0] + ": not increasing");
    }
    m.times_.push_back(t);
    m.rows_.push_back(row);
  }
  if (m.times_.empty()) throw std::runtime_error(path + ": no rows");
  return m;
}

void CsvReplayMotion::angles_at(double t_s, hand::SensorAngles& out) const noexcept {
  const double t0 = times_.front();
  const double span = times_.back() - t0;
  if (!std::isfinite(t_s) || span <= 0.0) {
    out = rows_.front();
    return;
  }
  double t = t0 + std::fmod(std::max(0.0, t_s), span);
  const auto it = std::upper_bound(times_.begin(), times_.end(), t);
  if (it == times_.begin()) {
    out = rows_.front();
    return;
  }
  if (it == times_.end()) {
    out = rows_.back();
    return;
  }
  const std::size_t j = static_cast<std::size_t>(it - times_.begin());
  const double a = (t - times_[j - 1]) / (times_[j] - times_[j - 1]);
  for (std::size_t k = 0; k < out.size(); ++k)
    out[k] = rows_[j - 1][k] + a * (rows_[j][k] - rows_[j - 1][k]);
}

// ---- raw records
// ----------------------------------------------------------------------------------

namespace {

int max_count(int bits) {
  return bits == 12 ? 4094 : 255;  // 0 ends an 8-bit record; 4095 is not sent by a CG3
}

void check_shape(int sensor_count, int bits, const std::string& source) {
  if (sensor_count != 18 && sensor_count != 22)
    throw std::invalid_argument(source + ": sensor count " + std::to_string(sensor_count) +
                                ": must be 18 or 22");
  if (bits != 8 && bits != 12)
    throw std::invalid_argument(source + ": " + std::to_string(bits) + " bits: must be 8 or 12");
}

}  // namespace

RawRecording RawRecording::load_csv(const std::string& path, int sensor_count, int bits) {
  check_shape(sensor_count, bits, path);
  RawRecording r;
  r.sensor_count = sensor_count;
  r.bits = bits;
  const auto n = static_cast<std::size_t>(sensor_count);
  int has_time = -1;  // unknown until the first record line
  for_each_line(path, [&](const std::string& where, const std::string& line) {
    if (common::trim(line).empty()) return;
    const auto cells = common::split_trimmed(line, ',');
    if (has_time < 0) {
      if (cells.size() != n && cells.size() != n + 1) {
        throw std::runtime_error(where + std::to_string(cells.size()) + " values: expected " +
                                 std::to_string(n) + " raw counts (the glove's " +
                                 std::to_string(n) + " sensors), or a time and " +
                                 std::to_string(n) + " counts");
      }
      has_time = cells.size() == n + 1 ? 1 : 0;
    }
    const std::size_t want = n + static_cast<std::size_t>(has_time);
    if (cells.size() != want) {
      throw std::runtime_error(where + std::to_string(cells.size()) + " values: expected " +
                               std::to_string(want) + " like the first record (" +
                               (has_time != 0 ? "a time and " : "") + std::to_string(n) +
                               " counts)");
    }
    if (has_time != 0) {
      const auto t = common::parse_double(cells[0]);
      if (!t) {
        throw std::runtime_error(where + "time = '" + std::string(cells[0]) +
                                 "': not a finite number of seconds");
      }
      if (!r.times_s.empty() && !(*t > r.times_s.back())) {
        throw std::runtime_error(where + "time = " + std::string(cells[0]) +
                                 ": not after the previous record's " +
                                 std::to_string(r.times_s.back()) + " s");
      }
      r.times_s.push_back(*t);
    }
    hand::RawCounts rec{};
    for (std::size_t i = 0; i < n; ++i) {
      const auto cell = cells[i + static_cast<std::size_t>(has_time)];
      const auto v = common::parse_int(cell);
      if (!v || *v < 1 || *v > max_count(bits)) {
        throw std::runtime_error(where + "sensor " + std::to_string(i + 1) + " = '" +
                                 std::string(cell) + "': not " +
                                 std::string(bits == 8 ? "an " : "a ") + std::to_string(bits) +
                                 "-bit raw count (1.." + std::to_string(max_count(bits)) + ")");
      }
      rec[i] = static_cast<std::uint16_t>(*v);
    }
    r.records.push_back(rec);
  });
  if (r.records.empty()) throw std::runtime_error(path + ": no records");
  return r;
}

void RawRecording::validate(const std::string& source) const {
  check_shape(sensor_count, bits, source);
  if (records.empty()) throw std::invalid_argument(source + ": no records");
  if (!times_s.empty() && times_s.size() != records.size()) {
    throw std::invalid_argument(source + ": " + std::to_string(times_s.size()) + " times for " +
                                std::to_string(records.size()) + " records");
  }
  for (std::size_t k = 0; k < records.size(); ++k) {
    const auto where = source + ": record " + std::to_string(k + 1) + ": ";
    if (!times_s.empty()) {
      if (!std::isfinite(times_s[k]))
        throw std::invalid_argument(where + "time = " + std::to_string(times_s[k]) +
                                    ": not finite");
      if (k > 0 && !(times_s[k] > times_s[k - 1]))
        throw std::invalid_argument(where + "time = " + std::to_string(times_s[k]) +
                                    ": not after the previous record's");
    }
    for (std::size_t i = 0; i < static_cast<std::size_t>(sensor_count); ++i) {
      const int v = records[k][i];
      if (v < 1 || v > max_count(bits)) {
        throw std::invalid_argument(where + "sensor " + std::to_string(i + 1) + " = " +
                                    std::to_string(v) + ": not " +
                                    std::string(bits == 8 ? "an " : "a ") + std::to_string(bits) +
                                    "-bit raw count (1.." + std::to_string(max_count(bits)) + ")");
      }
    }
  }
}

}  // namespace hapticd::sim
