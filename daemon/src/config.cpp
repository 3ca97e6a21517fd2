#include "hapticd/daemon/config.hpp"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "hapticd/collision/scene.hpp"
#include "hapticd/common/ini.hpp"
#include "hapticd/common/names.hpp"
#include "hapticd/common/text.hpp"
#include "hapticd/daemon/bag/topics.hpp"
#include "hapticd/hand_model/side.hpp"

namespace hapticd::daemon {
namespace {

/// A bad value; the loader adds file, line, key and value to the message.
struct BadValue {
  std::string reason;
};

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

using Setter = std::function<void(DaemonConfig&, const std::string&)>;

/// The parts of one hand that the [glove], [hand], [wrist] and [fingers] keys set: a one-hand
/// configuration's own fields, or one HandUnitConfig of a two-hand one ([hand.right], [hand.left]).
struct UnitRef {
  GloveConfig& glove;
  HandConfig& hand;
  ForceDeviceConfig& wrist;
  ForceDeviceConfig& fingers;
};
using UnitSetter = std::function<void(UnitRef, const std::string&)>;

/// The two hands' sections, in the order of DaemonConfig::hands.
constexpr std::array<hand::Side, 2> kUnitSides{hand::Side::kRight, hand::Side::kLeft};

std::string unit_section(hand::Side side) {
  return "hand." + std::string(hand::side_name(side));
}

/// The section a setter's key belongs to: "hand.right" for "hand.right.glove.device", else what
/// comes before the first dot.
std::string section_of(const std::string& key) {
  for (const auto side : kUnitSides) {
    const auto sec = unit_section(side);
    if (key.starts_with(sec + ".")) return sec;
  }
  return key.substr(0, key.find('.'));
}

struct Parser {
  const std::string* name = nullptr;
  std::filesystem::path base_dir;
  std::map<std::string, Setter> setters;  // "section.key"
  std::set<std::string> sections;
  DaemonConfig cfg;
  int line = 0;
  /// The hands of a two-hand configuration as they are read; `unit_where` says where each was
  /// first named (its section header or a --set), empty while it was not.
  std::array<HandUnitConfig, 2> units;
  std::array<std::string, 2> unit_where;
  /// Where the first one-hand section or key ([glove], [hand], [wrist], [fingers]) was given.
  std::string one_hand_where;

  [[nodiscard]] std::string path_value(const std::string& v) const {
    if (v.empty()) return {};
    std::filesystem::path p(v);
    if (p.is_relative()) p = base_dir / p;
    return p.lexically_normal().string();
  }

