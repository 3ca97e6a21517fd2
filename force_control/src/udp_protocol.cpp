#include "hapticd/force_control/udp_protocol.hpp"

#include <array>
#include <bit>
#include <cmath>

#include "hapticd/common/names.hpp"
#include "hapticd/common/text.hpp"

namespace hapticd::force::udp {
namespace {

constexpr std::size_t kHelloSize = kHeaderSize + 24;
constexpr std::size_t kWelcomeSize = kHeaderSize + 24 + kModelLen;
constexpr std::size_t kRefuseSize = kHeaderSize + 8 + kRefuseLen;
constexpr std::size_t kCommandSize = kHeaderSize + 48;
constexpr std::size_t kStateSize = kHeaderSize + 32 + 8 * (3 + 4 + 5) + kReasonLen;
static_assert(kStateSize <= kMaxPacket && kRefuseSize <= kMaxPacket);

/// Little-endian writer over a fixed buffer.
class Out {
 public:
  explicit Out(Buffer& b) : b_(b) {}
  void u16(std::uint16_t v) noexcept {
    for (int i = 0; i < 2; ++i)
      b_[n_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void u32(std::uint32_t v) noexcept {
    for (int i = 0; i < 4; ++i)
      b_[n_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void u64(std::uint64_t v) noexcept {
    for (int i = 0; i < 8; ++i)
      b_[n_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void f64(double v) noexcept { u64(std::bit_cast<std::uint64_t>(v)); }
  template <std::size_t N>
  void text(const std::array<char, N>& t) noexcept {
    for (std::size_t i = 0; i < N; ++i)
      b_[n_++] = static_cast<std::uint8_t>(i + 1 < N ? t[i] : '\0');
  }
  void header(const Header& h, Type t) noexcept {
    u32(kMagicNumber);
    u16(h.version);
    u16(static_cast<std::uint16_t>(t));
    u32(h.session);
    u32(h.seq);
    u64(h.send_time_ns);
  }
  [[nodiscard]] std::size_t size() const noexcept { return n_; }

 private:
  Buffer& b_;
  std::size_t n_ = 0;
};

/// Little-endian reader; the caller has checked the size.
class In {
 public:
  explicit In(std::span<const std::uint8_t> b, std::size_t at = kHeaderSize) : b_(b), n_(at) {}
  std::uint16_t u16() noexcept {
    std::uint16_t v = 0;
    for (int i = 0; i < 2; ++i)
      v = static_cast<std::uint16_t>(v | (std::uint16_t{b_[n_++]} << (8 * i)));
    return v;
  }
  std::uint32_t u32() noexcept {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
      v |= std::uint32_t{b_[n_++]} << (8 * i);
    return v;
  }
  std::uint64_t u64() noexcept {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i)
      v |= std::uint64_t{b_[n_++]} << (8 * i);
    return v;
  }
  double f64() noexcept { return std::bit_cast<double>(u64()); }
  template <std::size_t N>
  void text(std::array<char, N>& t) noexcept {
    for (std::size_t i = 0; i < N; ++i)
      t[i] = static_cast<char>(b_[n_++]);
    t[N - 1] = '\0';
  }

 private:
  std::span<const std::uint8_t> b_;
  std::size_t n_;
};

bool fail(Reject& why, Reject r) noexcept {
  why = r;
  return false;
}

bool finite(std::span<const double> v) noexcept {
  for (double x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

bool timing_ok(std::uint32_t kind, std::uint32_t period_us, std::uint32_t watchdog) noexcept {
  return (kind == kWrist || kind == kFingers) && period_us >= 100 && period_us <= 100'000 &&
         watchdog >= 1 && watchdog <= 10'000;
}

/// The fields a HELLO and a WELCOME share: kind, period, watchdog, a reserved u32, the force limit.
template <typename Terms>
void put_terms(Out& o, const Terms& b) noexcept {
  o.u32(b.kind);
  o.u32(b.period_us);
  o.u32(b.watchdog_periods);
  o.u32(0);
  o.f64(b.max_force_n);
}
template <typename Terms>
bool get_terms(In& in, Terms& b, Reject& why) noexcept {
  b.kind = in.u32();
  b.period_us = in.u32();
  b.watchdog_periods = in.u32();
  (void)in.u32();
  b.max_force_n = in.f64();
  if (!std::isfinite(b.max_force_n)) return fail(why, Reject::kNonFinite);
  if (!timing_ok(b.kind, b.period_us, b.watchdog_periods) || b.max_force_n < 0.0)
    return fail(why, Reject::kRange);
  return true;
}

}  // namespace

namespace {
// Index-ordered like Reject; kCount has no name and reads as "?", as any value past it.
constexpr std::array<std::string_view, kRejectCount> kRejectNames = {
    "wrong size",    "bad magic",           "other protocol version", "unexpected type",
    "other session", "sequence going back", "NaN or infinity",        "value out of range",
};
static_assert(!kRejectNames.back().empty(), "a Reject without a name");
}  // namespace

std::string_view reject_name(Reject r) noexcept {
  return common::name_at(kRejectNames, r, "?");
}

std::size_t packet_size(Type t) noexcept {
  switch (t) {
    case Type::kHello:
      return kHelloSize;
    case Type::kWelcome:
      return kWelcomeSize;
    case Type::kRefuse:
      return kRefuseSize;
    case Type::kCommand:
      return kCommandSize;
    case Type::kState:
      return kStateSize;
    case Type::kBye:
      return kHeaderSize;
  }
  return 0;
}

std::size_t encode(const Header& h, const Hello& b, Buffer& out) noexcept {
  Out o(out);
  o.header(h, Type::kHello);
  put_terms(o, b);
  return o.size();
}

std::size_t encode(const Header& h, const Welcome& b, Buffer& out) noexcept {
  Out o(out);
  o.header(h, Type::kWelcome);
  put_terms(o, b);
  o.text(b.model);
  return o.size();
}

std::size_t encode(const Header& h, const Refuse& b, Buffer& out) noexcept {
  Out o(out);
  o.header(h, Type::kRefuse);
  o.u64(0);
  o.text(b.reason);
  return o.size();
}

std::size_t encode(const Header& h, const Command& b, Buffer& out) noexcept {
  Out o(out);
  o.header(h, Type::kCommand);
  for (double f : b.force_n)
    o.f64(f);
  o.u64(0);
  return o.size();
}

std::size_t encode(const Header& h, const State& b, Buffer& out) noexcept {
  Out o(out);
  o.header(h, Type::kState);
  o.u32(b.health);
  o.u32(b.echo_seq);
  o.u64(b.echo_send_time_ns);
  o.u64(b.echo_hold_ns);
  o.u64(b.sample_age_ns);
  for (double v : b.position_m)
    o.f64(v);
  for (double v : b.orientation_wxyz)
    o.f64(v);
  for (double v : b.applied_n)
    o.f64(v);
  o.text(b.reason);
  return o.size();
}

std::size_t encode_bye(const Header& h, Buffer& out) noexcept {
  Out o(out);
  o.header(h, Type::kBye);
  return o.size();
}

bool decode_header(std::span<const std::uint8_t> bytes, Header& h, Reject& why) noexcept {
  if (bytes.size() < kHeaderSize) return fail(why, Reject::kSize);
  In in(bytes, 0);
  if (in.u32() != kMagicNumber) return fail(why, Reject::kMagic);
  h.version = in.u16();
  const std::uint16_t type = in.u16();
  h.session = in.u32();
  h.seq = in.u32();
  h.send_time_ns = in.u64();
  h.type = static_cast<Type>(type);
  if (h.version != kProtocolVersion) return fail(why, Reject::kVersion);
  if (type < static_cast<std::uint16_t>(Type::kHello) ||
      type > static_cast<std::uint16_t>(Type::kBye))
    return fail(why, Reject::kType);
  if (bytes.size() != packet_size(h.type)) return fail(why, Reject::kSize);
  if (h.session == 0) return fail(why, Reject::kSession);
  return true;
}

bool decode(std::span<const std::uint8_t> bytes, Hello& b, Reject& why) noexcept {
  if (bytes.size() != kHelloSize) return fail(why, Reject::kSize);
  In in(bytes);
  return get_terms(in, b, why);
}

bool decode(std::span<const std::uint8_t> bytes, Welcome& b, Reject& why) noexcept {
  if (bytes.size() != kWelcomeSize) return fail(why, Reject::kSize);
  In in(bytes);
  const bool ok = get_terms(in, b, why);
  in.text(b.model);
  return ok;
}

bool decode(std::span<const std::uint8_t> bytes, Refuse& b, Reject& why) noexcept {
  if (bytes.size() < kRefuseSize) return fail(why, Reject::kSize);
  In in(bytes);
  (void)in.u64();
  in.text(b.reason);
  return true;
}

bool decode(std::span<const std::uint8_t> bytes, std::uint32_t kind, double max_force_n, Command& b,
            Reject& why) noexcept {
  if (bytes.size() != kCommandSize) return fail(why, Reject::kSize);
  In in(bytes);
  for (double& f : b.force_n)
    f = in.f64();
  if (!finite(b.force_n)) return fail(why, Reject::kNonFinite);
  const double tol = 1e-9 * (1.0 + max_force_n);
  if (kind == kWrist) {
    const double n = std::sqrt(b.force_n[0] * b.force_n[0] + b.force_n[1] * b.force_n[1] +
                               b.force_n[2] * b.force_n[2]);
    if (n > max_force_n + tol || b.force_n[3] != 0.0 || b.force_n[4] != 0.0)
      return fail(why, Reject::kRange);
  } else {
    for (double t : b.force_n) {
      if (t < 0.0 || t > max_force_n + tol) return fail(why, Reject::kRange);
    }
  }
  return true;
}

bool decode(std::span<const std::uint8_t> bytes, State& b, Reject& why) noexcept {
  if (bytes.size() != kStateSize) return fail(why, Reject::kSize);
  In in(bytes);
  b.health = in.u32();
  b.echo_seq = in.u32();
  b.echo_send_time_ns = in.u64();
  b.echo_hold_ns = in.u64();
  b.sample_age_ns = in.u64();
  for (double& v : b.position_m)
    v = in.f64();
  for (double& v : b.orientation_wxyz)
    v = in.f64();
  for (double& v : b.applied_n)
    v = in.f64();
  in.text(b.reason);
  if (!finite(b.position_m) || !finite(b.orientation_wxyz) || !finite(b.applied_n))
    return fail(why, Reject::kNonFinite);
  if (b.health < kHealthConnecting || b.health > kHealthError) return fail(why, Reject::kRange);
  const auto& q = b.orientation_wxyz;
  const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(qn - 1.0) > 1e-3) return fail(why, Reject::kRange);
  // A tracked position farther than 100 m from the base, or an age over 1 s, is no measurement.
  for (double v : b.position_m) {
    if (std::abs(v) > 100.0) return fail(why, Reject::kRange);
  }
  if (b.sample_age_ns > 1'000'000'000ull || b.echo_hold_ns > 1'000'000'000ull)
    return fail(why, Reject::kRange);
  return true;
}

bool split_host_port(std::string_view text, std::string_view& host, std::uint16_t& port) noexcept {
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0) return false;
  const auto p = common::parse_uint(text.substr(colon + 1));
  if (!p || *p > 65535) return false;
  host = text.substr(0, colon);
  port = static_cast<std::uint16_t>(*p);
  return true;
}

}  // namespace hapticd::force::udp
