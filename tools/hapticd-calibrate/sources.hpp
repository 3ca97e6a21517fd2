// Where hapticd-calibrate gets raw samples from: a small interface, a simulated glove played by a
// scripted user, a real glove through the drivers, and the running daemon over DDS.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>
#include <string_view>

#include "calib_sim.hpp"
#include "hapticd/daemon/dds/security.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/hand_model/sensors.hpp"
#include "hapticd/hand_model/side.hpp"

namespace hapticd::calibrate {

struct RawSample {
  std::uint64_t t_ns = 0;  ///< sample time (CLOCK_MONOTONIC for devices, simulated otherwise)
  hand::RawCounts raw{};   ///< record order
};

/// What the tool is asking of the user right now (only a simulated user listens).
enum class Cue : std::uint8_t { kInstruction, kHold, kDone };

class SampleSource {
 public:
  virtual ~SampleSource() = default;
  [[nodiscard]] virtual int sensor_count() const = 0;
  [[nodiscard]] virtual int bits() const = 0;
  [[nodiscard]] virtual std::string glove_id() const = 0;
  /// The next sample; false with a message when the source stopped (disconnect, timeout).
  virtual bool next(RawSample& out, std::string& error) = 0;
  virtual void cue(std::string_view /*pose*/, Cue /*cue*/) {}
  /// What the link did, for the end of the run ("" when there is nothing to say): a device
  /// source names its records, reconnects and stalls.
  [[nodiscard]] virtual std::string link_report() const { return {}; }
};

/// A user name fit for a file name (the calibration file is USER-HAND-GLOVE.ini): 1 to 64 of
/// letters, digits, _ - and ., and not "." or "..".
inline bool plain_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return s != "." && s != "..";
}

/// The per-user calibration file a run writes (and `adjust` reads) when none is named:
/// $XDG_CONFIG_HOME (else ~/.config, else .)/hapticd/calibration/USER-HAND-GLOVE.ini, GLOVE the
/// source's glove_id().
inline std::string default_calibration_file(const std::string& user, const std::string& hand,
                                            const SampleSource& source) {
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  const char* home = std::getenv("HOME");
  const std::string base = xdg != nullptr && *xdg != '\0' ? std::string(xdg)
                           : home != nullptr              ? std::string(home) + "/.config"
                                                          : std::string(".");
  return base + "/hapticd/calibration/" + user + "-" + hand + "-" + source.glove_id() + ".ini";
}

/// Scripted simulated users.
enum class Script : std::uint8_t {
  kCompliant,  ///< does every pose as asked
  kMover,      ///< fidgets (index knuckle, on and off) through the first try of one pose, then
               ///< complies
  kSkipper,    ///< skips one pose the first time (stays as it was), then complies
};

struct SimSourceOptions {
  std::uint64_t seed = 1;
  Script script = Script::kCompliant;
  std::string script_pose = "b1";  ///< the pose the mover moves in / the skipper skips
  calib_sim::SimOptions sim;
  double rate_hz = 100.0;
  double reaction_s = 0.3;  ///< from having heard the instruction to starting to move
  double move_s = 0.8;      ///< time to get into the pose
  /// The opposition step ("thumb-index", "thumb-middle", "thumb-ring"): the person moves into a
  /// touching pose of `geometry` that this poser finds (null: no opposition poses).
  std::shared_ptr<calib_sim::OppositionPoser> poser;
  hand::HandGeometry geometry = hand::HandGeometry::from_hand_size(0.19, 0.085);
};

/// A simulated glove on a simulated person following a script; sample time starts at 1 s and
/// advances 1/rate per sample, independent of the wall clock.
std::unique_ptr<SampleSource> make_sim_source(const SimSourceOptions& options,
                                              const calib::GloveProfile& glove,
                                              const calib_sim::PoseTruth& truth);

/// A real glove through the drivers: device is "serial:/dev/ttyUSB0", "usb:0403:6001",
/// "tcp:49500" or "tcp:127.0.0.1:49500"; the profile is one of config/devices/*.ini. next() fails
/// after no_data_timeout_s without a record. Throws std::invalid_argument on a bad device string.
/// The glove is bound to `side` (--hand): one whose ?R names the other hand is refused at connect
/// and next() fails naming what it said and --hand (drivers::GloveSessionConfig::expected_side).
std::unique_ptr<SampleSource> make_device_source(const std::string& device,
                                                 const drivers::GloveProfile& profile,
                                                 hand::Side side, double no_data_timeout_s = 5.0);

/// Where to find the running daemon (its [dds] settings) and how long to wait for it.
struct DaemonSourceOptions {
  std::uint32_t domain_id = 0;  ///< hapticd's dds.domain_id
  std::string dds_config;       ///< Cyclone config file; empty = $CYCLONEDDS_URI
  /// DDS Security: off, or the operator enclave (--keystore/--enclave or ROS_SECURITY_*).
  daemon::dds::SecurityConfig security;
  int bits = 8;                    ///< record resolution of the daemon's glove (its device profile)
  double connect_timeout_s = 5.0;  ///< no glove record within this long at start: no daemon
  double no_data_timeout_s = 5.0;  ///< no glove record for this long later: the daemon vanished
  /// The hand being calibrated (--hand): a daemon whose glove said it is the other hand
  /// (hapticd/status glove_hand) is refused before the first pose.
  hand::Side side = hand::Side::kRight;
};

/// What the daemon answered when handed the new calibration.
struct HandOff {
  bool replied = false;  ///< false: no reply within the timeout
  bool ok = false;       ///< the daemon switched to the file
  std::string command;   ///< "set_calibration"
  std::string message;   ///< the daemon's reply message
};

/// The running hapticd as the source: raw glove records from its hapticd/glove_raw topic (DDS,
/// the record order and host timestamps of the daemon's glove), so the capture runs in real time
/// exactly as with a device. The constructor waits (bounded) for the first record and throws
/// std::runtime_error with a plain reason when none comes (no daemon, other domain, no glove).
/// next() fails when records stop for no_data_timeout_s or the daemon leaves DDS.
class DaemonSource : public SampleSource {
 public:
  /// Hands the calibration to the daemon by content (set_calibration with the file's text: the
  /// daemon may be on another host, and its sandbox cannot read this user's files); the daemon
  /// writes it under its state folder for the calibration's user and hand and switches to it.
  /// Waits up to timeout_s for the reply.
  virtual HandOff hand_off(const std::string& calibration_text, double timeout_s) = 0;
};

std::unique_ptr<DaemonSource> make_daemon_source(const DaemonSourceOptions& options);

}  // namespace hapticd::calibrate
