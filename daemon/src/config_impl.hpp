// The configuration loader's pieces (internal to hapticd_daemon), shared by its three files:
// config.cpp reads the file and the --set overrides and binds a two-hand configuration's hands;
// config_keys.cpp is the table of every key (its section, its value's syntax and range, the
// field it sets) and the names of the enumerations; config_validate.cpp checks what the keys
// cannot check one by one (keys required together, two hands that would share a device).
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <string>

#include "hapticd/daemon/config.hpp"
#include "hapticd/hand_model/side.hpp"

namespace hapticd::daemon::config_detail {

/// A bad value; the loader adds file, line, key and value to the message.
struct BadValue {
  std::string reason;
};

using Setter = std::function<void(DaemonConfig&, const std::string&)>;

/// The two hands' sections, in the order of DaemonConfig::hands.
constexpr std::array<hand::Side, 2> kUnitSides{hand::Side::kRight, hand::Side::kLeft};

/// "hand.right" or "hand.left".
std::string unit_section(hand::Side side);

/// The section a setter's key belongs to: "hand.right" for "hand.right.glove.device", else what
/// comes before the first dot.
std::string section_of(const std::string& key);

/// One configuration as it is read: the key table, where the current value comes from, and the
/// hands of a two-hand configuration until they are bound to cfg.hands.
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

  /// A path value: relative ones are taken from base_dir (the file's folder, or the working
  /// directory for a --set); empty stays empty.
  [[nodiscard]] std::string path_value(const std::string& v) const;

  /// Where a value was set: "FILE:LINE: key 'K' = 'V'", or for a --set override (line 0)
  /// "--set K: key 'K' = 'V'".
  [[nodiscard]] std::string where(const std::string& key, const std::string& value) const;
};

/// Fills p.setters with every key of the configuration and p.sections with their sections
/// (config_keys.cpp).
void add_setters(Parser& p);

/// The checks across keys, after the file and the overrides; throws ConfigError naming the key
/// (config_validate.cpp).
void validate(const DaemonConfig& c);

}  // namespace hapticd::daemon::config_detail
