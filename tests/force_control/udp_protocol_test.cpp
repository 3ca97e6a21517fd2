// The udp force-device protocol's codec (hapticd/force_control/udp_protocol.hpp): every packet type
// round-trips, and every kind of bad packet is rejected with its reason.
#include "hapticd/force_control/udp_protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace hapticd::force::udp {
namespace {

Header header(Type t, std::uint32_t seq = 1) {
  Header h;
  h.type = t;
  h.session = 0xabcd1234;
  h.seq = seq;
  h.send_time_ns = 123456789;
  return h;
}

std::span<const std::uint8_t> bytes(const Buffer& b, std::size_t n) {
  return {b.data(), n};
}

TEST(UdpProtocol, EveryTypeRoundTripsAtItsSize) {
  Buffer b{};
  Reject why{};
  Header h;
  {
    Hello in{kFingers, 1000, 25, 12.0};
    const std::size_t n = encode(header(Type::kHello), in, b);
    EXPECT_EQ(n, packet_size(Type::kHello));
    ASSERT_TRUE(decode_header(bytes(b, n), h, why));
    EXPECT_EQ(h.type, Type::kHello);
    EXPECT_EQ(h.session, 0xabcd1234u);
    EXPECT_EQ(h.seq, 1u);
    EXPECT_EQ(h.send_time_ns, 123456789u);
    Hello out;
    ASSERT_TRUE(decode(bytes(b, n), out, why));
    EXPECT_EQ(out.kind, kFingers);
    EXPECT_EQ(out.watchdog_periods, 25u);
    EXPECT_EQ(out.max_force_n, 12.0);
  }
  {
    Welcome in;
    in.max_force_n = 8.8;
    put_text(in.model, "CyberForce");
    const std::size_t n = encode(header(Type::kWelcome), in, b);
    EXPECT_EQ(n, packet_size(Type::kWelcome));
    Welcome out;
    ASSERT_TRUE(decode_header(bytes(b, n), h, why));
    ASSERT_TRUE(decode(bytes(b, n), out, why));
    EXPECT_STREQ(out.model.data(), "CyberForce");
    EXPECT_EQ(out.max_force_n, 8.8);
  }
  {
    Command in;
    in.force_n = {1.0, -2.0, 0.5, 0.0, 0.0};
    const std::size_t n = encode(header(Type::kCommand), in, b);
    EXPECT_EQ(n, packet_size(Type::kCommand));
    Command out;
    ASSERT_TRUE(decode_header(bytes(b, n), h, why));
    ASSERT_TRUE(decode(bytes(b, n), kWrist, 8.8, out, why));
    EXPECT_EQ(out.force_n, in.force_n);
  }
  {
    State in;
    in.health = kHealthOk;
    in.echo_seq = 7;
    in.echo_send_time_ns = 99;
    in.echo_hold_ns = 5;
    in.sample_age_ns = 300;
    in.position_m = {0.1, -0.2, 0.3};
    in.orientation_wxyz = {0.0, 1.0, 0.0, 0.0};
    in.applied_n = {1, 2, 3, 4, 5};
    put_text(in.reason, "fine");
    const std::size_t n = encode(header(Type::kState), in, b);
    EXPECT_EQ(n, packet_size(Type::kState));
    EXPECT_LE(n, kMaxPacket);
    State out;
    ASSERT_TRUE(decode_header(bytes(b, n), h, why));
    ASSERT_TRUE(decode(bytes(b, n), out, why));
    EXPECT_EQ(out.echo_seq, 7u);
    EXPECT_EQ(out.echo_hold_ns, 5u);
    EXPECT_EQ(out.sample_age_ns, 300u);
    EXPECT_EQ(out.position_m, in.position_m);
    EXPECT_EQ(out.orientation_wxyz, in.orientation_wxyz);
    EXPECT_EQ(out.applied_n, in.applied_n);
    EXPECT_STREQ(out.reason.data(), "fine");
  }
  {
    const std::size_t n = encode_bye(header(Type::kBye), b);
    EXPECT_EQ(n, kHeaderSize);
    ASSERT_TRUE(decode_header(bytes(b, n), h, why));
    EXPECT_EQ(h.type, Type::kBye);
  }
}

TEST(UdpProtocol, BadHeadersAreRejectedByReason) {
  Buffer b{};
  Reject why{};
  Header h;
  const std::size_t n = encode(header(Type::kCommand), Command{}, b);
  EXPECT_FALSE(decode_header(bytes(b, 10), h, why));
  EXPECT_EQ(why, Reject::kSize);
  EXPECT_FALSE(decode_header(bytes(b, n - 1), h, why));
  EXPECT_EQ(why, Reject::kSize);
  Buffer bad = b;
  bad[0] ^= 0xff;
  EXPECT_FALSE(decode_header(bytes(bad, n), h, why));
  EXPECT_EQ(why, Reject::kMagic);
  bad = b;
  bad[4] = 2;  // version 2
  EXPECT_FALSE(decode_header(bytes(bad, n), h, why));
  EXPECT_EQ(why, Reject::kVersion);
  EXPECT_EQ(h.version, 2u);
  EXPECT_EQ(h.type, Type::kCommand);  // still read, for a refusal
  bad = b;
  bad[6] = 9;  // type 9
  EXPECT_FALSE(decode_header(bytes(bad, n), h, why));
  EXPECT_EQ(why, Reject::kType);
  Header zero = header(Type::kBye);
  zero.session = 0;
  const std::size_t nz = encode_bye(zero, bad);
  EXPECT_FALSE(decode_header(bytes(bad, nz), h, why));
  EXPECT_EQ(why, Reject::kSession);
  EXPECT_EQ(reject_name(Reject::kSequence), "sequence going back");
}

TEST(UdpProtocol, EveryRejectHasItsNameAndKCountIsAQuestionMark) {
  const std::string names[] = {"wrong size",      "bad magic",          "other protocol version",
                               "unexpected type", "other session",      "sequence going back",
                               "NaN or infinity", "value out of range", "?"};
  static_assert(std::size(names) == kRejectCount + 1);
  for (std::size_t i = 0; i < std::size(names); ++i)
    EXPECT_EQ(reject_name(static_cast<Reject>(i)), names[i]) << i;
}

TEST(UdpProtocol, CommandsOutOfRangeOrNotFiniteAreRejected) {
  Buffer b{};
  Reject why{};
  Command out;
  auto check = [&](std::uint32_t kind, std::array<double, 5> f) {
    Command c;
    c.force_n = f;
    const std::size_t n = encode(header(Type::kCommand), c, b);
    return decode(bytes(b, n), kind, 8.8, out, why);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(check(kWrist, {8.8, 0, 0, 0, 0}));
  EXPECT_FALSE(check(kWrist, {nan, 0, 0, 0, 0}));
  EXPECT_EQ(why, Reject::kNonFinite);
  EXPECT_FALSE(check(kWrist, {0, -inf, 0, 0, 0}));
  EXPECT_EQ(why, Reject::kNonFinite);
  EXPECT_FALSE(check(kWrist, {7, 7, 0, 0, 0}));  // norm 9.9 > 8.8
  EXPECT_EQ(why, Reject::kRange);
  EXPECT_FALSE(check(kWrist, {0, 0, 0, 1, 0}));  // the wrist has three axes
  EXPECT_EQ(why, Reject::kRange);
  EXPECT_TRUE(check(kFingers, {0, 1, 8.8, 0, 2}));
  EXPECT_FALSE(check(kFingers, {0, -0.1, 0, 0, 0}));  // pull only
  EXPECT_EQ(why, Reject::kRange);
  EXPECT_FALSE(check(kFingers, {0, 0, 0, 0, 9}));
  EXPECT_EQ(why, Reject::kRange);
}

TEST(UdpProtocol, StatesWithBadPosesOrCodesAreRejected) {
  Buffer b{};
  Reject why{};
  State out;
  auto check = [&](auto edit) {
    State s;
    s.health = kHealthOk;
    edit(s);
    const std::size_t n = encode(header(Type::kState), s, b);
    return decode(bytes(b, n), out, why);
  };
  EXPECT_TRUE(check([](State&) {}));
  EXPECT_FALSE(check([](State& s) { s.position_m[1] = std::nan(""); }));
  EXPECT_EQ(why, Reject::kNonFinite);
  EXPECT_FALSE(check([](State& s) { s.applied_n[4] = std::numeric_limits<double>::infinity(); }));
  EXPECT_EQ(why, Reject::kNonFinite);
  EXPECT_FALSE(check([](State& s) { s.orientation_wxyz = {0.9, 0, 0, 0}; }));
  EXPECT_EQ(why, Reject::kRange);
  EXPECT_FALSE(check([](State& s) { s.health = 7; }));
  EXPECT_EQ(why, Reject::kRange);
  EXPECT_FALSE(check([](State& s) { s.position_m[0] = 1e6; }));
  EXPECT_EQ(why, Reject::kRange);
  EXPECT_FALSE(check([](State& s) { s.sample_age_ns = 5'000'000'000ull; }));
  EXPECT_EQ(why, Reject::kRange);
  // The hello's timing and kind.
  Hello bad{3, 1000, 10, 1.0};
  const std::size_t n = encode(header(Type::kHello), bad, b);
  Hello hout;
  EXPECT_FALSE(decode(bytes(b, n), hout, why));
  EXPECT_EQ(why, Reject::kRange);
}

TEST(UdpProtocol, TheSequenceOnlyGoesForward) {
  SequenceCheck s;
  std::uint64_t lost = 0;
  EXPECT_TRUE(s.take(1, lost));
  EXPECT_TRUE(s.take(2, lost));
  EXPECT_FALSE(s.take(2, lost));  // repeated
  EXPECT_FALSE(s.take(1, lost));  // older
  EXPECT_TRUE(s.take(5, lost));
  EXPECT_EQ(lost, 2u);
  EXPECT_FALSE(s.take(5 + kMaxSequenceJump + 1, lost));  // a jump no live session makes
  EXPECT_TRUE(s.take(5 + kMaxSequenceJump, lost));
  s.reset();
  EXPECT_TRUE(s.take(1, lost));
}

TEST(UdpProtocol, HostAndPortAreSplitStrictly) {
  std::string_view host;
  std::uint16_t port = 0;
  EXPECT_TRUE(split_host_port("127.0.0.1:7510", host, port));
  EXPECT_EQ(host, "127.0.0.1");
  EXPECT_EQ(port, 7510);
  EXPECT_FALSE(split_host_port("127.0.0.1", host, port));
  EXPECT_FALSE(split_host_port(":7510", host, port));
  EXPECT_FALSE(split_host_port("h:70000", host, port));
  EXPECT_FALSE(split_host_port("h:12x", host, port));
}

}  // namespace
}  // namespace hapticd::force::udp
