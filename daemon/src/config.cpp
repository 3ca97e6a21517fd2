#include "hapticd/daemon/config.hpp"

#include <cstring>
#include <fstream>
#include <sstream>
#include <utility>

#include "config_impl.hpp"
#include "hapticd/common/ini.hpp"
#include "hapticd/common/text.hpp"

namespace hapticd::daemon {
namespace config_detail {

std::string Parser::path_value(const std::string& v) const {
  if (v.empty()) return {};
  std::filesystem::path p(v);
  if (p.is_relative()) p = base_dir / p;
  return p.lexically_normal().string();
}

std::string Parser::where(const std::string& key, const std::string& value) const {
  std::ostringstream os;
  if (line == 0)
    os << "--set " << key;
  else
    os << *name << ":" << line;
  os << ": key '" << key << "' = '" << value << "'";
  return os.str();
}

}  // namespace config_detail

namespace {

using config_detail::BadValue;
using config_detail::kUnitSides;
using config_detail::Parser;
using config_detail::section_of;
using config_detail::unit_section;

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
  config_detail::add_setters(p);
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
  config_detail::validate(p.cfg);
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

}  // namespace hapticd::daemon
