// CyberGlove codec: commands, replies and the two streaming parsers against hostile byte streams.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "hapticd/drivers/cyberglove_protocol.hpp"
#include "hapticd/drivers/glove_session.hpp"

namespace cg = hapticd::drivers::cyberglove;
using Bytes = std::vector<std::uint8_t>;

namespace {

cg::Record make_record(std::mt19937& rng, int sensors, std::uint16_t max_raw = 255) {
  cg::Record r;
  r.header = 'S';
  r.sensor_count = static_cast<std::uint8_t>(sensors);
  std::uniform_int_distribution<int> v(1, max_raw);
  for (int i = 0; i < sensors; ++i)
    r.raw[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(v(rng));
  for (auto& t : r.glove_time)
    t = static_cast<std::uint8_t>(v(rng) % 255 + 1);
  r.status = 0x03;
  return r;
}

void append(Bytes& out, const cg::Record& r, const cg::Binary8Format& f) {
  std::array<std::uint8_t, 64> buf{};
  const auto n = cg::encode_binary8(r, f, buf);
  ASSERT_GT(n, 0u);
  out.insert(out.end(), buf.begin(), buf.begin() + static_cast<long>(n));
}

/// `n` random records of `sensors` sensors drawn from `rng`, each appended to `stream` in format
/// `f`: the records sent, in order.
std::vector<cg::Record> send_random(std::mt19937& rng, int n, int sensors,
                                    const cg::Binary8Format& f, Bytes& stream) {
  std::vector<cg::Record> sent;
  for (int i = 0; i < n; ++i) {
    sent.push_back(make_record(rng, sensors));
    append(stream, sent.back(), f);
  }
  return sent;
}

// Parse all bytes, feeding in chunks of `chunk` bytes; collect records.
template <class Parser>
std::vector<cg::Record> parse_all(Parser& p, const Bytes& in, std::size_t chunk) {
  std::vector<cg::Record> out;
  for (std::size_t off = 0; off < in.size(); off += chunk) {
    std::span<const std::uint8_t> rest(in.data() + off, std::min(chunk, in.size() - off));
    while (!rest.empty()) {
      cg::Record r;
      cg::ParseEvent ev;
      const auto used = p.parse(rest, r, ev);
      rest = rest.subspan(used);
      if (ev == cg::ParseEvent::kRecord) out.push_back(r);
    }
  }
  return out;
}

bool same(const cg::Record& a, const cg::Record& b, int n) {
  for (int i = 0; i < n; ++i) {
    if (a.raw[static_cast<std::size_t>(i)] != b.raw[static_cast<std::size_t>(i)]) return false;
  }
  return true;
}

}  // namespace

TEST(Commands, EncodeLikeTheSpec) {
  EXPECT_EQ(cg::stop_streaming().size, 1);
  EXPECT_EQ(cg::stop_streaming().bytes[0], 0x03);
  const auto q = cg::query('S');
  EXPECT_EQ(q.size, 2);
  EXPECT_EQ(q.bytes[0], '?');
  EXPECT_EQ(q.bytes[1], 'S');
  const auto t = cg::set_period(1152, 1);
  ASSERT_EQ(t.size, 5);
  EXPECT_EQ(t.bytes[0], 'T');
  EXPECT_EQ((t.bytes[1] << 8) | t.bytes[2], 1152);
  EXPECT_EQ((t.bytes[3] << 8) | t.bytes[4], 1);
  const auto w = cg::period_words(100.0);
  EXPECT_EQ(w[0], 1152);
  EXPECT_DOUBLE_EQ(cg::rate_from_period_words(1152, 1), 100.0);
  EXPECT_EQ(cg::period_words(std::nan(""))[0], 1152);  // NaN falls back to 100 Hz
  const auto a = cg::ascii_period(1152, 1);
  EXPECT_EQ(std::string(a.bytes.begin(), a.bytes.begin() + a.size), "t 1152 1\r");
  const auto u = cg::ascii_status_byte(true);
  EXPECT_EQ(std::string(u.bytes.begin(), u.bytes.begin() + u.size), "u 1\r");
  const auto f = cg::ascii_filter(false);
  EXPECT_EQ(std::string(f.bytes.begin(), f.bytes.begin() + f.size), "f 0\r");
  const auto m = cg::cg3_rate_multiple(3);
  EXPECT_EQ(std::string(m.bytes.begin(), m.bytes.begin() + m.size), "1m 3");
  EXPECT_EQ(cg::set_status_byte(true).bytes[1], 1);
  EXPECT_EQ(cg::set_filter(false).bytes[1], 0);
}

TEST(Replies, QueryWithStaleBytesBefore) {
  const Bytes in = {'S', 9, 9, 0, '?', 'S', 22, 0, 'x'};
  const auto r = cg::decode_query_reply(in, 'S');
  ASSERT_EQ(r.kind, cg::Reply::Kind::kOk);
  EXPECT_EQ(r.consumed, 8u);
  EXPECT_EQ(cg::reply_number(r.data), 22);
}

TEST(Replies, IncompleteErrorAndAscii) {
  EXPECT_EQ(cg::decode_query_reply(Bytes{'?', 'S', 22}, 'S').kind, cg::Reply::Kind::kIncomplete);
  EXPECT_EQ(cg::decode_query_reply(Bytes{'?'}, 'S').kind, cg::Reply::Kind::kIncomplete);
  const auto e = cg::decode_query_reply(Bytes{'?', 'S', 'e', '?', 0}, 'S');
  EXPECT_EQ(e.kind, cg::Reply::Kind::kError);
  EXPECT_EQ(e.error, cg::GloveError::kUnknownCommand);
  const auto e2 = cg::decode_set_reply(Bytes{'e', 'g', 0}, 'T');
  EXPECT_EQ(e2.kind, cg::Reply::Kind::kError);
  EXPECT_EQ(e2.error, cg::GloveError::kNotPlugged);
  const auto ok = cg::decode_set_reply(Bytes{'T', 0}, 'T');
  EXPECT_EQ(ok.kind, cg::Reply::Kind::kOk);
  EXPECT_EQ(cg::reply_number(Bytes{'1', '8'}), 18);
  EXPECT_EQ(cg::reply_number(Bytes{'1', 'x'}), -1);
  const Bytes info_bytes = {'?', 'i', 'C', 'G', '2', 0};
  const auto info = cg::decode_query_reply(info_bytes, 'i');
  ASSERT_EQ(info.kind, cg::Reply::Kind::kOk);
  EXPECT_EQ(std::string(info.data.begin(), info.data.end()), "CG2");
  // A reply that never terminates is malformed, not an endless wait.
  Bytes endless = {'?', 'i'};
  endless.resize(400, 'A');
  EXPECT_EQ(cg::decode_query_reply(endless, 'i').kind, cg::Reply::Kind::kMalformed);
}

TEST(Replies, ErrorCodesAndTheirNames) {
  // Exactly the five codes of the spec are error codes, each with its own name.
  const std::vector<std::pair<std::uint8_t, std::string_view>> codes = {
      {'?', "unknown command"},
      {'n', "too many numbers"},
      {'y', "sync too fast"},
      {'g', "glove not plugged in"},
      {'s', "sampling too fast"}};
  int count = 0;
  for (int b = 0; b < 256; ++b)
    count += cg::is_error_code(static_cast<std::uint8_t>(b)) ? 1 : 0;
  EXPECT_EQ(count, 5);
  for (const auto& [code, name] : codes) {
    EXPECT_TRUE(cg::is_error_code(code)) << code;
    EXPECT_EQ(cg::glove_error_name(static_cast<cg::GloveError>(code)), name);
  }
  EXPECT_EQ(cg::glove_error_name(cg::GloveError::kNone), "none");
  EXPECT_FALSE(cg::is_error_code(0));
  EXPECT_EQ(cg::glove_error_name(static_cast<cg::GloveError>('x')), "unknown error");
}

class Binary8 : public ::testing::TestWithParam<std::tuple<int, bool, bool>> {};

TEST_P(Binary8, CleanStreamAnyChunking) {
  const auto [sensors, ts, st] = GetParam();
  const cg::Binary8Format f{static_cast<std::uint8_t>(sensors), ts, st};
  std::mt19937 rng(7);
  Bytes stream;
  const std::vector<cg::Record> sent = send_random(rng, 200, sensors, f, stream);
  EXPECT_EQ(stream.size(), 200 * (2 + f.payload_size()));
  for (std::size_t chunk : {1u, 3u, 7u, 24u, 4096u}) {
    cg::Binary8Parser p(f);
    const auto got = parse_all(p, stream, chunk);
    ASSERT_EQ(got.size(), sent.size()) << "chunk " << chunk;
    for (std::size_t i = 0; i < got.size(); ++i) {
      ASSERT_TRUE(same(got[i], sent[i], sensors));
      EXPECT_EQ(got[i].has_status, st);
      if (st) {
        EXPECT_EQ(got[i].status, 3);
      }
      if (ts) {
        EXPECT_EQ(got[i].glove_time, sent[i].glove_time);
      }
    }
    EXPECT_EQ(p.counters().dropped_frames, 0u);
    EXPECT_EQ(p.counters().resyncs, 0u);
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, Binary8,
                         ::testing::Values(std::tuple{22, false, false},
                                           std::tuple{18, false, false}, std::tuple{22, true, true},
                                           std::tuple{18, false, true},
                                           std::tuple{22, true, false}));

TEST(Binary8Parser, RecordLengthsMatchTheSpec) {
  const cg::Binary8Format f18{18, false, false};
  const cg::Binary8Format f22{22, false, false};
  EXPECT_EQ(2 + f18.payload_size(), 20u);
  EXPECT_EQ(2 + f22.payload_size(), 24u);
}

TEST(Binary8Parser, ZeroInPayloadIsDroppedAndResynced) {
  const cg::Binary8Format f{22, false, true};
  std::mt19937 rng(1);
  Bytes stream;
  const std::vector<cg::Record> sent = send_random(rng, 10, 22, f, stream);
  const std::size_t rec = 2 + f.payload_size();
  stream[3 * rec + 10] = 0;  // record 3 corrupted: a 0 in its payload
  cg::Binary8Parser p(f);
  const auto got = parse_all(p, stream, 5);
  ASSERT_EQ(got.size(), 9u);
  EXPECT_TRUE(same(got[2], sent[2], 22));
  EXPECT_TRUE(same(got[3], sent[4], 22));
  EXPECT_EQ(p.counters().dropped_frames, 1u);
  EXPECT_EQ(p.counters().resyncs, 1u);
}

TEST(Binary8Parser, WrongLengthFramesAreNeverDelivered) {
  const cg::Binary8Format f{22, false, false};
  std::mt19937 rng(2);
  Bytes stream;
  auto r = make_record(rng, 22);
  append(stream, r, f);
  // A record missing one byte (dropped on the wire), then one with an extra byte.
  Bytes shortrec, longrec;
  append(shortrec, r, f);
  shortrec.erase(shortrec.begin() + 5);
  append(longrec, r, f);
  longrec.insert(longrec.begin() + 5, 77);
  stream.insert(stream.end(), shortrec.begin(), shortrec.end());
  stream.insert(stream.end(), longrec.begin(), longrec.end());
  append(stream, r, f);
  cg::Binary8Parser p(f);
  const auto got = parse_all(p, stream, 1);
  EXPECT_EQ(got.size(), 2u);
  EXPECT_EQ(p.counters().dropped_frames, 2u);
}

TEST(Binary8Parser, GarbageBeforeAndBetweenRecords) {
  const cg::Binary8Format f{18, false, false};
  std::mt19937 rng(3);
  Bytes stream = {'S', 'G', 1, 2, 3, 0xff};  // start-up garbage (header-looking bytes too)
  auto r = make_record(rng, 18);
  stream.push_back(0);
  append(stream, r, f);
  for (int i = 0; i < 50; ++i)
    stream.push_back(static_cast<std::uint8_t>(rng() % 254 + 1));
  stream.push_back(0);
  append(stream, r, f);
  cg::Binary8Parser p(f);
  const auto got = parse_all(p, stream, 2);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_TRUE(same(got[1], r, 18));
  EXPECT_GE(p.counters().resyncs, 1u);
  EXPECT_GT(p.counters().skipped_bytes, 50u);
}

TEST(Binary8Parser, InRecordErrorCodes) {
  const cg::Binary8Format f{18, false, false};
  std::mt19937 rng(4);
  Bytes stream = {'G', 'e', 'g', 0};  // glove not plugged in, no data
  auto r = make_record(rng, 18);
  Bytes rec;
  append(rec, r, f);
  rec.insert(rec.end() - 1, {'e', 's'});  // full record plus "sampling too fast"
  stream.insert(stream.end(), rec.begin(), rec.end());
  append(stream, r, f);
  cg::Binary8Parser p(f);
  int errors = 0, records = 0;
  std::span<const std::uint8_t> rest(stream);
  std::vector<cg::GloveError> codes;
  while (!rest.empty()) {
    cg::Record out;
    cg::ParseEvent ev;
    rest = rest.subspan(p.parse(rest, out, ev));
    if (ev == cg::ParseEvent::kGloveError) {
      ++errors;
      codes.push_back(p.last_error());
    }
    if (ev == cg::ParseEvent::kRecord) ++records;
  }
  EXPECT_EQ(errors, 2);
  EXPECT_EQ(records, 1);
  ASSERT_EQ(codes.size(), 2u);
  EXPECT_EQ(codes[0], cg::GloveError::kNotPlugged);
  EXPECT_EQ(codes[1], cg::GloveError::kSamplingTooFast);
  EXPECT_EQ(p.counters().error_records, 2u);
}

TEST(Binary8Parser, RandomCorruptionNeverDeliversAWrongLengthOrZero) {
  // Property: every delivered record equals one that was sent (corrupted values aside, which
  // the protocol cannot detect, so only bytes replaced by 0, dropped or inserted are used).
  const cg::Binary8Format f{22, false, true};
  std::mt19937 rng(5);
  Bytes stream;
  const std::vector<cg::Record> sent = send_random(rng, 2000, 22, f, stream);
  Bytes bad;
  std::uniform_int_distribution<int> pct(0, 999);
  for (auto b : stream) {
    const int x = pct(rng);
    if (x < 3) continue;                                         // dropped byte
    if (x < 6) bad.push_back(0);                                 // byte turned into 0
    if (x < 9) bad.push_back(static_cast<std::uint8_t>(rng()));  // inserted byte
    bad.push_back(b);
  }
  cg::Binary8Parser p(f);
  const auto got = parse_all(p, bad, 13);
  EXPECT_GT(got.size(), 1000u);
  EXPECT_LT(got.size(), sent.size());
  EXPECT_GT(p.counters().dropped_frames, 0u);
  // Every delivered record has 22 non-zero values and a status byte.
  for (const auto& r : got) {
    for (int i = 0; i < 22; ++i)
      ASSERT_NE(r.raw[static_cast<std::size_t>(i)], 0);
    ASSERT_NE(r.status, 0);
  }
}

TEST(Binary8Parser, OverlongRunWithoutTerminatorIsBounded) {
  cg::Binary8Parser p({22, false, false});
  Bytes stream = {'S'};
  stream.resize(10000, 0x41);
  const auto got = parse_all(p, stream, 97);
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(p.counters().dropped_frames, 1u);
}

TEST(Binary8Parser, NoAllocationPerRecord) {
  const cg::Binary8Format f{22, false, true};
  std::mt19937 rng(6);
  Bytes stream;
  for (int i = 0; i < 500; ++i)
    append(stream, make_record(rng, 22), f);
  stream[100] = 0;
  cg::Binary8Parser p(f);
  std::size_t records = 0;
  {
    hapticd::test::ThreadAllocationScope scope;
    std::span<const std::uint8_t> rest(stream);
    cg::Record out;
    cg::ParseEvent ev;
    while (!rest.empty()) {
      rest = rest.subspan(p.parse(rest, out, ev));
      records += ev == cg::ParseEvent::kRecord ? 1 : 0;
    }
    EXPECT_EQ(scope.count(), 0u);
  }
  EXPECT_EQ(records, 499u);
}

// ---- CyberGlove III 16-bit ---------------------------------------------------------------------

namespace {
void append_cg3(Bytes& out, const cg::Record& r) {
  std::array<std::uint8_t, 61> buf{};
  ASSERT_EQ(cg::encode_cg3(r, buf), 61u);
  out.insert(out.end(), buf.begin(), buf.end());
}
}  // namespace

TEST(Cg3Parser, CleanStreamAndPartialReads) {
  std::mt19937 rng(8);
  Bytes stream;
  std::vector<cg::Record> sent;
  for (int i = 0; i < 100; ++i) {
    auto r = make_record(rng, 22, 4094);
    r.raw[3] = 0x0D0A;  // a value that looks like the start of a trailer
    r.raw[4] = 0x0022;  // high byte 0
    char time[32];      // 14 characters plus snprintf's NUL, which cg3_time has no room for
    std::snprintf(time, sizeof time, "12:34:56:%02d:%dS", i % 30 + 1, i % 3);
    std::memcpy(r.cg3_time.data(), time, r.cg3_time.size());
    sent.push_back(r);
    append_cg3(stream, r);
  }
  for (std::size_t chunk : {1u, 5u, 61u, 1000u}) {
    cg::Cg3Parser p;
    const auto got = parse_all(p, stream, chunk);
    ASSERT_EQ(got.size(), sent.size());
    for (std::size_t i = 0; i < got.size(); ++i)
      ASSERT_TRUE(same(got[i], sent[i], 22));
    EXPECT_EQ(std::string(got[5].cg3_time.data(), 14), std::string(sent[5].cg3_time.data(), 14));
    EXPECT_EQ(p.counters().dropped_frames, 0u);
    EXPECT_EQ(p.counters().resyncs, 0u);
  }
}

TEST(Cg3Parser, ResyncsOnTrailerAfterDamage) {
  std::mt19937 rng(9);
  Bytes stream = {1, 2, 3, 0x0D, 0x0A, 0x00, 9};  // garbage with a trailer in it
  std::vector<cg::Record> sent;
  for (int i = 0; i < 6; ++i) {
    sent.push_back(make_record(rng, 22, 4094));
    append_cg3(stream, sent.back());
  }
  stream.erase(stream.begin() + 7 + 61 * 2 + 20);  // record 2 loses a byte
  stream[7 + 61 * 4 + 3] = 'x';                    // record 4's time field damaged (after shift)
  cg::Cg3Parser p;
  const auto got = parse_all(p, stream, 7);
  ASSERT_EQ(got.size(), 4u);
  EXPECT_TRUE(same(got[0], sent[0], 22));
  EXPECT_TRUE(same(got[1], sent[1], 22));
  EXPECT_TRUE(same(got[2], sent[3], 22));
  EXPECT_TRUE(same(got[3], sent[5], 22));
  EXPECT_EQ(p.counters().resyncs, 3u);
  EXPECT_GE(p.counters().dropped_frames, 3u);
}

TEST(Cg3Parser, OutOfRangeValueRejected) {
  std::mt19937 rng(10);
  auto r = make_record(rng, 22, 4094);
  Bytes stream;
  append_cg3(stream, r);
  stream[14] = 0x0F;  // value 0x0Fxx > 4094
  stream[15] = 0xFF;
  append_cg3(stream, r);
  cg::Cg3Parser p;
  const auto got = parse_all(p, stream, 3);
  EXPECT_EQ(got.size(), 1u);
  EXPECT_EQ(p.counters().dropped_frames, 1u);
}

TEST(Encoders, RefuseValuesThatCannotBeSent) {
  cg::Record r;
  r.raw.fill(10);
  r.raw[0] = 0;
  std::array<std::uint8_t, 64> buf{};
  EXPECT_EQ(cg::encode_binary8(r, {22, false, false}, buf), 0u);
  r.raw[0] = 300;
  EXPECT_EQ(cg::encode_binary8(r, {22, false, false}, buf), 0u);
  r.raw[0] = 5000;
  EXPECT_EQ(cg::encode_cg3(r, buf), 0u);
  r.raw[0] = 5;
  EXPECT_EQ(cg::encode_binary8(r, {22, false, false}, std::span(buf).first(10)), 0u);
}
