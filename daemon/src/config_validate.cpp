// The checks across the configuration's keys, after the file and the overrides: keys required
// together, a two-hand configuration's hands that would share a glove or a device
// (config_impl.hpp).
#include <algorithm>
#include <cstring>
#include <string>
#include <string_view>

#include "config_impl.hpp"

namespace hapticd::daemon::config_detail {
namespace {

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

}  // namespace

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

}  // namespace hapticd::daemon::config_detail
