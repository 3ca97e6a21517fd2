// What the force-device plug-ins of this tree share (internal to force_control/plugins): the
// message copied into the ABI's err / reason buffers, the key=value items of a plugin_config, a
// whole-number one, the items taken by a table of keys that also writes the usage, and the ABI's
// C forwarders to a plug-in's handle class (AbiTable).
#pragma once

#include <cstdint>
#include <cstdio>
#include <exception>
#include <functional>
#include <initializer_list>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hapticd/common/text.hpp"
#include "hapticd/force_control/force_device_abi.h"

namespace hapticd::force::plugins {

/// `what` into the caller's buffer (NUL-terminated, truncated to `len`); nothing for a NULL one.
inline void put(char* buf, std::size_t len, const std::string& what) noexcept {
  if (buf == nullptr || len == 0) return;
  std::snprintf(buf, len, "%s", what.c_str());
}

/// One item of a plugin_config: as written (for messages), its key (all of it without a '='), its
/// value (empty without a '=').
struct ConfigItem {
  std::string item;
  std::string key;
  std::string value;
};

/// The space-separated key=value items of a plugin_config (NULL: none), empty pieces skipped.
inline std::vector<ConfigItem> config_items(const char* config) {
  std::vector<ConfigItem> items;
  for (std::string_view piece :
       hapticd::common::split_trimmed(config != nullptr ? config : "", ' ')) {
    if (piece.empty()) continue;
    std::string item(piece);
    const auto eq = item.find('=');
    std::string key = item.substr(0, eq);
    std::string value = eq == std::string::npos ? std::string() : item.substr(eq + 1);
    items.push_back({std::move(item), std::move(key), std::move(value)});
  }
  return items;
}

/// The value of plugin_config item `item` as a whole number in lo..hi; throws naming the item.
inline std::uint32_t number(const std::string& item, std::string_view value, unsigned long long lo,
                            unsigned long long hi) {
  const auto v = hapticd::common::parse_uint(value);
  if (!v || *v < lo || *v > hi) {
    throw std::runtime_error("plugin_config item '" + item + "': must be a whole number in " +
                             std::to_string(lo) + ".." + std::to_string(hi));
  }
  return static_cast<std::uint32_t>(*v);
}

/// One key a plug-in's plugin_config takes: its name, the form of its value as the plug-in's usage
/// shows it ("HOST:PORT", "N"), and `take`, which sets the plug-in's setting from an item of this
/// key: false when the value is not of that form (the item is then refused with the usage), or a
/// throw of its own naming the item.
struct ConfigKey {
  std::string_view key;
  std::string_view form;
  std::function<bool(const ConfigItem&)> take;
};

/// Every item of a plugin_config (config_items) taken by its key in `keys`. An item of no key, or
/// one its key did not take, throws "plugin_config item 'ITEM': the PLUGIN plug-in takes
/// KEY=FORM, KEY=FORM, ..." (the keys in their order); the keys' own throws pass through.
inline void take_config_items(const char* config, std::string_view plugin,
                              std::initializer_list<ConfigKey> keys) {
  for (const ConfigItem& item : config_items(config)) {
    const ConfigKey* k = nullptr;
    for (const ConfigKey& c : keys) {
      if (c.key == item.key) k = &c;
    }
    if (k != nullptr && k->take(item)) continue;
    std::string usage;
    for (const ConfigKey& c : keys) {
      usage += usage.empty() ? "" : ", ";
      usage += std::string(c.key) + "=" + std::string(c.form);
    }
    throw std::runtime_error("plugin_config item '" + item.item + "': the " + std::string(plugin) +
                             " plug-in takes " + usage);
  }
}

/// A ConfigKey's `take` for a whole number in lo..hi (number()) into `out`.
inline std::function<bool(const ConfigItem&)> whole_number(std::uint32_t& out,
                                                           unsigned long long lo,
                                                           unsigned long long hi) {
  return [&out, lo, hi](const ConfigItem& i) {
    out = number(i.item, i.value, lo, hi);
    return true;
  };
}

/// The ABI's table (force_device_abi.h) for a plug-in whose handle class is `T`: every C call a
/// one-line forwarder generated here. `T` has
///   static void check_config(const char* config, const char* config_dir,
///                            const hapticd_force_profile* profile);           // throws the reason
///   static std::unique_ptr<T> create(const char* config, const char* config_dir,
///                                    const hapticd_force_profile* profile);  // opened; throws
///   int read_wrist(hapticd_force_wrist_sample* out) noexcept;
///   int write_wrist(const double* force_n) noexcept;      // 3 values
///   int write_fingers(const double* tension_n) noexcept;  // 5 values
///   int health() noexcept;
///   int recover() noexcept;
///   void fault_reason(char* buf, std::size_t len) noexcept;
///   void close() noexcept;  // before it is deleted (output to zero, the unit idle)
/// A thrown check or open is the call's message in err (check non-zero, open NULL); a NULL out or
/// command is HAPTICD_FORCE_ERROR before `T` sees it. inject_fault is NULL (a test hook these
/// plug-ins do not have).
template <class T>
struct AbiTable {
  static constexpr hapticd_force_calls calls(const char* name) noexcept {
    return {HAPTICD_FORCE_ABI_VERSION,
            sizeof(hapticd_force_calls),
            name,
            check,
            open,
            read_wrist,
            write_wrist,
            write_fingers,
            health,
            recover,
            fault_reason,
            close,
            nullptr};
  }

  static int check(const char* config, const char* config_dir, const hapticd_force_profile* p,
                   char* err, std::size_t len) noexcept {
    try {
      T::check_config(config, config_dir, p);
      return 0;
    } catch (const std::exception& e) {
      put(err, len, e.what());
      return 1;
    }
  }
  static void* open(const char* config, const char* config_dir, const hapticd_force_profile* p,
                    char* err, std::size_t len) noexcept {
    try {
      return T::create(config, config_dir, p).release();
    } catch (const std::exception& e) {
      put(err, len, e.what());
      return nullptr;
    }
  }
  static int read_wrist(void* h, hapticd_force_wrist_sample* out) noexcept {
    return out == nullptr ? HAPTICD_FORCE_ERROR : of(h)->read_wrist(out);
  }
  static int write_wrist(void* h, const double force_n[3]) noexcept {
    return force_n == nullptr ? HAPTICD_FORCE_ERROR : of(h)->write_wrist(force_n);
  }
  static int write_fingers(void* h, const double tension_n[5]) noexcept {
    return tension_n == nullptr ? HAPTICD_FORCE_ERROR : of(h)->write_fingers(tension_n);
  }
  static int health(void* h) noexcept { return of(h)->health(); }
  static int recover(void* h) noexcept { return of(h)->recover(); }
  static void fault_reason(void* h, char* buf, std::size_t len) noexcept {
    of(h)->fault_reason(buf, len);
  }
  static void close(void* h) noexcept {
    if (h == nullptr) return;
    of(h)->close();
    delete of(h);
  }

 private:
  static T* of(void* h) noexcept { return static_cast<T*>(h); }
};

}  // namespace hapticd::force::plugins
