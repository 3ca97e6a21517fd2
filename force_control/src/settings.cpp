#include "hapticd/force_control/settings.hpp"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include "hapticd/common/ini.hpp"
#include "hapticd/common/text.hpp"

namespace hapticd::force {
namespace {

enum class Kind { kDouble, kCount, kBool };

/// One key of the settings file: where it lives in Settings and its valid range.
struct KeySpec {
  const char* section;
  const char* key;
  Kind kind;
  double lo;
  bool lo_open;  // lo itself excluded
  double hi;
  void* (*ref)(Settings&);
};

template <auto Member>
void* field(Settings& s) {
  return &(s.*Member);
}

constexpr std::array kKeys = {
    KeySpec{"enable", "ramp_in_s", Kind::kDouble, 0.0, true, 60.0, &field<&Settings::ramp_in_s>},
    KeySpec{"enable", "near_zero_force_n", Kind::kDouble, 0.0, true, 10.0,
            &field<&Settings::near_zero_force_n>},
    KeySpec{"enable", "near_zero_ticks", Kind::kCount, 1.0, false, 1.0e6,
            &field<&Settings::near_zero_ticks>},
    KeySpec{"fault", "fault_ramp_s", Kind::kDouble, 0.0, false, 1.0,
            &field<&Settings::fault_ramp_s>},
    KeySpec{"fault", "stale_input_s", Kind::kDouble, 0.0, true, 10.0,
            &field<&Settings::stale_input_s>},
    KeySpec{"fault", "wrist_stale_input_s", Kind::kDouble, 0.0, true, 10.0,
            &field<&Settings::wrist_stale_input_s>},
    KeySpec{"fault", "overrun_streak_limit", Kind::kCount, 1.0, false, 1.0e6,
            &field<&Settings::overrun_streak_limit>},
    KeySpec{"input", "max_position_m", Kind::kDouble, 0.0, true, 1.0e3,
            &field<&Settings::max_position_m>},
    KeySpec{"input", "max_speed_m_s", Kind::kDouble, 0.0, true, 1.0e3,
            &field<&Settings::max_speed_m_s>},
    KeySpec{"adaptation", "wrist_rate_limit_n_per_s", Kind::kDouble, 0.0, true, 1.0e9,
            [](Settings& s) -> void* { return &s.adaptation.wrist_rate_limit_n_per_s; }},
    KeySpec{"adaptation", "finger_rate_limit_n_per_s", Kind::kDouble, 0.0, true, 1.0e9,
            [](Settings& s) -> void* { return &s.adaptation.finger_rate_limit_n_per_s; }},
    KeySpec{"adaptation", "thermal_foldback_start", Kind::kDouble, 0.0, false, 0.99,
            [](Settings& s) -> void* { return &s.adaptation.thermal_foldback_start; }},
    KeySpec{"thermal", "wrist_time_constant_s", Kind::kDouble, 0.0, true, 3600.0,
            [](Settings& s) -> void* { return &s.thermal.wrist_time_constant_s; }},
    KeySpec{"thermal", "finger_time_constant_s", Kind::kDouble, 0.0, true, 3600.0,
            [](Settings& s) -> void* { return &s.thermal.finger_time_constant_s; }},
    KeySpec{"passivity", "enabled", Kind::kBool, 0.0, false, 1.0,
            [](Settings& s) -> void* { return &s.passivity.enabled; }},
    KeySpec{"passivity", "energy_cap_j", Kind::kDouble, 0.0, true, 100.0,
            [](Settings& s) -> void* { return &s.passivity.energy_cap_j; }},
};

/// Empty when v is in the key's range, else why not.
std::string range_error(const KeySpec& k, double v) {
  std::ostringstream why;
  if (!std::isfinite(v)) return "not a finite number";
  if (k.lo_open ? !(v > k.lo) : !(v >= k.lo)) {
    why << "must be " << (k.lo_open ? "> " : ">= ") << k.lo;
  } else if (v > k.hi) {
    why << "must be <= " << k.hi;
  }
  return why.str();
}

double value_of(const KeySpec& k, Settings& s) {
  void* p = k.ref(s);
  switch (k.kind) {
    case Kind::kDouble:
      return *static_cast<double*>(p);
    case Kind::kCount:
      return static_cast<double>(*static_cast<std::uint32_t*>(p));
    case Kind::kBool:
      return *static_cast<bool*>(p) ? 1.0 : 0.0;
  }
  return 0.0;
}

struct Parse {
  Settings settings{};
  std::array<int, kKeys.size()> seen_line{};  // 0 = not seen
};

void apply_key(const common::IniFile& f, const common::IniEntry& e, Parse& p) {
  auto fail = [&](const std::string& why) { f.fail(e, why); };
  std::size_t idx = kKeys.size();
  bool section_known = false;
  for (std::size_t i = 0; i < kKeys.size(); ++i) {
    if (e.section == kKeys[i].section) {
      section_known = true;
      if (e.key == kKeys[i].key) idx = i;
    }
  }
  if (!section_known) fail("unknown section [" + e.section + "]");
  if (idx == kKeys.size()) fail("unknown key in section [" + e.section + "]");
  const KeySpec& k = kKeys[idx];
  p.seen_line[idx] = e.line;  // the reader rejects a duplicate key
  const std::string& v = e.value;
  if (v.empty()) fail("empty value");
  void* target = k.ref(p.settings);
  if (k.kind == Kind::kBool) {
    if (v == "true") {
      *static_cast<bool*>(target) = true;
    } else if (v == "false") {
      *static_cast<bool*>(target) = false;
    } else {
      fail("not a boolean (true or false)");
    }
    return;
  }
  if (k.kind == Kind::kCount) {
    if (v.find_first_not_of("0123456789") != std::string::npos) fail("not a whole number");
    const auto n = common::parse_uint(v);
    if (!n || *n > 4294967295ULL) fail("too large");
    const std::string why = range_error(k, static_cast<double>(*n));
    if (!why.empty()) fail(why);
    *static_cast<std::uint32_t*>(target) = static_cast<std::uint32_t>(*n);
    return;
  }
  // A decimal number, whole: no inf / nan / hex, no trailing text, within a double's range.
  const auto d = common::parse_double(v);
  if (!d) fail("not a number");
  const std::string why = range_error(k, *d);
  if (!why.empty()) fail(why);
  *static_cast<double*>(target) = *d;
}

}  // namespace

void validate_settings(const Settings& s, std::string_view source) {
  Settings copy = s;
  for (const KeySpec& k : kKeys) {
    const double v = value_of(k, copy);
    const std::string why = range_error(k, v);
    if (!why.empty()) {
      std::ostringstream os;
      os.precision(17);
      os << source << ": key '" << k.section << "." << k.key << "' = " << v << ": " << why;
      throw std::invalid_argument(os.str());
    }
  }
}

Settings load_settings(const std::filesystem::path& path) {
  const std::string name = path.string();
  const common::IniFile f = common::IniFile::load(name);
  Parse p;
  for (const auto& sec : f.sections()) {
    for (const auto& e : sec.entries)
      apply_key(f, e, p);
  }
  for (std::size_t i = 0; i < kKeys.size(); ++i) {
    if (p.seen_line[i] == 0) {
      throw std::runtime_error(name + ": key '" + kKeys[i].section + "." + kKeys[i].key +
                               "' missing from section [" + kKeys[i].section + "]");
    }
  }
  validate_settings(p.settings, name);
  return p.settings;
}

}  // namespace hapticd::force
