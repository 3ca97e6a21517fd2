// The daemon's configuration: one INI file (config/hapticd.ini documents every key in place).
// Loading is strict: an unknown section or key, a duplicate key or a bad value is an error whose
// message names the file, the line, the key and the value.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hapticd/collision/scene.hpp"
#include "hapticd/hand_model/side.hpp"

namespace hapticd::daemon {

/// A configuration error: the message reads "file:line: key 'section.key' = 'value': reason".
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What to do when a real-time request (SCHED_FIFO, mlockall, affinity) is refused.
enum class RtPolicy : std::uint8_t {
  kEnforce,  ///< refuse to start
  kIgnore,   ///< log what was refused and run without it
};

enum class GloveTransport : std::uint8_t { kNone, kSerial, kTcp, kUsb };

/// Where a force device comes from (its kind, wrist or finger, is drivers::ForceDeviceKind, read
/// from its profile).
enum class ForceDeviceSource : std::uint8_t {
  kNone,      ///< not present: no force is sent, the wrist pose is the configured fixed pose
  kSim,       ///< the `sim` plug-in (kind = plugin, plugin = sim; sim_motion its motion=)
  kHardware,  ///< a real device driven in-process: none in this build (a plug-in drives one)
  kPlugin,    ///< a force-device plug-in (`plugin`, `plugin_config`; docs/FORCE_DEVICES.md)
};

struct LoopConfig {
  double rate_hz = 1000.0;                     ///< servo loop rate (Hz), 100..10000
  std::uint32_t stale_timeout_ms = 100;        ///< no glove record for this long: hand state stale
  std::uint32_t diagnostics_period_ms = 1000;  ///< loop diagnostics publish/log period
};

struct RealtimeConfig {
  RtPolicy policy = RtPolicy::kIgnore;
  int servo_priority = 80;        ///< SCHED_FIFO priority of the servo thread (1..99, 0 = none)
  int acquisition_priority = 70;  ///< SCHED_FIFO priority of the acquisition threads (0 = none)
  int publisher_priority = 10;    ///< SCHED_FIFO priority of the DDS publisher thread (0 = none)
  std::vector<int> servo_cpus;    ///< CPU affinity of the servo thread (empty: any CPU)
  bool lock_memory = true;        ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  std::uint32_t stack_prefault_kib = 256;  ///< stack touched at servo start (KiB)
};

struct GloveConfig {
  GloveTransport transport = GloveTransport::kNone;
  std::string profile;             ///< glove model profile (config/devices/*.ini), absolute
  std::string device;              ///< serial: tty path; usb: serial:SERIAL or empty
  std::string host = "127.0.0.1";  ///< tcp: address the daemon listens on for the glove
  std::uint16_t port = 0;          ///< tcp: port
  std::string calibration_file;    ///< absolute (resolved against the config file's folder)
  /// Where set_calibration writes the calibrations handed over (USER-HAND.ini), absolute.
  std::string calibration_dir = "/var/lib/hapticd/calibrations";
  std::string expected_info;     ///< the glove's ?i must answer this (empty: not checked)
  std::string expected_version;  ///< the glove's ?V must answer this (empty: not checked)
  /// glove.side: the hand this glove is bound to (restart). Its ?R must not name the other hand;
  /// the hand model is this side's; the calibration must be this side's (its `hand`).
  hand::Side side = hand::Side::kRight;
  /// Where `side` was set, for messages: "FILE:LINE: key 'glove.side' = 'left'", "--set
  /// glove.side: ...", or "FILE: key 'glove.side' = 'right' (not set: the default)".
  std::string side_source;
  bool deadband = true;                ///< +/-1 count hold filter on raw counts
  std::uint32_t read_timeout_ms = 50;  ///< acquisition read timeout
};

struct HandConfig {
  std::string constraints_file;  ///< absolute path to the anatomical constraints
  double length_m = 0.19;        ///< hand length, wrist crease to middle fingertip (m)
  double breadth_m = 0.085;      ///< hand breadth across the MP joints (m)
  bool project = true;           ///< project measured angles onto the constraints
};

struct ForceDeviceConfig {
  ForceDeviceSource kind = ForceDeviceSource::kNone;  ///< key `kind`: none, sim, plugin, hardware
  std::string profile;  ///< absolute path to the capability profile (config/devices/*.ini)
  std::string device;   ///< hardware: connection (device path or host:port); sim: unused
  /// wrist, kind sim only: scripted motion of the simulated user's wrist (config/motions/*.ini,
  /// absolute); empty: the wrist rests at the centre of the profile's workspace.
  std::string sim_motion;
  /// kind plugin: the plug-in, a bare NAME (hapticd-force-NAME.so next to hapticd, then the
  /// install's plug-in folder) or a path (relative to the configuration file's folder).
  std::string plugin;
  std::string plugin_config;  ///< kind plugin: handed to the plug-in's open as it is
  std::string config_dir;     ///< the configuration file's folder (the plug-in's relative paths)
  /// A plug-in's servo-side call may take this long (us); three overruns in a row fault it.
  std::uint32_t plugin_call_budget_us = 500;
};

/// force.fault_zeroes, two hands only: what a fault in one hand zeroes. That hand's forces ramp to
/// zero whatever this says (its own force controller latched the fault).
enum class FaultScope : std::uint8_t {
  kBoth,  ///< both hands' forces (the default: a user holding an object with both hands should not
          ///< feel one side vanish while the other still pushes)
  kOwn,   ///< only the faulted hand's; the other hand's forces go on
};

struct ForceConfig {
  bool enable_on_start = false;  ///< forces on without an explicit enable command
  std::string settings_file;     ///< force_control settings (ramps, fault handling), absolute
  FaultScope fault_zeroes = FaultScope::kBoth;  ///< force.fault_zeroes: both | own (two hands)
};

/// The [touch] section: the scene, and how its meshes are imported, as collision's MeshLimits
/// (the touch world's own tolerances are collision::TouchConfig, at their defaults).
struct TouchSceneConfig {
  std::string scene;  ///< absolute path to the scene file; empty: no touch world
  /// touch.mesh_importer: importer_path, hapticd-mesh-import (absolute) that imports each mesh in a
  /// bounded process of its own (empty: the one next to the running hapticd);
  /// touch.mesh_import_timeout_s: import_timeout_s, per mesh, then the importer is killed;
  /// touch.mesh_import_memory_mib: import_memory_bytes, the importer's address-space limit.
  /// The other limits are collision's defaults; on_wait is set per load.
  collision::MeshLimits mesh;
};

struct DdsConfig {
  std::uint32_t domain_id = 0;  ///< DDS domain (0..232)
  std::string config_file;      ///< Cyclone XML config (absolute); empty: CYCLONEDDS_URI/defaults
  bool ros2_mirrors = true;     ///< also publish rt/hapticd/joint_states, wrist_pose, wrist_wrench
  /// dds.security: off | enforce (DDS Security with the enclave below, docs/SECURITY.md).
  bool security_enforce = false;
  std::string keystore;                     ///< dds.keystore: the keystore folder (absolute)
  std::string enclave = "/hapticd/daemon";  ///< dds.enclave: the daemon's enclave in it
  /// dds.allow_insecure_network: start with security off on a non-loopback interface.
  bool allow_insecure_network = false;
};

/// The [record] section: the daemon records its own topics into rosbag2 bags (docs/RECORDING.md,
/// "The daemon records itself"), in a thread of its own, off the servo.
struct RecordConfig {
  bool enabled = false;                              ///< record.enabled (off by default)
  std::string folder = "/var/lib/hapticd/sessions";  ///< where the session bags go, absolute
  std::vector<std::string> topics;  ///< short names (glove_raw, hand_state, ...); empty: every one
  double bag_size_mib = 1024;       ///< a bag this large is closed and the next one begun
  /// The folder's whole size (earlier sessions included) at which recording stops (the daemon
  /// goes on): a workstation's disk never fills with sessions.
  double total_size_mib = 10240;
  bool operator==(const RecordConfig&) const = default;
};

enum class LogLevel : std::uint8_t { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

struct LogConfig {
  LogLevel level = LogLevel::kInfo;
};

/// One hand of a two-hand configuration, section [hand.right] or [hand.left]: its glove
/// (hand.SIDE.glove.*, the [glove] keys but side, which the section gives), its model
/// (hand.SIDE.constraints_file, length_m, breadth_m, project: the [hand] keys) and its force
/// devices (hand.SIDE.wrist.*, hand.SIDE.fingers.*: the [wrist] and [fingers] keys). Each device is
/// bound to its side by identity (a by-id or by-path tty, a USB serial number, its own TCP port,
/// its own plug-in configuration), never by discovery order (config.cpp checks).
struct HandUnitConfig {
  hand::Side side = hand::Side::kRight;
  GloveConfig glove;  ///< glove.side = side, glove.side_source names the section
  HandConfig hand;
  ForceDeviceConfig wrist;
  ForceDeviceConfig fingers;
};

/// The whole configuration. Relative paths in the file are resolved against the file's folder.
/// A one-hand configuration has its hand in glove, hand, wrist and fingers ([glove], [hand],
/// [wrist], [fingers]) and `hands` empty; a two-hand one has both in `hands` (sections
/// [hand.right] and [hand.left]; the one-hand sections are then refused and glove, hand, wrist and
/// fingers stay at their defaults: no glove, no force device).
struct DaemonConfig {
  std::string source;  ///< the file this came from
  LoopConfig loop;
  RealtimeConfig realtime;
  GloveConfig glove;
  HandConfig hand;
  ForceDeviceConfig wrist;
  ForceDeviceConfig fingers;
  ForceConfig force;
  /// [hand.right] and [hand.left], right first; empty in a one-hand configuration.
  std::vector<HandUnitConfig> hands;
  TouchSceneConfig touch;
  DdsConfig dds;
  RecordConfig record;
  LogConfig log;
};

/// Loads and validates a config file, then applies `overrides` ("section.key=value", as given
/// to hapticd --set; relative paths there resolve against the working directory). Throws
/// ConfigError (file, line, key, value in the message).
DaemonConfig load_config(const std::filesystem::path& path,
                         const std::vector<std::string>& overrides = {});

/// Parses config text; `name` is used in messages and relative paths resolve against `base_dir`.
DaemonConfig parse_config(std::string_view text, const std::string& name,
                          const std::filesystem::path& base_dir,
                          const std::vector<std::string>& overrides = {});

std::string_view to_string(RtPolicy p) noexcept;
std::string_view to_string(GloveTransport t) noexcept;
std::string_view to_string(ForceDeviceSource k) noexcept;
std::string_view to_string(FaultScope s) noexcept;

}  // namespace hapticd::daemon
