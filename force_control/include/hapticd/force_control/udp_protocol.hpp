// The datagram protocol between the `udp` force-device plug-in (in hapticd) and
// hapticd-force-bridge (next to the unit), docs/FORCE_DEVICES.md "The UDP protocol".
//
// Framing contract: one packet is one UDP datagram, little-endian, fixed size per type. Every
// packet starts with the same 24-byte header, whose first 8 bytes (magic, version, type) keep
// their place in every version of the protocol, so a peer of another version can always be told
// so. A packet is taken only when all of these hold, else it is rejected, counted by reason and
// never applied: its size is its type's, the magic and version are ours, the type is known, the
// session is the current one, the sequence number is greater than the last taken one of that
// session (a repeated or older packet is "sequence going back"), every number is finite, and each
// value is in its range (a force within the device's limit, a health code of the enum, a unit
// quaternion). Encoders write into caller-owned fixed buffers and decoders read from them: nothing
// here allocates.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace hapticd::force::udp {

inline constexpr std::uint32_t kMagicNumber = 0x44554648;  ///< the bytes "HFUD"
inline constexpr std::uint16_t kProtocolVersion = 1;       ///< this protocol's version
inline constexpr std::size_t kHeaderSize = 24;
inline constexpr std::size_t kMaxPacket = 256;  ///< no packet of version 1 is larger
inline constexpr std::size_t kReasonLen = 64;   ///< a STATE's fault reason, NUL-padded
inline constexpr std::size_t kRefuseLen = 120;  ///< a REFUSE's message, NUL-padded
inline constexpr std::size_t kModelLen = 32;    ///< a WELCOME's device model, NUL-padded

enum class Type : std::uint16_t {
  kHello = 1,    ///< plug-in -> bridge: open a session (its id in the header)
  kWelcome = 2,  ///< bridge -> plug-in: session accepted, the bridge's device and timing
  kRefuse = 3,   ///< bridge -> plug-in: hello refused (version, kind), with the reason
  kCommand = 4,  ///< plug-in -> bridge, each period: the force to hold
  kState = 5,    ///< bridge -> plug-in, each period: the tracked pose, health, what was applied
  kBye = 6,      ///< either way: the session ends now (the bridge zeroes its device)
};

/// Device kinds, as hapticd_force_kind.
inline constexpr std::uint32_t kWrist = 1;
inline constexpr std::uint32_t kFingers = 2;
/// Health codes in a STATE, as hapticd_force_health.
inline constexpr std::uint32_t kHealthConnecting = 1;
inline constexpr std::uint32_t kHealthOk = 2;
inline constexpr std::uint32_t kHealthError = 3;

/// Why a packet was not taken.
enum class Reject : std::size_t {
  kSize,       ///< not its type's size (or shorter than a header, or truncated)
  kMagic,      ///< not "HFUD"
  kVersion,    ///< another protocol version
  kType,       ///< unknown type, or one this side does not take
  kSession,    ///< not the current session
  kSequence,   ///< sequence number not greater than the last taken one
  kNonFinite,  ///< a NaN or an infinity
  kRange,      ///< a value outside its range (force, health, quaternion, kind, timing)
  kCount,
};
inline constexpr std::size_t kRejectCount = static_cast<std::size_t>(Reject::kCount);
/// "wrong size", "bad magic", ...: for messages.
[[nodiscard]] std::string_view reject_name(Reject r) noexcept;

struct Header {
  std::uint16_t version = kProtocolVersion;
  Type type = Type::kHello;
  std::uint32_t session = 0;       ///< the plug-in's id for this session, non-zero
  std::uint32_t seq = 0;           ///< per sender and session, from 1, +1 per packet
  std::uint64_t send_time_ns = 0;  ///< sender's CLOCK_MONOTONIC when sent
};

/// HELLO (48 bytes): the plug-in's device and timing.
struct Hello {
  std::uint32_t kind = kWrist;
  std::uint32_t period_us = 1000;       ///< the daemon's servo period
  std::uint32_t watchdog_periods = 10;  ///< the plug-in's watchdog, in periods
  double max_force_n = 0.0;             ///< the daemon's profile limit
};
/// WELCOME (80 bytes): the bridge's device and timing.
struct Welcome {
  std::uint32_t kind = kWrist;
  std::uint32_t period_us = 1000;       ///< the bridge's loop period
  std::uint32_t watchdog_periods = 10;  ///< the bridge's watchdog, in periods
  double max_force_n = 0.0;             ///< the bridge's profile limit
  std::array<char, kModelLen> model{};  ///< the bridge's profile's model
};
/// REFUSE (152 bytes): why; its header's version is the bridge's own.
struct Refuse {
  std::array<char, kRefuseLen> reason{};
};
/// COMMAND (72 bytes): wrist force (N, world) in force_n[0..2] (3 and 4 zero), or the five
/// finger tensions (N, thumb..little).
struct Command {
  std::array<double, 5> force_n{};
};
/// STATE (216 bytes).
struct State {
  std::uint32_t health = kHealthConnecting;
  std::uint32_t echo_seq = 0;           ///< seq of the last COMMAND applied (0: none yet)
  std::uint64_t echo_send_time_ns = 0;  ///< that COMMAND's send_time_ns (sender's clock: RTT)
  std::uint64_t echo_hold_ns = 0;       ///< from that COMMAND's arrival to this packet's send
  std::uint64_t sample_age_ns = 0;     ///< how long before this packet's send the pose was measured
  std::array<double, 3> position_m{};  ///< wrist, world frame (fingers: zero)
  std::array<double, 4> orientation_wxyz{1.0, 0.0, 0.0, 0.0};  ///< unit quaternion
  std::array<double, 5> applied_n{};      ///< what the bridge last wrote to its device
  std::array<char, kReasonLen> reason{};  ///< the device's fault reason when health is error
};

