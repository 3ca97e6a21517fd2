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

struct Parser {
  const std::string* name = nullptr;
  std::filesystem::path base_dir;
  std::map<std::string, Setter> setters;  // "section.key"
  std::set<std::string> sections;
  DaemonConfig cfg;
  int line = 0;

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

void add_setters(Parser& p) {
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
  // [glove]
  s["glove.transport"] = [](DaemonConfig& c, const std::string& v) {
    c.glove.transport = parse_enum(v, kGloveTransportNames);
  };
  s["glove.device"] = [](DaemonConfig& c, const std::string& v) { c.glove.device = v; };
  s["glove.profile"] = [&p](DaemonConfig& c, const std::string& v) {
    c.glove.profile = p.path_value(v);
  };
  s["glove.host"] = [](DaemonConfig& c, const std::string& v) {
    if (v.empty()) throw BadValue{"empty host"};
    c.glove.host = v;
  };
  s["glove.port"] = [](DaemonConfig& c, const std::string& v) {
    c.glove.port = static_cast<std::uint16_t>(parse_int(v, 1, 65535));
  };
  s["glove.calibration_file"] = [&p](DaemonConfig& c, const std::string& v) {
    c.glove.calibration_file = p.path_value(v);
  };
  s["glove.calibration_dir"] = [&p](DaemonConfig& c, const std::string& v) {
    if (v.empty()) throw BadValue{"empty folder"};
    c.glove.calibration_dir = p.path_value(v);
  };
  s["glove.expected_info"] = [](DaemonConfig& c, const std::string& v) {
    c.glove.expected_info = v;
  };
  s["glove.expected_version"] = [](DaemonConfig& c, const std::string& v) {
    c.glove.expected_version = v;
  };
  s["glove.side"] = [&p](DaemonConfig& c, const std::string& v) {
    const auto side = hand::side_from_name(v);
    if (!side) throw BadValue{"not one of right|left"};
    c.glove.side = *side;
    c.glove.side_source = p.where("glove.side", v);
  };
  s["glove.deadband"] = [](DaemonConfig& c, const std::string& v) {
    c.glove.deadband = parse_bool(v);
  };
  s["glove.read_timeout_ms"] = [](DaemonConfig& c, const std::string& v) {
    c.glove.read_timeout_ms = static_cast<std::uint32_t>(parse_int(v, 1, 5000));
  };
  // [hand]
  s["hand.constraints_file"] = [&p](DaemonConfig& c, const std::string& v) {
    c.hand.constraints_file = p.path_value(v);
  };
  s["hand.length_m"] = [](DaemonConfig& c, const std::string& v) {
    c.hand.length_m = parse_double(v, 0.10, 0.30);
  };
  s["hand.breadth_m"] = [](DaemonConfig& c, const std::string& v) {
    c.hand.breadth_m = parse_double(v, 0.05, 0.15);
  };
  s["hand.project"] = [](DaemonConfig& c, const std::string& v) { c.hand.project = parse_bool(v); };
  // [wrist] and [fingers]
  for (const char* dev : {"wrist", "fingers"}) {
    auto field = [dev](DaemonConfig& c) -> ForceDeviceConfig& {
      return std::strcmp(dev, "wrist") == 0 ? c.wrist : c.fingers;
    };
    s[std::string(dev) + ".kind"] = [field, &p](DaemonConfig& c, const std::string& v) {
      field(c).kind = parse_enum(v, kForceDeviceSourceNames);
      field(c).config_dir = p.base_dir.string();
    };
    s[std::string(dev) + ".plugin"] = [field, &p](DaemonConfig& c, const std::string& v) {
      // A bare NAME is a shipped plug-in (the loader finds it); anything else is a path.
      const bool bare = v.find('/') == std::string::npos && !v.ends_with(".so");
      field(c).plugin = bare || v.empty() ? v : p.path_value(v);
    };
    s[std::string(dev) + ".plugin_config"] = [field](DaemonConfig& c, const std::string& v) {
      field(c).plugin_config = v;
    };
    s[std::string(dev) + ".plugin_call_budget_us"] = [field](DaemonConfig& c,
                                                             const std::string& v) {
      field(c).plugin_call_budget_us = static_cast<std::uint32_t>(parse_int(v, 10, 100000));
    };
    s[std::string(dev) + ".profile"] = [field, &p](DaemonConfig& c, const std::string& v) {
      field(c).profile = p.path_value(v);
    };
    s[std::string(dev) + ".device"] = [field](DaemonConfig& c, const std::string& v) {
      field(c).device = v;
    };
  }
  s["wrist.sim_motion"] = [&p](DaemonConfig& c, const std::string& v) {
    c.wrist.sim_motion = p.path_value(v);
  };
  // [force]
  s["force.enable_on_start"] = [](DaemonConfig& c, const std::string& v) {
    c.force.enable_on_start = parse_bool(v);
  };
  s["force.settings_file"] = [&p](DaemonConfig& c, const std::string& v) {
    c.force.settings_file = p.path_value(v);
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
    p.sections.insert(key.substr(0, key.find('.')));
}

// One entry of the file: its section must be known, its key one of the setters.
void apply_entry(Parser& p, const common::IniFile& f, const common::IniEntry& e) {
  p.line = e.line;
  const std::string key = e.section + "." + e.key;
  const auto it = p.setters.find(key);
  if (it == p.setters.end()) throw ConfigError(f.message(e, "unknown key"));
  try {
    it->second(p.cfg, e.value);
  } catch (const BadValue& b) {
    throw ConfigError(f.message(e, b.reason));
  }
}

void require(bool ok, const DaemonConfig& c, const std::string& msg) {
  if (!ok) throw ConfigError(c.source + ": " + msg);
}

void validate(const DaemonConfig& c) {
  switch (c.glove.transport) {
    case GloveTransport::kSerial:
      require(!c.glove.device.empty(), c, "key 'glove.device' is required with transport serial");
      break;
    case GloveTransport::kTcp:
      require(c.glove.port != 0, c, "key 'glove.port' is required with transport tcp");
      break;
    case GloveTransport::kUsb:
      // The bridge is chosen by its FTDI serial number, or (empty) the first one found.
      require(c.glove.device.empty() ||
                  (c.glove.device.starts_with("serial:") && c.glove.device.size() > 7),
              c,
              "key 'glove.device' = '" + c.glove.device +
                  "': with transport usb, serial:SERIAL (the FTDI chip's serial number) or empty");
      break;
    case GloveTransport::kNone:
      break;
  }
  if (c.glove.transport != GloveTransport::kNone) {
    require(!c.glove.profile.empty(), c,
            "key 'glove.profile' is required when a glove is configured");
    require(!c.glove.calibration_file.empty(), c,
            "key 'glove.calibration_file' is required when a glove is configured");
  }
  for (const auto* d : {&c.wrist, &c.fingers}) {
    const char* n = d == &c.wrist ? "wrist" : "fingers";
    if (d->kind != ForceDeviceSource::kNone) {
      require(!d->profile.empty(), c,
              std::string("key '") + n + ".profile' is required when " + n + ".kind is not none");
    }
    require(d->kind == ForceDeviceSource::kPlugin || d->plugin.empty(), c,
            std::string("key '") + n + ".plugin' = '" + d->plugin + "': only with " + n +
                ".kind = plugin");
    require(d->kind == ForceDeviceSource::kPlugin || d->plugin_config.empty(), c,
            std::string("key '") + n + ".plugin_config' = '" + d->plugin_config + "': only with " +
                n + ".kind = plugin");
    if (d->kind == ForceDeviceSource::kPlugin) {
      require(!d->plugin.empty(), c,
              std::string("key '") + n + ".plugin' is required when " + n + ".kind is plugin");
    }
    if (d->kind == ForceDeviceSource::kHardware) {
      require(!d->device.empty(), c,
              std::string("key '") + n + ".device' is required when " + n + ".kind is hardware");
    }
  }
  require(c.wrist.sim_motion.empty() || c.wrist.kind == ForceDeviceSource::kSim, c,
          "key 'wrist.sim_motion' = '" + c.wrist.sim_motion + "': only with wrist.kind = sim");
  if (c.wrist.kind != ForceDeviceSource::kNone || c.fingers.kind != ForceDeviceSource::kNone) {
    require(!c.force.settings_file.empty(), c,
            "key 'force.settings_file' is required when a force device is configured");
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

}  // namespace hapticd::daemon
