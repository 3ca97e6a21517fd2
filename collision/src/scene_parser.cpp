// Scene-file parser: the scene's keys and sections over the common INI reader.
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "hapticd/collision/scene.hpp"
#include "hapticd/common/ini.hpp"
#include "hapticd/common/text.hpp"
#include "mesh_import.hpp"

namespace hapticd::collision {
namespace {

constexpr std::size_t kMaxNameBytes = 64;
constexpr double kMaxAbsPosition_m = 100.0;
constexpr double kMaxAbsAngle_deg = 3600.0;
constexpr double kMinScale = 1e-9;
constexpr double kMaxScale = 1e6;

using common::trim;

/// Printable form of an untrusted value for a message: clipped, control bytes escaped.
std::string quoted(std::string_view v) {
  std::string out = "'";
  const std::size_t n = v.size() < 80 ? v.size() : 80;
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(v[i]);
    if (c < 0x20 || c >= 0x7f || c == '\'') {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (v.size() > n) out += "...";
  out += "'";
  return out;
}

class Parser {
 public:
  Parser(const std::string& source, const std::filesystem::path& base_dir)
      : source_(source), base_dir_(base_dir) {}

  [[noreturn]] void fail(int line, std::string_view what) const {
    std::ostringstream m;
    m << source_ << ':' << line << ": " << what;
    throw SceneError(m.str());
  }
  [[noreturn]] void fail_key(int line, std::string_view key, std::string_view value,
                             std::string_view why) const {
    std::ostringstream m;
    m << "key '" << key << "' = " << quoted(value) << ": " << why;
    fail(line, m.str());
  }

  double number(int line, std::string_view key, std::string_view value, double lo,
                double hi) const {
    const auto parsed = common::parse_double(value);
    if (!parsed) fail_key(line, key, value, "not a finite number");
    const double v = *parsed;
    if (v < lo || v > hi) {
      std::ostringstream why;
      why << "out of range [" << lo << ", " << hi << "]";
      fail_key(line, key, value, why.str());
    }
    return v;
  }

  Eigen::Vector3d vector3(int line, std::string_view key, std::string_view value, double lo,
                          double hi) const {
    Eigen::Vector3d out;
    std::string_view rest = value;
    for (int i = 0; i < 3; ++i) {
      rest = trim(rest);
      std::size_t end = 0;
      while (end < rest.size() && rest[end] != ' ' && rest[end] != '\t' && rest[end] != ',') {
        ++end;
      }
      if (end == 0) fail_key(line, key, value, "expected three numbers 'x y z'");
      out[i] = number(line, key, rest.substr(0, end), lo, hi);
      rest.remove_prefix(end);
      rest = trim(rest);
      if (!rest.empty() && rest.front() == ',') rest.remove_prefix(1);
    }
    if (!trim(rest).empty()) fail_key(line, key, value, "expected three numbers 'x y z'");
    return out;
  }

  SceneSpec parse(std::string_view text) {
    std::filesystem::path stem = std::filesystem::path(source_).stem();
    spec_.name = stem.string();
    spec_.source = source_;
    common::IniFile ini;
    try {
      ini = common::IniFile::parse(text, source_, {.max_file_bytes = kMaxSceneFileBytes});
    } catch (const std::runtime_error& e) {
      throw SceneError(e.what());
    }
    int line_no = 0;
    for (const common::IniSection& sec : ini.sections()) {
      line_no = sec.line;
      open_section(sec.line, sec.name);
      for (const common::IniEntry& e : sec.entries) {
        line_no = e.line;
        set_key(e.line, e.key, e.value);
      }
    }
    close_object();
    if (spec_.objects.empty()) fail(line_no, "no [object.NAME] section: a scene needs an object");
    return std::move(spec_);
  }

 private:
  enum class Section { kNone, kScene, kObject };

  void open_section(int line, std::string_view name) {
    close_object();
    if (name == "scene") {
      section_ = Section::kScene;
      return;
    }
    constexpr std::string_view kPrefix = "object.";
    if (name.substr(0, kPrefix.size()) != kPrefix) {
      fail(line, "unknown section " + quoted(name) + " (expected [scene] or [object.NAME])");
    }
    const std::string_view object_name = name.substr(kPrefix.size());
    if (object_name.empty() || object_name.size() > kMaxNameBytes) {
      fail(line, "object name " + quoted(object_name) + ": must be 1..64 characters");
    }
    for (char c : object_name) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '_' || c == '-';
      if (!ok) fail(line, "object name " + quoted(object_name) + ": only [A-Za-z0-9_-]");
    }
    if (spec_.objects.size() >= kMaxSceneObjects) {
      fail(line, "more than " + std::to_string(kMaxSceneObjects) + " objects");
    }
    section_ = Section::kObject;
    current_ = ObjectSpec{};
    current_.name = std::string(object_name);
    current_.line = line;
    position_ = Eigen::Vector3d::Zero();
    rpy_deg_ = Eigen::Vector3d::Zero();
  }

  void set_key(int line, std::string_view key, std::string_view value) {
    if (section_ == Section::kNone) fail(line, "key " + quoted(key) + " before any section");
    if (section_ == Section::kScene) {
      if (key != "name") fail(line, "unknown key " + quoted(key) + " in [scene]");
      if (value.empty() || value.size() > 128) fail_key(line, key, value, "1..128 characters");
      spec_.name = std::string(value);
      return;
    }
    if (key == "mesh") {
      if (value.empty() || value.size() > 1024) fail_key(line, key, value, "empty or too long");
      const std::filesystem::path p{std::string(value)};
      current_.mesh_path = p.is_absolute() ? p : base_dir_ / p;
      current_.mesh_line = line;
    } else if (key == "units") {
      const auto units = detail::units_from_name(value);
      if (!units) fail_key(line, key, value, "expected m, cm, mm or in");
      current_.units = *units;
      has_units_ = true;
    } else if (key == "scale") {
      current_.scale = number(line, key, value, kMinScale, kMaxScale);
    } else if (key == "position_m") {
      position_ = vector3(line, key, value, -kMaxAbsPosition_m, kMaxAbsPosition_m);
    } else if (key == "rotation_rpy_deg") {
      rpy_deg_ = vector3(line, key, value, -kMaxAbsAngle_deg, kMaxAbsAngle_deg);
    } else if (key == "stiffness_n_per_m") {
      current_.stiffness_n_per_m = number(line, key, value, 0.0, kMaxStiffnessNPerM);
      if (current_.stiffness_n_per_m <= 0.0) fail_key(line, key, value, "must be > 0");
      has_stiffness_ = true;
    } else if (key == "damping_ns_per_m") {
      current_.damping_n_s_per_m = number(line, key, value, 0.0, kMaxDampingNsPerM);
    } else if (key == "lod_meshes" || key == "lod_triangles" || key == "lod_error_m") {
      levels(line, key, value);
    } else {
      fail(line, "unknown key " + quoted(key) + " in [object." + current_.name + "]");
    }
  }

  /// lod_meshes = FILE..., lod_triangles = N..., lod_error_m = E...: levels 1..n, coarser each.
  void levels(int line, std::string_view key, std::string_view value) {
    if (current_.levels_line != 0) {
      fail_key(line, key, value,
               "levels of detail already given on line " + std::to_string(current_.levels_line) +
                   " (one of lod_meshes, lod_triangles, lod_error_m per object)");
    }
    const std::vector<std::string_view> items = common::split_ws(value);
    if (items.empty() || items.size() > kMaxDetailLevels) {
      fail_key(line, key, value,
               "expected 1.." + std::to_string(kMaxDetailLevels) + " values separated by spaces");
    }
    for (std::size_t i = 0; i < items.size(); ++i) {
      LevelSpec level;
      const std::string_view item = items[i];
      if (key == "lod_meshes") {
        if (item.size() > 1024) fail_key(line, key, item, "path too long");
        const std::filesystem::path p{std::string(item)};
        level.mesh_path = p.is_absolute() ? p : base_dir_ / p;
      } else if (key == "lod_triangles") {
        const auto n = common::parse_uint(item);
        if (!n || *n < 1 || *n > 2'000'000) {
          fail_key(line, key, item, "not a triangle count in 1..2000000");
        }
        level.target_triangles = static_cast<std::size_t>(*n);
        if (i > 0 && level.target_triangles >= current_.levels.back().target_triangles) {
          fail_key(line, key, item, "each level must have fewer triangles than the one before");
        }
      } else {
        level.target_error_m = number(line, key, item, 0.0, 0.1);
        if (level.target_error_m <= 0.0) fail_key(line, key, item, "must be > 0");
        if (i > 0 && level.target_error_m <= current_.levels.back().target_error_m) {
          fail_key(line, key, item, "each level must allow a larger error than the one before");
        }
      }
      current_.levels.push_back(std::move(level));
    }
    current_.levels_line = line;
  }

  void close_object() {
    if (section_ != Section::kObject) return;
    const std::string where = "[object." + current_.name + "]";
    if (current_.mesh_line == 0) fail(current_.line, where + ": missing key 'mesh'");
    if (!has_units_) fail(current_.line, where + ": missing key 'units' (m, cm, mm or in)");
    if (!has_stiffness_) fail(current_.line, where + ": missing key 'stiffness_n_per_m'");
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(rpy_deg_.z() * kDeg, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(rpy_deg_.y() * kDeg, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(rpy_deg_.x() * kDeg, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    current_.pose_in_world = Eigen::Isometry3d::Identity();
    current_.pose_in_world.linear() = r;
    current_.pose_in_world.translation() = position_;
    spec_.objects.push_back(std::move(current_));
    section_ = Section::kNone;
    has_units_ = false;
    has_stiffness_ = false;
  }

  std::string source_;
  std::filesystem::path base_dir_;
  SceneSpec spec_;
  Section section_ = Section::kNone;
  ObjectSpec current_;
  Eigen::Vector3d position_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_deg_ = Eigen::Vector3d::Zero();
  bool has_units_ = false;
  bool has_stiffness_ = false;
};

}  // namespace

double metres_per_unit(LengthUnit u) noexcept {
  switch (u) {
    case LengthUnit::kMetre:
      return 1.0;
    case LengthUnit::kCentimetre:
      return 0.01;
    case LengthUnit::kMillimetre:
      return 0.001;
    case LengthUnit::kInch:
      return 0.0254;
  }
  return 1.0;
}

SceneSpec parse_scene(std::string_view text, const std::string& source,
                      const std::filesystem::path& base_dir) {
  return Parser(source, base_dir).parse(text);
}

}  // namespace hapticd::collision