using Buffer = std::array<std::uint8_t, kMaxPacket>;

/// The header of a sender's next packet of `session`: `seq` is its counter, incremented.
[[nodiscard]] inline Header next_header(Type t, std::uint32_t session, std::uint32_t& seq,
                                        std::uint64_t now_ns) noexcept {
  Header h;
  h.type = t;
  h.session = session;
  h.seq = ++seq;
  h.send_time_ns = now_ns;
  return h;
}

/// The size of a packet of `t`.
[[nodiscard]] std::size_t packet_size(Type t) noexcept;

/// Encoders: the packet into `out`, returning its size.
std::size_t encode(const Header& h, const Hello& b, Buffer& out) noexcept;
std::size_t encode(const Header& h, const Welcome& b, Buffer& out) noexcept;
std::size_t encode(const Header& h, const Refuse& b, Buffer& out) noexcept;
std::size_t encode(const Header& h, const Command& b, Buffer& out) noexcept;
std::size_t encode(const Header& h, const State& b, Buffer& out) noexcept;
std::size_t encode_bye(const Header& h, Buffer& out) noexcept;

/// Copies `text` into a NUL-padded field (cut to fit, always NUL-terminated).
template <std::size_t N>
void put_text(std::array<char, N>& field, std::string_view text) noexcept {
  field.fill('\0');
  const std::size_t n = text.size() < N - 1 ? text.size() : N - 1;
  for (std::size_t i = 0; i < n; ++i)
    field[i] = text[i];
}

/// Reads the header of `bytes`: kSize, kMagic, kType (unknown type) or, when the version is not
/// ours, kVersion (with `h` filled, so a REFUSE of another version can still be read).
/// Returns true when the header is good.
[[nodiscard]] bool decode_header(std::span<const std::uint8_t> bytes, Header& h,
                                 Reject& why) noexcept;

/// Body decoders for a packet whose header decoded: check the size, finiteness and ranges.
/// `max_force_n` bounds a COMMAND: wrist norm (and [3], [4] zero), or each tension in
/// [0, max_force_n], for the device `kind`.
[[nodiscard]] bool decode(std::span<const std::uint8_t> bytes, Hello& b, Reject& why) noexcept;
[[nodiscard]] bool decode(std::span<const std::uint8_t> bytes, Welcome& b, Reject& why) noexcept;
/// A REFUSE of any version: at least its header and the reason field.
[[nodiscard]] bool decode(std::span<const std::uint8_t> bytes, Refuse& b, Reject& why) noexcept;
[[nodiscard]] bool decode(std::span<const std::uint8_t> bytes, std::uint32_t kind,
                          double max_force_n, Command& b, Reject& why) noexcept;
[[nodiscard]] bool decode(std::span<const std::uint8_t> bytes, State& b, Reject& why) noexcept;

/// The most a sequence number may jump in one session: a live session loses fewer packets than its
/// watchdog allows in a row, so a far larger jump is a corrupt or forged packet (taken, it would
/// make every later packet of the session "going back").
inline constexpr std::uint32_t kMaxSequenceJump = 65536;

/// The receiving side of one session's sequence: a packet is taken only when its seq is greater
/// than the last taken one, and by at most kMaxSequenceJump.
class SequenceCheck {
 public:
  void reset() noexcept { last_ = 0; }
  /// True (and remembered) when `seq` is newer; `lost` gets the packets skipped over.
  [[nodiscard]] bool take(std::uint32_t seq, std::uint64_t& lost) noexcept {
    if (seq <= last_ || seq - last_ > kMaxSequenceJump) return false;
    if (last_ != 0) lost += seq - last_ - 1;
    last_ = seq;
    return true;
  }
  [[nodiscard]] std::uint32_t last() const noexcept { return last_; }

 private:
  std::uint32_t last_ = 0;
};

/// What a udp plug-in's handle has counted (the plug-in exports
/// `hapticd_force_udp_stats(void* handle, Stats* out)` beside the ABI's entry point, for tests,
/// benchmarks and diagnostics; it is no part of the force-device ABI).
struct Stats {
  std::uint64_t sent = 0;         ///< packets sent (hello, command, bye)
  std::uint64_t send_failed = 0;  ///< sends the socket did not take (would block, no route)
  std::uint64_t received = 0;     ///< datagrams read
  std::uint64_t taken = 0;        ///< of those, taken (welcome, refuse, state)
  std::array<std::uint64_t, kRejectCount> rejected{};  ///< the others, by reason
  std::uint64_t lost = 0;            ///< states skipped over by the sequence numbers
  std::uint64_t watchdog_trips = 0;  ///< times the watchdog found no state for its periods
  std::uint64_t sessions = 0;        ///< sessions welcomed
  std::uint32_t last_sent_seq = 0;   ///< the last COMMAND's seq
  std::uint32_t last_echo_seq = 0;   ///< the last STATE's echo_seq
  std::uint64_t last_rtt_ns = 0;     ///< the last network round trip (echo, less the bridge's hold)
  std::array<double, 5> last_applied_n{};  ///< the last STATE's applied_n
};
/// The type of the plug-in's `hapticd_force_udp_stats`.
using StatsFn = void (*)(void* handle, Stats* out);
inline constexpr const char* kStatsSymbol = "hapticd_force_udp_stats";

/// "host:port" (numeric IPv4 or a name, port 0..65535) split; false when it is not that.
[[nodiscard]] bool split_host_port(std::string_view text, std::string_view& host,
                                   std::uint16_t& port) noexcept;

}  // namespace hapticd::force::udp