  /// Where a value was set: "FILE:LINE: key 'K' = 'V'", or for a --set override (line 0)
  /// "--set K: key 'K' = 'V'".
  std::string where(const std::string& key, const std::string& value) const {
    std::ostringstream os;
    if (line == 0)
      os << "--set " << key;
    else
      os << *name << ":" << line;
    os << ": key '" << key << "' = '" << value << "'";
    return os.str();
  }
};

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

void add_setters(Parser& p) {
  auto& s = p.setters;
  // The hand's keys: in the one-hand sections ([glove] ...) on the configuration's own fields, and
  // in [hand.right] / [hand.left] (hand.right.glove.device, hand.right.length_m, ...) on that
  // hand's unit. A one-hand key notes where it was given (refused beside two hands).
  for (const auto& [key, set] : unit_setters(p)) {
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
  for (const auto& [key, setter] : s)
    p.sections.insert(section_of(key));
}

// One entry of the file: its section must be known, its key one of the setters.
void apply_entry(Parser& p, const common::IniFile& f, const common::IniEntry& e) {
  p.line = e.line;
  const std::string key = e.section + "." + e.key;
  const auto it = p.setters.find(key);
  // [hand] right.glove.device is not [hand.right] glove.device.
  if (it == p.setters.end() || section_of(key) != e.section) {
    throw ConfigError(f.message(e, "unknown key"));
  }
  try {
    it->second(p.cfg, e.value);
  } catch (const BadValue& b) {
    throw ConfigError(f.message(e, b.reason));
  }
}

void require(bool ok, const DaemonConfig& c, const std::string& msg) {
  if (!ok) throw ConfigError(c.source + ": " + msg);
}

/// One hand's keys: `prefix` is "" for a one-hand configuration, "hand.right." or "hand.left." for
/// a hand of a two-hand one (its keys' names in the messages).
void validate_unit(const DaemonConfig& c, const GloveConfig& glove, const ForceDeviceConfig& wrist,
                   const ForceDeviceConfig& fingers, const std::string& prefix) {
  switch (glove.transport) {
    case GloveTransport::kSerial:
      require(!glove.device.empty(), c,
              "key '" + prefix + "glove.device' is required with transport serial");
      break;
    case GloveTransport::kTcp:
      require(glove.port != 0, c, "key '" + prefix + "glove.port' is required with transport tcp");
      break;
    case GloveTransport::kUsb:
      // The bridge is chosen by its FTDI serial number, or (empty) the first one found.
      require(
          glove.device.empty() || (glove.device.starts_with("serial:") && glove.device.size() > 7),
          c,
          "key '" + prefix + "glove.device' = '" + glove.device +
              "': with transport usb, serial:SERIAL (the FTDI chip's serial number) or empty");
      break;
    case GloveTransport::kNone:
      break;
  }
  if (glove.transport != GloveTransport::kNone) {
    require(!glove.profile.empty(), c,
            "key '" + prefix + "glove.profile' is required when a glove is configured");
    require(!glove.calibration_file.empty(), c,
            "key '" + prefix + "glove.calibration_file' is required when a glove is configured");
  }
  for (const auto* d : {&wrist, &fingers}) {
    const std::string n = prefix + (d == &wrist ? "wrist" : "fingers");
    if (d->kind != ForceDeviceSource::kNone) {
      require(!d->profile.empty(), c,
              "key '" + n + ".profile' is required when " + n + ".kind is not none");
    }
    require(d->kind == ForceDeviceSource::kPlugin || d->plugin.empty(), c,
            "key '" + n + ".plugin' = '" + d->plugin + "': only with " + n + ".kind = plugin");
    require(d->kind == ForceDeviceSource::kPlugin || d->plugin_config.empty(), c,
            "key '" + n + ".plugin_config' = '" + d->plugin_config + "': only with " + n +
                ".kind = plugin");
    if (d->kind == ForceDeviceSource::kPlugin) {
      require(!d->plugin.empty(), c,
              "key '" + n + ".plugin' is required when " + n + ".kind is plugin");
    }
    if (d->kind == ForceDeviceSource::kHardware) {
      require(!d->device.empty(), c,
              "key '" + n + ".device' is required when " + n + ".kind is hardware");
    }
  }
  require(wrist.sim_motion.empty() || wrist.kind == ForceDeviceSource::kSim, c,
          "key '" + prefix + "wrist.sim_motion' = '" + wrist.sim_motion + "': only with " + prefix +
              "wrist.kind = sim");
  if (wrist.kind != ForceDeviceSource::kNone || fingers.kind != ForceDeviceSource::kNone) {
    require(!c.force.settings_file.empty(), c,
            "key 'force.settings_file' is required when a force device is configured");
  }
}

/// A tty name the kernel hands out in the order devices appear (/dev/ttyUSB0, /dev/ttyACM1): which
/// glove it is depends on which was plugged in first.
bool discovery_order_tty(const std::string& device) {
  for (const std::string_view stem : {"/dev/ttyUSB", "/dev/ttyACM"}) {
    if (!device.starts_with(stem)) continue;
    const auto rest = std::string_view(device).substr(stem.size());
    return !rest.empty() &&
           std::all_of(rest.begin(), rest.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
  }
  return false;
}

/// A two-hand configuration: each hand has its glove, bound to its side by identity, and no
/// device, port or calibration file is named by both hands.
void validate_two_hands(const DaemonConfig& c) {
  std::array<std::string, 2> prefix;
  for (std::size_t i = 0; i < c.hands.size(); ++i) {
    const auto& u = c.hands[i];
    prefix[i] = unit_section(u.side) + ".";
    const std::string key = prefix[i] + "glove.";
    require(u.glove.transport != GloveTransport::kNone, c,
            "key '" + key +
                "transport' = 'none': each hand of a two-hand configuration has its "
                "glove (serial, tcp or usb)");
    if (u.glove.transport == GloveTransport::kSerial) {
      require(!discovery_order_tty(u.glove.device), c,
              "key '" + key + "device' = '" + u.glove.device +
                  "': names the port by discovery order (the kernel numbers ttyUSB/ttyACM as they "
                  "appear), so the gloves could swap hands: bind it by identity, "
                  "/dev/serial/by-id/... (or /dev/serial/by-path/...)");
    }
    if (u.glove.transport == GloveTransport::kUsb) {
      require(!u.glove.device.empty(), c,
              "key '" + key +
                  "device' = '': with two hands each USB glove is bound by its FTDI serial number "
                  "(serial:SERIAL), never the first bridge found");
    }
  }
  const auto& r = c.hands[0];
  const auto& l = c.hands[1];
  const auto both = [&](const std::string& key, const std::string& value, const std::string& what) {
    throw ConfigError(c.source + ": key '" + prefix[0] + key + "' and key '" + prefix[1] + key +
                      "' = '" + value + "': " + what);
  };
  if (r.glove.transport == l.glove.transport) {
    if (r.glove.transport == GloveTransport::kTcp && r.glove.port == l.glove.port &&
        r.glove.host == l.glove.host) {
      both("glove.port", std::to_string(r.glove.port),
           "both hands' gloves on one address: each glove has its own port");
    }
    if (r.glove.transport != GloveTransport::kTcp && r.glove.device == l.glove.device) {
      both("glove.device", r.glove.device, "one glove cannot be both hands");
    }
  }
  if (r.glove.calibration_file == l.glove.calibration_file) {
    both("glove.calibration_file", r.glove.calibration_file,
         "a calibration is of one hand (its `hand`): each hand has its own file");
  }
  for (const char* dev : {"wrist", "fingers"}) {
    const bool is_wrist = std::strcmp(dev, "wrist") == 0;
    const auto& a = is_wrist ? r.wrist : r.fingers;
    const auto& b = is_wrist ? l.wrist : l.fingers;
    if (a.kind == ForceDeviceSource::kHardware && b.kind == ForceDeviceSource::kHardware &&
        a.device == b.device) {
      both(std::string(dev) + ".device", a.device, "one device cannot serve both hands");
    }
    // The `sim` plug-in simulates a device per open; any other plug-in is opened on hardware its
    // configuration names, so the same configuration twice would drive one device from both hands.
    if (a.kind == ForceDeviceSource::kPlugin && b.kind == ForceDeviceSource::kPlugin &&
        a.plugin == b.plugin && a.plugin != "sim" && a.plugin_config == b.plugin_config) {
      both(std::string(dev) + ".plugin_config", a.plugin_config,
           "the same plug-in (" + a.plugin +
               ") with the same configuration would drive one device from both hands");
    }
  }
}

void validate(const DaemonConfig& c) {
  if (c.hands.empty()) {
    validate_unit(c, c.glove, c.wrist, c.fingers, "");
  } else {
    for (const auto& u : c.hands)
      validate_unit(c, u.glove, u.wrist, u.fingers, unit_section(u.side) + ".");
    validate_two_hands(c);
  }
  const double period_ms = 1000.0 / c.loop.rate_hz;
  require(c.loop.stale_timeout_ms >= 2.0 * period_ms, c,
          "key 'loop.stale_timeout_ms' must be at least two servo periods");
  require(c.record.total_size_mib >= c.record.bag_size_mib, c,
          "key 'record.total_size_mib' must be at least record.bag_size_mib");
  require(!c.dds.security_enforce || !c.dds.keystore.empty(), c,
          "key 'dds.keystore' is required with dds.security = enforce (make one with "
          "hapticd-keystore, docs/SECURITY.md)");
}

/// After the file and the overrides: the hands of a two-hand configuration into cfg.hands, each
/// bound to its section's side, or errors when they are half given or mixed with the one-hand
/// sections.
void finish_hands(Parser& p) {
  const bool right = !p.unit_where[0].empty();
  const bool left = !p.unit_where[1].empty();
  if (!right && !left) return;
  if (right != left) {
    const std::size_t given = right ? 0 : 1;
    const std::string missing = unit_section(kUnitSides[1 - given]);
    // "FILE:LINE: [hand.left] without ...", or after a --set's key "...: [hand.left] without".
    const std::string named = "[" + unit_section(kUnitSides[given]) + "]";
    const std::string& w = p.unit_where[given];
    throw ConfigError((w.ends_with(named) ? w : w + ": " + named) + " without [" + missing +
                      "]: a two-hand configuration names both hands; one hand is configured in "
                      "[glove] (glove.side = left for a left one), [hand], [wrist] and [fingers]");
  }
  if (!p.one_hand_where.empty()) {
    throw ConfigError(p.one_hand_where +
                      ": a one-hand section beside [hand.right] and [hand.left]: in a two-hand "
                      "configuration each hand's glove, model and force devices are keys of its "
                      "own section (hand.right.glove.device, hand.left.wrist.kind, ...)");
  }
  for (std::size_t i = 0; i < kUnitSides.size(); ++i) {
    auto& u = p.units[i];
    u.side = kUnitSides[i];
    u.glove.side = u.side;
    // "FILE:LINE: [hand.left]", or where its first key was set when no header named it (--set).
    const auto& w = p.unit_where[i];
    const auto key_at = w.find(": key ");
    u.glove.side_source =
        key_at == std::string::npos ? w : w.substr(0, key_at) + ": [" + unit_section(u.side) + "]";
    p.cfg.hands.push_back(std::move(u));
  }
}

}  // namespace

DaemonConfig parse_config(std::string_view text, const std::string& name,
                          const std::filesystem::path& base_dir,
                          const std::vector<std::string>& overrides) {
  Parser p;
  p.name = &name;
  p.base_dir = base_dir;
  p.cfg.source = name;
  add_setters(p);
  common::IniFile f;
  try {
    f = common::IniFile::parse(text, name);
  } catch (const std::runtime_error& e) {
    throw ConfigError(e.what());
  }
  for (const auto& sec : f.sections()) {
    if (!p.sections.contains(sec.name)) {
      throw ConfigError(name + ":" + std::to_string(sec.line) + ": unknown section [" + sec.name +
                        "]");
    }
    // Where each hand's section (or a one-hand one) begins, even when it holds no key.
    const std::string header = name + ":" + std::to_string(sec.line) + ": [" + sec.name + "]";
    for (std::size_t i = 0; i < kUnitSides.size(); ++i) {
      if (sec.name == unit_section(kUnitSides[i]) && p.unit_where[i].empty()) {
        p.unit_where[i] = header;
      }
    }
    for (const char* one : {"glove", "hand", "wrist", "fingers"}) {
      if (sec.name == one && p.one_hand_where.empty()) p.one_hand_where = header;
    }
    for (const auto& e : sec.entries)
      apply_entry(p, f, e);
  }
  // Command-line overrides: "section.key=value", paths relative to the working directory.
  p.base_dir = std::filesystem::current_path();
  p.line = 0;  // where(): "--set KEY"
  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    const std::string key(common::trim(o.substr(0, eq)));
    const std::string val(eq == std::string::npos ? std::string_view()
                                                  : common::trim(o.substr(eq + 1)));
    const std::string where = "--set " + key + ": key '" + key + "' = '" + val + "'";
    if (eq == std::string::npos) throw ConfigError("--set '" + o + "': expected section.key=value");
    const auto it = p.setters.find(key);
    if (it == p.setters.end()) throw ConfigError(where + ": unknown key");
    try {
      it->second(p.cfg, val);
    } catch (const BadValue& e) {
      throw ConfigError(where + ": " + e.reason);
    }
  }
  if (p.cfg.glove.side_source.empty()) {
    p.cfg.glove.side_source = name + ": key 'glove.side' = 'right' (not set: the default)";
  }
  finish_hands(p);
  validate(p.cfg);
  return std::move(p.cfg);
}

DaemonConfig load_config(const std::filesystem::path& path,
                         const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path.string() + ": cannot open: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path.string() + ": read error");
  const auto dir = std::filesystem::absolute(path).parent_path();
  return parse_config(ss.str(), path.string(), dir, overrides);
}

std::string_view to_string(RtPolicy p) noexcept {
  return common::name_of(kRtPolicyNames, p, "?");
}
std::string_view to_string(GloveTransport t) noexcept {
  return common::name_of(kGloveTransportNames, t, "?");
}
std::string_view to_string(ForceDeviceSource k) noexcept {
  return common::name_of(kForceDeviceSourceNames, k, "?");
}
std::string_view to_string(FaultScope s) noexcept {
  return common::name_of(kFaultScopeNames, s, "?");
}

}  // namespace hapticd::daemon
