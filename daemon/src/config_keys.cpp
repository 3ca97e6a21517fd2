// Every key of the daemon's configuration: its section, its value's syntax and range, the field it
// sets; the names of the enumerations (config_impl.hpp).
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "config_impl.hpp"
#include "hapticd/collision/scene.hpp"
#include "hapticd/common/names.hpp"
#include "hapticd/common/text.hpp"
#include "hapticd/daemon/bag/topics.hpp"

namespace hapticd::daemon {
namespace config_detail {

std::string unit_section(hand::Side side) {
  return "hand." + std::string(hand::side_name(side));
}

std::string section_of(const std::string& key) {
  for (const auto side : kUnitSides) {
    const auto sec = unit_section(side);
    if (key.starts_with(sec + ".")) return sec;
  }
  return key.substr(0, key.find('.'));
}

namespace {

double parse_double(const std::string& v, double lo, double hi) {
  const auto out = common::parse_double(v);
  if (!out) throw BadValue{"not a number"};
  if (*out < lo || *out > hi) {
    std::ostringstream os;
    os << "out of range [" << lo << ", " << hi << "]";
    throw BadValue{os.str()};
  }
  return *out;
}

long long parse_int(const std::string& v, long long lo, long long hi) {
  const auto out = common::parse_int(v);
  if (!out) throw BadValue{"not an integer"};
  if (*out < lo || *out > hi) {
    throw BadValue{"out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]"};
  }
  return *out;
}

bool parse_bool(const std::string& v) {
  if (v == "true" || v == "yes" || v == "on" || v == "1") return true;
  if (v == "false" || v == "no" || v == "off" || v == "0") return false;
  throw BadValue{"not a boolean (true/false)"};
}

constexpr std::array<common::Named<RtPolicy>, 2> kRtPolicyNames{{
    {RtPolicy::kEnforce, "enforce"},
    {RtPolicy::kIgnore, "ignore"},
}};
constexpr std::array<common::Named<GloveTransport>, 4> kGloveTransportNames{{
    {GloveTransport::kNone, "none"},
    {GloveTransport::kSerial, "serial"},
    {GloveTransport::kTcp, "tcp"},
    {GloveTransport::kUsb, "usb"},
}};
static_assert(common::names_each(kGloveTransportNames, GloveTransport::kUsb));
constexpr std::array<common::Named<ForceDeviceSource>, 4> kForceDeviceSourceNames{{
    {ForceDeviceSource::kNone, "none"},
    {ForceDeviceSource::kSim, "sim"},
    {ForceDeviceSource::kPlugin, "plugin"},
    {ForceDeviceSource::kHardware, "hardware"},
}};
static_assert(common::names_each(kForceDeviceSourceNames, ForceDeviceSource::kPlugin));
constexpr std::array<common::Named<FaultScope>, 2> kFaultScopeNames{{
    {FaultScope::kBoth, "both"},
    {FaultScope::kOwn, "own"},
}};
static_assert(common::names_each(kFaultScopeNames, FaultScope::kOwn));
// [dds] security: off or enforce (the daemon has no permissive mode).
constexpr std::array<common::Named<bool>, 2> kSecurityNames{{{false, "off"}, {true, "enforce"}}};
// syslog's numbers (3..7), so no names_each: every value is listed once by hand.
constexpr std::array<common::Named<LogLevel>, 5> kLogLevelNames{{
    {LogLevel::kError, "error"},
    {LogLevel::kWarning, "warning"},
    {LogLevel::kNotice, "notice"},
    {LogLevel::kInfo, "info"},
    {LogLevel::kDebug, "debug"},
}};

template <typename E, std::size_t N>
E parse_enum(const std::string& v, const std::array<common::Named<E>, N>& table) {
  if (const auto e = common::from_name(table, v)) return *e;
  std::string names;
  for (const auto& n : table) {
    names += names.empty() ? "" : "|";
    names += n.name;
  }
  throw BadValue{"not one of " + names};
}

std::vector<int> parse_cpu_list(const std::string& v) {
  std::vector<int> cpus;
  if (v.empty()) return cpus;
  std::string item;
  std::istringstream is(v);
  while (std::getline(is, item, ',')) {
    item = std::string(common::trim(item));
    const auto dash = item.find('-');
    if (dash != std::string::npos) {
      const int a =
          static_cast<int>(parse_int(std::string(common::trim(item.substr(0, dash))), 0, 1023));
      const int b =
          static_cast<int>(parse_int(std::string(common::trim(item.substr(dash + 1))), 0, 1023));
      if (b < a) throw BadValue{"bad CPU range '" + item + "'"};
      for (int c = a; c <= b; ++c)
        cpus.push_back(c);
    } else {
      cpus.push_back(static_cast<int>(parse_int(item, 0, 1023)));
    }
  }
  std::sort(cpus.begin(), cpus.end());
  cpus.erase(std::unique(cpus.begin(), cpus.end()), cpus.end());
  return cpus;
}

/// The parts of one hand that the [glove], [hand], [wrist] and [fingers] keys set: a one-hand
/// configuration's own fields, or one HandUnitConfig of a two-hand one ([hand.right], [hand.left]).
struct UnitRef {
  GloveConfig& glove;
  HandConfig& hand;
  ForceDeviceConfig& wrist;
  ForceDeviceConfig& fingers;
};
using UnitSetter = std::function<void(UnitRef, const std::string&)>;

/// The [glove], [hand], [wrist] and [fingers] keys, by their one-hand names ("glove.device",
/// "hand.length_m"), on whichever hand they are given for.
std::map<std::string, UnitSetter> unit_setters(Parser& p) {
  std::map<std::string, UnitSetter> s;
  // [glove]
  s["glove.transport"] = [](UnitRef u, const std::string& v) {
    u.glove.transport = parse_enum(v, kGloveTransportNames);
  };
  s["glove.device"] = [](UnitRef u, const std::string& v) { u.glove.device = v; };
  s["glove.profile"] = [&p](UnitRef u, const std::string& v) { u.glove.profile = p.path_value(v); };
  s["glove.host"] = [](UnitRef u, const std::string& v) {
    if (v.empty()) throw BadValue{"empty host"};
    u.glove.host = v;
  };
  s["glove.port"] = [](UnitRef u, const std::string& v) {
    u.glove.port = static_cast<std::uint16_t>(parse_int(v, 1, 65535));
  };
  s["glove.calibration_file"] = [&p](UnitRef u, const std::string& v) {
    u.glove.calibration_file = p.path_value(v);
  };
  s["glove.calibration_dir"] = [&p](UnitRef u, const std::string& v) {
    if (v.empty()) throw BadValue{"empty folder"};
    u.glove.calibration_dir = p.path_value(v);
  };
  s["glove.expected_info"] = [](UnitRef u, const std::string& v) { u.glove.expected_info = v; };
  s["glove.expected_version"] = [](UnitRef u, const std::string& v) {
    u.glove.expected_version = v;
  };
  s["glove.deadband"] = [](UnitRef u, const std::string& v) { u.glove.deadband = parse_bool(v); };
  s["glove.read_timeout_ms"] = [](UnitRef u, const std::string& v) {
    u.glove.read_timeout_ms = static_cast<std::uint32_t>(parse_int(v, 1, 5000));
  };
  // [hand]
  s["hand.constraints_file"] = [&p](UnitRef u, const std::string& v) {
    u.hand.constraints_file = p.path_value(v);
  };
  s["hand.length_m"] = [](UnitRef u, const std::string& v) {
    u.hand.length_m = parse_double(v, 0.10, 0.30);
  };
  s["hand.breadth_m"] = [](UnitRef u, const std::string& v) {
    u.hand.breadth_m = parse_double(v, 0.05, 0.15);
  };
  s["hand.project"] = [](UnitRef u, const std::string& v) { u.hand.project = parse_bool(v); };
  // [wrist] and [fingers]
  for (const char* dev : {"wrist", "fingers"}) {
    auto field = [dev](UnitRef u) -> ForceDeviceConfig& {
      return std::strcmp(dev, "wrist") == 0 ? u.wrist : u.fingers;
    };
    s[std::string(dev) + ".kind"] = [field, &p](UnitRef u, const std::string& v) {
      field(u).kind = parse_enum(v, kForceDeviceSourceNames);
      field(u).config_dir = p.base_dir.string();
    };
    s[std::string(dev) + ".plugin"] = [field, &p](UnitRef u, const std::string& v) {
      // A bare NAME is a shipped plug-in (the loader finds it); anything else is a path.
      const bool bare = v.find('/') == std::string::npos && !v.ends_with(".so");
      field(u).plugin = bare || v.empty() ? v : p.path_value(v);
    };
    s[std::string(dev) + ".plugin_config"] = [field](UnitRef u, const std::string& v) {
      field(u).plugin_config = v;
    };
    s[std::string(dev) + ".plugin_call_budget_us"] = [field](UnitRef u, const std::string& v) {
      field(u).plugin_call_budget_us = static_cast<std::uint32_t>(parse_int(v, 10, 100000));
    };
    s[std::string(dev) + ".profile"] = [field, &p](UnitRef u, const std::string& v) {
      field(u).profile = p.path_value(v);
    };
    s[std::string(dev) + ".device"] = [field](UnitRef u, const std::string& v) {
      field(u).device = v;
    };
  }
  s["wrist.sim_motion"] = [&p](UnitRef u, const std::string& v) {
    u.wrist.sim_motion = p.path_value(v);
  };
  return s;
}

/// The hand's keys: [glove], [hand], [wrist], [fingers] and each hand's of a two-hand
/// configuration.
void add_hand_keys(Parser& p) {
  auto& s = p.setters;
  // The hand's keys: in the one-hand sections ([glove] ...) on the configuration's own fields, and
  // in [hand.right] / [hand.left] (hand.right.glove.device, hand.right.length_m, ...) on that
  // hand's unit. A one-hand key notes where it was given (refused beside two hands). (Named, not
  // a structured binding: clang before 16, which tools/tidy runs, cannot capture one.)
  for (const auto& entry : unit_setters(p)) {
    const std::string& key = entry.first;
    const UnitSetter& set = entry.second;
    s[key] = [set, key, &p](DaemonConfig& c, const std::string& v) {
      if (p.one_hand_where.empty()) p.one_hand_where = p.where(key, v);
      set(UnitRef{c.glove, c.hand, c.wrist, c.fingers}, v);
    };
    for (std::size_t i = 0; i < kUnitSides.size(); ++i) {
      const std::string sec = unit_section(kUnitSides[i]);
      const std::string unit_key = sec + "." + (key.starts_with("hand.") ? key.substr(5) : key);
      s[unit_key] = [set, unit_key, i, &p](DaemonConfig&, const std::string& v) {
        if (p.unit_where[i].empty()) p.unit_where[i] = p.where(unit_key, v);
        auto& u = p.units[i];
        set(UnitRef{u.glove, u.hand, u.wrist, u.fingers}, v);
      };
    }
  }
  s["glove.side"] = [&p](DaemonConfig& c, const std::string& v) {
    if (p.one_hand_where.empty()) p.one_hand_where = p.where("glove.side", v);
    const auto side = hand::side_from_name(v);
    if (!side) throw BadValue{"not one of right|left"};
    c.glove.side = *side;
    c.glove.side_source = p.where("glove.side", v);
  };
  for (const auto side : kUnitSides) {
    const std::string sec = unit_section(side);
    s[sec + ".glove.side"] = [sec](DaemonConfig&, const std::string&) {
      throw BadValue{"a hand's side is its section's: [" + sec +
                     "] binds its glove to that hand (drop this key)"};
    };
  }
}

/// [loop] and [realtime]: the servo loop and its real-time set-up.
void add_loop_keys(Parser& p) {
  auto& s = p.setters;
  // [loop]
  s["loop.rate_hz"] = [](DaemonConfig& c, const std::string& v) {
    c.loop.rate_hz = parse_double(v, 100.0, 10000.0);
  };
  s["loop.stale_timeout_ms"] = [](DaemonConfig& c, const std::string& v) {
    c.loop.stale_timeout_ms = static_cast<std::uint32_t>(parse_int(v, 1, 10000));
  };
  s["loop.diagnostics_period_ms"] = [](DaemonConfig& c, const std::string& v) {
    c.loop.diagnostics_period_ms = static_cast<std::uint32_t>(parse_int(v, 100, 60000));
  };
  // [realtime]
  s["realtime.policy"] = [](DaemonConfig& c, const std::string& v) {
    c.realtime.policy = parse_enum(v, kRtPolicyNames);
  };
  s["realtime.servo_priority"] = [](DaemonConfig& c, const std::string& v) {
    c.realtime.servo_priority = static_cast<int>(parse_int(v, 0, 99));
  };
  s["realtime.acquisition_priority"] = [](DaemonConfig& c, const std::string& v) {
    c.realtime.acquisition_priority = static_cast<int>(parse_int(v, 0, 99));
  };
  s["realtime.publisher_priority"] = [](DaemonConfig& c, const std::string& v) {
    c.realtime.publisher_priority = static_cast<int>(parse_int(v, 0, 99));
  };
  s["realtime.servo_cpus"] = [](DaemonConfig& c, const std::string& v) {
    c.realtime.servo_cpus = parse_cpu_list(v);
  };
  s["realtime.lock_memory"] = [](DaemonConfig& c, const std::string& v) {
    c.realtime.lock_memory = parse_bool(v);
  };
  s["realtime.stack_prefault_kib"] = [](DaemonConfig& c, const std::string& v) {
    c.realtime.stack_prefault_kib = static_cast<std::uint32_t>(parse_int(v, 0, 8192));
  };
}

/// [force] and [touch]: the force controller's settings, the scene and its mesh import.
void add_force_touch_keys(Parser& p) {
  auto& s = p.setters;
  // [force]
  s["force.enable_on_start"] = [](DaemonConfig& c, const std::string& v) {
    c.force.enable_on_start = parse_bool(v);
  };
  s["force.settings_file"] = [&p](DaemonConfig& c, const std::string& v) {
    c.force.settings_file = p.path_value(v);
  };
  s["force.fault_zeroes"] = [](DaemonConfig& c, const std::string& v) {
    c.force.fault_zeroes = parse_enum(v, kFaultScopeNames);
  };
  // [touch]
  s["touch.scene"] = [&p](DaemonConfig& c, const std::string& v) {
    c.touch.scene = p.path_value(v);
  };
  s["touch.mesh_importer"] = [&p](DaemonConfig& c, const std::string& v) {
    c.touch.mesh.importer_path = p.path_value(v);
    if (!c.touch.mesh.importer_path.empty() &&
        ::access(c.touch.mesh.importer_path.c_str(), X_OK) != 0) {
      throw BadValue{"not an executable file"};
    }
  };
  s["touch.mesh_import_timeout_s"] = [](DaemonConfig& c, const std::string& v) {
    c.touch.mesh.import_timeout_s =
        parse_double(v, collision::kMinImportTimeoutS, collision::kMaxImportTimeoutS);
  };
  s["touch.mesh_import_memory_mib"] = [](DaemonConfig& c, const std::string& v) {
    c.touch.mesh.import_memory_bytes =
        static_cast<std::uintmax_t>(
            parse_int(v, static_cast<long long>(collision::kMinImportMemoryBytes >> 20), 1 << 20))
        << 20;
  };
}

/// [dds]: the domain, the ROS 2 mirrors and DDS Security.
void add_dds_keys(Parser& p) {
  auto& s = p.setters;
  // [dds]
  s["dds.domain_id"] = [](DaemonConfig& c, const std::string& v) {
    c.dds.domain_id = static_cast<std::uint32_t>(parse_int(v, 0, 232));
  };
  s["dds.config_file"] = [&p](DaemonConfig& c, const std::string& v) {
    c.dds.config_file = p.path_value(v);
  };
  s["dds.ros2_mirrors"] = [](DaemonConfig& c, const std::string& v) {
    c.dds.ros2_mirrors = parse_bool(v);
  };
  s["dds.security"] = [](DaemonConfig& c, const std::string& v) {
    c.dds.security_enforce = parse_enum(v, kSecurityNames);
  };
  s["dds.keystore"] = [&p](DaemonConfig& c, const std::string& v) {
    c.dds.keystore = p.path_value(v);
  };
  s["dds.enclave"] = [](DaemonConfig& c, const std::string& v) {
    if (v.size() < 2 || v.front() != '/' || v.find("..") != std::string::npos) {
      throw BadValue{"expected an enclave path such as /hapticd/daemon"};
    }
    c.dds.enclave = v;
  };
  s["dds.allow_insecure_network"] = [](DaemonConfig& c, const std::string& v) {
    c.dds.allow_insecure_network = parse_bool(v);
  };
}

/// [record] and [log]: the daemon's own recording and its log level.
void add_record_log_keys(Parser& p) {
  auto& s = p.setters;
  // [record]
  s["record.enabled"] = [](DaemonConfig& c, const std::string& v) {
    c.record.enabled = parse_bool(v);
  };
  s["record.folder"] = [&p](DaemonConfig& c, const std::string& v) {
    if (v.empty()) throw BadValue{"empty folder"};
    c.record.folder = p.path_value(v);
  };
  s["record.topics"] = [](DaemonConfig& c, const std::string& v) {
    c.record.topics.clear();
    std::string item;
    std::istringstream is(v);
    while (std::getline(is, item, ',')) {
      item = std::string(common::trim(item));
      if (item.empty()) continue;
      if (bag::find_topic(item) == nullptr) {
        std::string names;
        for (const auto& t : bag::all_topics()) {
          names += names.empty() ? "" : " ";
          names += t.dds_name.substr(t.dds_name.find("hapticd/") + 8);
        }
        throw BadValue{"unknown topic '" + item + "' (topics: " + names + ")"};
      }
      c.record.topics.push_back(item);
    }
  };
  s["record.bag_size_mib"] = [](DaemonConfig& c, const std::string& v) {
    c.record.bag_size_mib = parse_double(v, 0.0625, 1048576.0);
  };
  s["record.total_size_mib"] = [](DaemonConfig& c, const std::string& v) {
    c.record.total_size_mib = parse_double(v, 0.0625, 1048576.0 * 64);
  };
  // [log]
  s["log.level"] = [](DaemonConfig& c, const std::string& v) {
    c.log.level = parse_enum(v, kLogLevelNames);
  };
}

}  // namespace

void add_setters(Parser& p) {
  add_hand_keys(p);
  add_loop_keys(p);
  add_force_touch_keys(p);
  add_dds_keys(p);
  add_record_log_keys(p);
  for (const auto& [key, setter] : p.setters)
    p.sections.insert(section_of(key));
}

}  // namespace config_detail

std::string_view to_string(RtPolicy p) noexcept {
  return common::name_of(config_detail::kRtPolicyNames, p, "?");
}
std::string_view to_string(GloveTransport t) noexcept {
  return common::name_of(config_detail::kGloveTransportNames, t, "?");
}
std::string_view to_string(ForceDeviceSource k) noexcept {
  return common::name_of(config_detail::kForceDeviceSourceNames, k, "?");
}
std::string_view to_string(FaultScope s) noexcept {
  return common::name_of(config_detail::kFaultScopeNames, s, "?");
}

}  // namespace hapticd::daemon
