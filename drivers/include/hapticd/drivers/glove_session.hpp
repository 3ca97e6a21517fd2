// A CyberGlove session: owns a link, brings the glove up, streams records, survives glitches.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "hapticd/drivers/cyberglove_protocol.hpp"
#include "hapticd/drivers/glove_sample.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/status.hpp"
#include "hapticd/drivers/transport.hpp"
#include "hapticd/hand_model/side.hpp"

namespace hapticd::drivers {

/// How the session talks to the glove.
struct GloveSessionConfig {
  GloveProtocol protocol = GloveProtocol::kBinary8;
  double rate_hz = 100.0;     ///< requested record rate
  bool status_byte = true;    ///< U 1
  bool timestamp = false;     ///< D 1
  bool ascii_config = false;  ///< configure with the ASCII dialect ("t", "u", "f") instead of T/U/F
  int expected_sensor_count = 0;  ///< 0: take ?S; 18/22: refuse a glove that says otherwise
  /// The glove's own identity, when given: a glove whose ?i (information string) or ?V (firmware
  /// version) answers otherwise is refused at connect (kProtocolError, last_error() naming both);
  /// another glove on this port is not streamed as if it were this one. Empty: not checked.
  std::string expected_info;
  std::string expected_version;
  /// The hand the glove is bound to: a glove whose ?R names the other hand is refused at connect
  /// (kProtocolError, last_error() naming what the glove said and expected_side_source) and not
  /// streamed, so a left glove is never posed as a right hand. A glove that does not answer ?R
  /// cannot be checked and is taken. nullopt: not checked.
  std::optional<hand::Side> expected_side;
  /// Where expected_side comes from, for that message ("hapticd.ini:40: key 'glove.side' =
  /// 'right'"); empty: "bound as right".
  std::string expected_side_source;
  int stall_periods = 5;  ///< no record for this many periods = stall -> reconnect
  std::int64_t reply_timeout_ns = 200'000'000;  ///< per probe/config reply
  std::int64_t backoff_min_ns = 50'000'000;     ///< first reconnect delay
  std::int64_t backoff_max_ns = 250'000'000;    ///< reconnect delay cap (doubles up to it)
  std::int64_t start_grace_ns = 500'000'000;    ///< time allowed for the first record
};

/// Fill a session config from a glove profile (rate, status/timestamp bytes, stall periods).
GloveSessionConfig session_config_from(const GloveProfile& profile);

/// What the probe learned about the glove.
struct GloveInfo {
  int sensor_count = 0;            ///< from ?S (or 22 for CG3 16-bit)
  int right_hand = -1;             ///< ?R: 1 right, 0 left, -1 unknown
  int glove_status = -1;           ///< ?G: bit0 initialised, bit1 plugged (3 = ready), -1 unknown
  std::array<char, 96> info{};     ///< ?i, NUL-terminated ("" if it gave none)
  std::array<char, 32> version{};  ///< ?V, NUL-terminated
  double configured_rate_hz = 0.0;
};

/// The hand a glove says it is for: ?R answers 1 for a right glove; any other answer is a left
/// glove (its 0 would end the reply, so it arrives empty; the simulator sends 2). nullopt when it
/// gave no answer (right_hand -1).
std::optional<hand::Side> glove_side(const GloveInfo& info) noexcept;

/// Session state, readable from any thread.
enum class SessionState : std::uint8_t {
  kIdle = 0,      ///< not started
  kConnecting,    ///< opening / probing / configuring
  kStreaming,     ///< records flowing
  kReconnecting,  ///< lost the glove, waiting for the backoff to retry
  kStopped,       ///< stop() called
};
std::string_view session_state_name(SessionState s) noexcept;

/// Counters, readable from any thread (snapshot).
struct GloveCounters {
  std::uint64_t records = 0;         ///< records delivered
  std::uint64_t dropped_frames = 0;  ///< frames rejected by the parser
  std::uint64_t resyncs = 0;         ///< times the parser had to skip bytes to find a frame
  std::uint64_t reconnects = 0;      ///< successful re-connections after a loss
  std::uint64_t stalls = 0;          ///< stalls detected
  std::uint64_t disconnects = 0;     ///< link losses reported by the transport
  std::uint64_t error_records = 0;   ///< records carrying a glove error code
  std::uint64_t connect_failures = 0;
};

/// Drives one glove. Meant for one acquisition thread calling read() in a loop (blocking with a
/// timeout, never on the servo thread); counters(), state() and info() may be called from others.
/// read() never throws; connection set-up allocates nothing per record.
class GloveSession {
 public:
  using TransportFactory = std::function<std::unique_ptr<Transport>()>;

  /// The factory is called once, on the first read() (again only if it threw or returned null);
  /// the session then open()s and close()s that transport for every (re)connection.
  GloveSession(TransportFactory factory, GloveSessionConfig config);
  GloveSession(std::unique_ptr<Transport> transport, GloveSessionConfig config);
  ~GloveSession();
  GloveSession(const GloveSession&) = delete;
  GloveSession& operator=(const GloveSession&) = delete;

  /// Wait up to timeout_ns for the next record. Connects (and reconnects with backoff) as needed.
  /// kOk: `out` holds a record. kTimeout: none yet (the glove may be reconnecting: see state()).
  /// kProtocolError: the glove answered but refused the configuration (see last_error()).
  Status read(GloveSample& out, std::int64_t timeout_ns) noexcept;

  /// Stop streaming (sends ^C) and close the link; any thread. A read() in progress returns
  /// kNotActive within about 50 ms (or the connect attempt it is in), and so does every later one.
  void stop() noexcept;

  [[nodiscard]] SessionState state() const noexcept { return state_.load(); }
  [[nodiscard]] GloveCounters counters() const noexcept;
  /// Snapshot of the probe results (valid once state() has been kStreaming).
  [[nodiscard]] GloveInfo info() const noexcept;
  /// Measured record rate over the last second of records (0 before).
  [[nodiscard]] double measured_rate_hz() const noexcept { return rate_hz_.load(); }
  [[nodiscard]] std::string last_error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<SessionState> state_{SessionState::kIdle};
  std::atomic<double> rate_hz_{0.0};
};

/// CLOCK_MONOTONIC in nanoseconds.
std::uint64_t monotonic_ns() noexcept;

}  // namespace hapticd::drivers
