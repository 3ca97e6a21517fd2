// The glove session against the simulated glove: the real serial driver over a real pty, and the
// WiFi listener over loopback TCP. Glitches: garbage, dropped bytes, stalls, unplug/replug.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <optional>
#include <thread>

#include "alloc_counter.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"

using namespace hapticd::drivers;
namespace hand = hapticd::hand;
using hapticd::sim::GloveSimConfig;
using hapticd::sim::RandomMotion;
using hapticd::sim::SimGloveServer;

namespace {

std::string temp_link(const char* name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("hapticd_session_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

GloveSessionConfig fast_config() {
  GloveSessionConfig c;
  c.rate_hz = 100.0;
  c.stall_periods = 30;  // generous: the test machine is shared and loaded
  c.backoff_min_ns = 20'000'000;
  c.backoff_max_ns = 200'000'000;
  return c;
}

// fast_config() with the shipped profiles' stall verdict: 5 periods, 50 ms at 100 Hz.
GloveSessionConfig stall_config() {
  GloveSessionConfig c = fast_config();
  c.stall_periods = 5;
  return c;
}

// Reads, 10 ms at a time, until `s` has counted a stall or 1 s has passed; the milliseconds that
// took.
double ms_until_a_stall(GloveSession& s) {
  const auto t0 = monotonic_ns();
  GloveSample smp;
  while (s.counters().stalls == 0 && monotonic_ns() - t0 < 1'000'000'000)
    s.read(smp, 10'000'000);
  return static_cast<double>(monotonic_ns() - t0) * 1e-6;
}

// The first read of `s` that is not a timeout (at most 20 reads of 100 ms): a refused glove's
// kProtocolError.
Status first_verdict(GloveSession& s) {
  GloveSample smp;
  Status st = Status::kTimeout;
  for (int i = 0; i < 20 && st == Status::kTimeout; ++i)
    st = s.read(smp, 100'000'000);
  return st;
}

// Read until n records arrived or the time is up; returns records read.
int read_records(GloveSession& s, int n, std::int64_t budget_ns, GloveSample* last = nullptr) {
  const auto end = monotonic_ns() + static_cast<std::uint64_t>(budget_ns);
  int got = 0;
  GloveSample smp;
  while (got < n && monotonic_ns() < end) {
    if (s.read(smp, 50'000'000) == Status::kOk) {
      ++got;
      if (last != nullptr) *last = smp;
    }
  }
  return got;
}

struct PtyRig {
  explicit PtyRig(GloveSimConfig cfg = {}, const char* link = "glove0")
      : server(cfg, std::make_shared<RandomMotion>(3)), link_path(temp_link(link)) {
    server.serve_pty(link_path);
  }
  SimGloveServer server;
  std::string link_path;
};

}  // namespace

TEST(GloveSessionPty, ProbesConfiguresAndStreams) {
  PtyRig rig;
  GloveSession s(make_serial_transport(rig.link_path), fast_config());
  GloveSample first, smp;
  ASSERT_EQ(read_records(s, 1, 3'000'000'000, &first), 1) << s.last_error();
  EXPECT_EQ(s.state(), SessionState::kStreaming);
  const auto info = s.info();
  EXPECT_EQ(info.sensor_count, 22);
  EXPECT_EQ(info.right_hand, 1);
  EXPECT_EQ(info.glove_status, 3);
  EXPECT_STREQ(info.info.data(), "CyberGlove (hapticd simulator)");
  EXPECT_DOUBLE_EQ(info.configured_rate_hz, 100.0);
  EXPECT_FALSE(rig.server.filter_on());  // the session turned the on-glove filter off
  EXPECT_DOUBLE_EQ(rig.server.rate_hz(), 100.0);
  const auto log = rig.server.command_log();
  for (const char* c : {"^C", "?S", "?G", "?R", "?i", "T", "F0", "U1", "D0", "S"}) {
    EXPECT_NE(std::find(log.begin(), log.end(), c), log.end()) << c;
  }
  // Records flow at the configured rate, stamped with increasing host times and no seq gaps.
  std::uint64_t prev_t = first.host_time_ns, prev_seq = first.seq;
  const auto t0 = monotonic_ns();
  for (int i = 0; i < 50; ++i) {
    ASSERT_EQ(s.read(smp, 500'000'000), Status::kOk);
    EXPECT_EQ(smp.sensor_count, 22);
    EXPECT_TRUE(smp.has_status);
    EXPECT_EQ(smp.status & kStatusPlugged, kStatusPlugged);
    EXPECT_EQ(smp.seq, prev_seq + 1);
    EXPECT_GE(smp.host_time_ns, prev_t);
    EXPECT_LE(smp.host_time_ns, monotonic_ns());
    for (int k = 0; k < 22; ++k)
      EXPECT_GE(smp.raw[static_cast<std::size_t>(k)], 1);
    prev_t = smp.host_time_ns;
    prev_seq = smp.seq;
  }
  const double secs = static_cast<double>(monotonic_ns() - t0) * 1e-9;
  // The simulated glove streams at the configured 100 Hz. Wall time on a loaded 2-core machine
  // stretches (36 Hz seen with a sanitizer build running beside the suite), so the lower bound
  // only catches a stalled stream; the upper bound catches a period the session did not set.
  EXPECT_GT(50.0 / secs, 20.0);
  EXPECT_LT(50.0 / secs, 140.0);
  EXPECT_EQ(s.counters().dropped_frames, 0u);
  EXPECT_EQ(s.counters().reconnects, 0u) << "stalls " << s.counters().stalls << " disconnects "
                                         << s.counters().disconnects << ": " << s.last_error();
}

TEST(GloveSessionPty, SteadyStateReadDoesNotAllocate) {
  PtyRig rig({}, "glove_alloc");
  auto cfg = fast_config();
  cfg.stall_periods = 50;  // a reconnect (which may allocate) must not be provoked by load
  GloveSession s(make_serial_transport(rig.link_path), cfg);
  ASSERT_EQ(read_records(s, 3, 3'000'000'000), 3) << s.last_error();
  GloveSample smp;
  hapticd::test::ThreadAllocationScope scope;
  int ok = 0;
  for (int i = 0; i < 20; ++i)
    ok += s.read(smp, 500'000'000) == Status::kOk ? 1 : 0;
  EXPECT_EQ(scope.count(), 0u) << "stalls " << s.counters().stalls;
  EXPECT_EQ(ok, 20);
}

TEST(GloveSessionPty, ResynchronisesAfterGarbageAndDroppedBytes) {
  PtyRig rig({}, "glove_garbage");
  GloveSession s(make_serial_transport(rig.link_path), fast_config());
  ASSERT_EQ(read_records(s, 5, 3'000'000'000), 5) << s.last_error();
  rig.server.drop_bytes(3);  // three records each lose one byte: three wrong-length frames
  ASSERT_EQ(read_records(s, 20, 3'000'000'000), 20);
  EXPECT_EQ(s.counters().dropped_frames, 3u);
  rig.server.inject_garbage(200);
  ASSERT_EQ(read_records(s, 20, 3'000'000'000), 20);
  const auto c = s.counters();
  EXPECT_GE(c.resyncs, 1u);
  EXPECT_EQ(c.reconnects, 0u);  // resync alone, no reconnect needed
}

TEST(GloveSessionPty, DetectsAStallAndRecovers) {
  PtyRig rig({}, "glove_stall");
  GloveSession s(make_serial_transport(rig.link_path), stall_config());
  ASSERT_EQ(read_records(s, 5, 3'000'000'000), 5) << s.last_error();
  rig.server.stall_for(400'000'000);
  const double detect_ms = ms_until_a_stall(s);
  EXPECT_EQ(s.counters().stalls, 1u);
  EXPECT_LT(detect_ms, 300.0);  // 5 periods of 10 ms, plus slack for a loaded machine
  ASSERT_EQ(read_records(s, 10, 5'000'000'000), 10) << s.last_error();
  EXPECT_GE(s.counters().reconnects, 1u);
  EXPECT_EQ(s.state(), SessionState::kStreaming);
}

// A caller that comes back 300 ms late (the calibration tool while it speaks, the daemon's
// acquisition thread on a loaded machine) gets the records that arrived meanwhile, in order, and
// no stall verdict: the session reads what is waiting before it judges the glove.
TEST(GloveSessionPty, AReaderThreeHundredMillisecondsLateGetsTheBufferedRecords) {
  PtyRig rig({}, "glove_late");
  GloveSession s(make_serial_transport(rig.link_path), stall_config());
  GloveSample smp;
  ASSERT_EQ(read_records(s, 5, 3'000'000'000, &smp), 5) << s.last_error();
  std::uint64_t prev_seq = smp.seq;
  for (int round = 0; round < 3; ++round) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    // Only what is already there: a zero timeout, so nothing new can arrive during the reads.
    int backlog = 0;
    while (s.read(smp, 0) == Status::kOk) {
      EXPECT_EQ(smp.seq, prev_seq + 1);
      prev_seq = smp.seq;
      ++backlog;
    }
    // 30 records were sent in the 300 ms; a simulator slowed by a loaded machine sends fewer.
    EXPECT_GE(backlog, 10) << "round " << round;
    EXPECT_EQ(s.counters().stalls, 0u) << "round " << round << ": " << s.last_error();
    EXPECT_EQ(s.counters().reconnects, 0u) << "round " << round;
    EXPECT_EQ(s.state(), SessionState::kStreaming);
  }
}

// A glove that stops while the caller is away is still found stalled when the caller returns.
TEST(GloveSessionPty, AStallDuringTheCallersAbsenceIsStillFound) {
  PtyRig rig({}, "glove_late_stall");
  GloveSession s(make_serial_transport(rig.link_path), stall_config());
  ASSERT_EQ(read_records(s, 5, 3'000'000'000), 5) << s.last_error();
  rig.server.stall_for(1'500'000'000);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const double detect_ms = ms_until_a_stall(s);
  EXPECT_EQ(s.counters().stalls, 1u);
  // What was buffered before the stall, then 5 periods: well under the 300 ms absence again.
  EXPECT_LT(detect_ms, 300.0);
}

TEST(GloveSessionPty, UnplugReplugReconnects) {
  PtyRig rig({}, "glove_unplug");
  GloveSession s(make_serial_transport(rig.link_path), fast_config());
  ASSERT_EQ(read_records(s, 5, 3'000'000'000), 5) << s.last_error();
  const std::string first_pty = rig.server.pty_path();
  rig.server.unplug();
  // The device node is gone, as a USB-serial adapter's is: no link left to a /dev/pts number
  // that another pty may take next.
  EXPECT_FALSE(std::filesystem::is_symlink(std::filesystem::symlink_status(rig.link_path)));
  GloveSample smp;
  const auto t0 = monotonic_ns();
  while (s.state() == SessionState::kStreaming && monotonic_ns() - t0 < 1'000'000'000) {
    s.read(smp, 10'000'000);
  }
  EXPECT_EQ(s.state(), SessionState::kReconnecting);
  EXPECT_LT(static_cast<double>(monotonic_ns() - t0) * 1e-6, 400.0);  // hang-up seen at once
  // While unplugged, read() returns timeouts, never hangs.
  const auto t1 = monotonic_ns();
  EXPECT_EQ(s.read(smp, 100'000'000), Status::kTimeout);
  EXPECT_LT(monotonic_ns() - t1, 600'000'000u);
  rig.server.replug();
  EXPECT_NE(rig.server.pty_path(), "");
  EXPECT_TRUE(std::filesystem::is_symlink(std::filesystem::symlink_status(rig.link_path)));
  ASSERT_EQ(read_records(s, 10, 5'000'000'000), 10) << s.last_error();
  EXPECT_GE(s.counters().reconnects, 1u);
  EXPECT_GE(s.counters().disconnects + s.counters().stalls, 1u);
  (void)first_pty;
}

// With the shipped back-off, a glove back after a long absence streams again well inside the
// daemon's 1 s fault-to-recovered goal: the reconnect delay is capped, not doubled to seconds.
TEST(GloveSessionPty, LongUnplugWithDefaultBackoffRecoversWithinTheCap) {
  PtyRig rig({}, "glove_long_unplug");
  GloveSessionConfig cfg;  // the defaults the daemon runs with
  cfg.stall_periods = 30;  // the shared test machine: no stall verdicts from load
  GloveSession s(make_serial_transport(rig.link_path), cfg);
  ASSERT_EQ(read_records(s, 5, 3'000'000'000), 5) << s.last_error();
  rig.server.unplug();
  GloveSample smp;
  // 2 s away: with an uncapped doubling (50 ms ... 1.6 s) the next attempt would come up to 1.6 s
  // after the replug.
  const auto away_until = monotonic_ns() + 2'000'000'000ULL;
  while (monotonic_ns() < away_until)
    (void)s.read(smp, 50'000'000);
  EXPECT_GE(s.counters().connect_failures, 4u);  // it kept trying meanwhile
  rig.server.replug();
  const auto t0 = monotonic_ns();
  ASSERT_EQ(read_records(s, 1, 3'000'000'000), 1) << s.last_error();
  const double back_ms = static_cast<double>(monotonic_ns() - t0) * 1e-6;
  EXPECT_LT(back_ms, 800.0);  // the cap (250 ms) plus one connect sequence, with room for load
}

TEST(GloveSessionPty, EighteenSensorGloveAndProfileMismatch) {
  GloveSimConfig cfg;
  cfg.sensor_count = 18;
  cfg.right_hand = false;
  PtyRig rig(cfg, "glove18");
  {
    GloveSession s(make_serial_transport(rig.link_path), fast_config());
    GloveSample smp;
    ASSERT_EQ(read_records(s, 3, 3'000'000'000, &smp), 3) << s.last_error();
    EXPECT_EQ(smp.sensor_count, 18);
    EXPECT_EQ(s.info().sensor_count, 18);
    EXPECT_EQ(s.info().right_hand, 2);  // the sim sends 2 for a left hand (0 ends a reply)
  }
  auto cfg22 = fast_config();
  cfg22.expected_sensor_count = 22;
  GloveSession s(make_serial_transport(rig.link_path), cfg22);
  EXPECT_EQ(first_verdict(s), Status::kProtocolError);
  EXPECT_NE(s.last_error().find("18 sensors"), std::string::npos) << s.last_error();
}

// glove.expected_info / expected_version: the glove on the port must identify itself as the one
// configured; another is refused at connect with both names, and keeps being refused.
TEST(GloveSessionPty, AGloveThatIdentifiesAsAnotherIsRefusedNamingBoth) {
  GloveSimConfig cfg;
  cfg.info = "CyberGlove II s/n 1234";
  cfg.version = "2.1";
  PtyRig rig(cfg, "glove_id");
  {
    auto ok = fast_config();
    ok.expected_info = "CyberGlove II s/n 1234";
    ok.expected_version = "2.1";
    GloveSession s(make_serial_transport(rig.link_path), ok);
    ASSERT_EQ(read_records(s, 3, 3'000'000'000), 3) << s.last_error();
  }
  for (const bool info : {true, false}) {
    auto c = fast_config();
    if (info)
      c.expected_info = "CyberGlove II s/n 9999";
    else
      c.expected_version = "3.0";
    GloveSession s(make_serial_transport(rig.link_path), c);
    EXPECT_EQ(first_verdict(s), Status::kProtocolError);
    const std::string want =
        info ? "glove identity ?i = 'CyberGlove II s/n 1234', expected 'CyberGlove II s/n 9999'"
             : "glove version ?V = '2.1', expected '3.0'";
    EXPECT_NE(s.last_error().find(want), std::string::npos) << s.last_error();
    EXPECT_EQ(s.counters().records, 0u);
  }
}

// glove.side: a glove is bound to a hand; one whose ?R names the other hand is refused at connect
// with what it said and where the binding comes from, and keeps being refused. A glove of the
// bound side, or an unbound session, streams; glove_side() reads ?R as the daemon does.
TEST(GloveSessionPty, AGloveOfTheOtherHandIsRefusedNamingWhatItSaidAndTheBinding) {
  for (const bool sim_right : {false, true}) {
    GloveSimConfig gc;
    gc.right_hand = sim_right;
    PtyRig rig(gc, sim_right ? "glove_side_r" : "glove_side_l");
    const hand::Side actual = sim_right ? hand::Side::kRight : hand::Side::kLeft;
    for (const std::optional<hand::Side> bound :
         {std::optional<hand::Side>{}, std::optional{actual}}) {
      auto c = fast_config();
      c.expected_side = bound;
      c.expected_side_source = "test.ini:7: key 'glove.side' = 'x'";
      GloveSession s(make_serial_transport(rig.link_path), c);
      ASSERT_EQ(read_records(s, 3, 3'000'000'000), 3) << s.last_error();
      EXPECT_EQ(glove_side(s.info()), actual);
    }
    auto c = fast_config();
    c.expected_side = hand::other_side(actual);
    c.expected_side_source = "test.ini:7: key 'glove.side' = 'x'";
    GloveSession s(make_serial_transport(rig.link_path), c);
    for (int attempt = 0; attempt < 2; ++attempt)  // refused again on the reconnect
      EXPECT_EQ(first_verdict(s), Status::kProtocolError) << "attempt " << attempt;
    const std::string want = sim_right ? "glove ?R = 1: a right glove, bound as left "
                                         "(test.ini:7: key 'glove.side' = 'x')"
                                       : "glove ?R = 2: a left glove, bound as right "
                                         "(test.ini:7: key 'glove.side' = 'x')";
    EXPECT_NE(s.last_error().find(want), std::string::npos) << s.last_error();
    EXPECT_EQ(s.counters().records, 0u);
  }
}

TEST(GloveSide, QueryRAnswerOneIsRightAnyOtherLeftNoneUnknown) {
  GloveInfo gi;
  EXPECT_FALSE(glove_side(gi).has_value());  // -1: no answer
  gi.right_hand = 1;
  EXPECT_EQ(glove_side(gi), hand::Side::kRight);
  for (const int v : {0, 2, 255}) {
    gi.right_hand = v;
    EXPECT_EQ(glove_side(gi), hand::Side::kLeft) << v;
  }
}

// TIOCEXCL stays on a tty while someone else holds it open (a pty's other side, a serial proxy
// such as ser2net): the transport releases it on close, or its own reconnect after a stall fails
// with EBUSY for any user but root (the packaged service runs as hapticd). Checked as nobody.
TEST(GloveSessionPty, ReopeningATtyAnotherProcessHoldsWorksForAnUnprivilegedUser) {
  PtyRig rig({}, "glove_excl");
  const std::string tty = std::filesystem::canonical(rig.link_path).string();
  ASSERT_EQ(::chmod(tty.c_str(), 0666), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(3);
    auto t = make_serial_transport(tty, 115200);
    if (t->open() != Status::kOk) ::_exit(1);
    t->close();
    ::_exit(t->open() == Status::kOk ? 0 : 2);
  }
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0) << "1: first open failed, 2: the reopen failed (EBUSY), 3: setuid";
}

TEST(GloveSessionPty, Cg3SixteenBitStreaming) {
  GloveSimConfig cfg;
  cfg.cg3 = true;
  PtyRig rig(cfg, "glove_cg3");
  auto c = fast_config();
  c.protocol = GloveProtocol::kCg3Binary16;
  c.rate_hz = 90.0;
  c.status_byte = false;
  GloveSession s(make_serial_transport(rig.link_path), c);
  GloveSample smp;
  ASSERT_EQ(read_records(s, 20, 3'000'000'000, &smp), 20) << s.last_error();
  EXPECT_EQ(smp.sensor_count, 22);
  bool above_255 = false;
  for (int k = 0; k < 22; ++k)
    above_255 = above_255 || smp.raw[static_cast<std::size_t>(k)] > 255;
  EXPECT_TRUE(above_255);  // 12-bit values
  EXPECT_DOUBLE_EQ(s.info().configured_rate_hz, 90.0);
  EXPECT_EQ(s.counters().dropped_frames, 0u);
}

TEST(GloveSessionPty, NoDeviceMeansTimeoutsAndBackoffNotAHang) {
  GloveSession s(make_serial_transport("/nonexistent/ttyGLOVE"), fast_config());
  GloveSample smp;
  const auto t0 = monotonic_ns();
  EXPECT_EQ(s.read(smp, 200'000'000), Status::kTimeout);
  EXPECT_LT(monotonic_ns() - t0, 400'000'000u);
  EXPECT_GE(s.counters().connect_failures, 1u);
  EXPECT_LE(s.counters().connect_failures, 6u);  // backoff, not a spin
  EXPECT_NE(s.last_error().find("/nonexistent/ttyGLOVE"), std::string::npos) << s.last_error();
  s.stop();
  EXPECT_EQ(s.read(smp, 1'000'000), Status::kNotActive);
}

TEST(GloveSessionTcp, WifiGloveOverLoopback) {
  auto link = make_tcp_listener_transport("127.0.0.1", 0, 200'000'000);
  const auto port = tcp_bound_port(*link);
  ASSERT_NE(port, 0);
  SimGloveServer server({}, std::make_shared<RandomMotion>(5));
  server.serve_tcp_client("127.0.0.1", port);
  GloveSession s(std::move(link), fast_config());
  GloveSample smp;
  ASSERT_EQ(read_records(s, 20, 3'000'000'000, &smp), 20) << s.last_error();
  EXPECT_EQ(s.info().sensor_count, 22);
  // The glove drops off the WiFi and comes back.
  server.unplug();
  const auto t0 = monotonic_ns();
  while (s.state() == SessionState::kStreaming && monotonic_ns() - t0 < 1'000'000'000) {
    s.read(smp, 10'000'000);
  }
  EXPECT_NE(s.state(), SessionState::kStreaming);
  server.replug();
  ASSERT_EQ(read_records(s, 10, 5'000'000'000), 10) << s.last_error();
  EXPECT_GE(s.counters().reconnects, 1u);
}

TEST(Transports, DeviceStrings) {
  EXPECT_THROW(make_transport("bogus", 0), std::invalid_argument);
  EXPECT_THROW(make_transport("serial:", 0), std::invalid_argument);
  EXPECT_THROW(make_transport("tcp:99999", 0), std::invalid_argument);
  EXPECT_THROW(make_transport("usb:zz:6001", 0), std::invalid_argument);
  EXPECT_EQ(make_transport("serial:/dev/ttyUSB7", 0)->describe(), "serial:/dev/ttyUSB7");
  const auto t = make_transport("tcp:127.0.0.1:0", 0);
  EXPECT_NE(tcp_bound_port(*t), 0);
}

TEST(Transports, FtdiHelpers) {
  const auto d = ftdi_divisor(115200);
  EXPECT_EQ(d.value, 0x001A);  // 3 MHz / 26
  EXPECT_EQ(d.index, 0);
  EXPECT_NEAR(d.actual_baud, 115200, 115200 * 0.03);
  EXPECT_EQ(ftdi_divisor(3'000'000).value, 0);
  EXPECT_EQ(ftdi_divisor(2'000'000).value, 1);
  const auto d96 = ftdi_divisor(9600);
  EXPECT_EQ(d96.value, 0x4138);  // 312.5 = 312 + 4/8 -> fraction code 1 << 14
  std::vector<std::uint8_t> in;
  for (int p = 0; p < 3; ++p) {
    in.push_back(0x01);
    in.push_back(0x60);
    for (int i = 0; i < (p == 2 ? 5 : 62); ++i)
      in.push_back(static_cast<std::uint8_t>(p * 62 + i));
  }
  std::array<std::uint8_t, 256> out{};
  const auto n = ftdi_strip_status(in, 64, out);
  ASSERT_EQ(n, 62u + 62u + 5u);
  for (std::size_t i = 0; i < n; ++i)
    ASSERT_EQ(out[i], static_cast<std::uint8_t>(i));
  // Status-only packets carry nothing.
  const std::vector<std::uint8_t> idle = {0x01, 0x60, 0x01, 0x60};
  EXPECT_EQ(ftdi_strip_status(idle, 2, out), 0u);
}

TEST(GloveSessionPty, StopFromAnotherThreadUnblocksRead) {
  PtyRig rig({}, "glove_stop");
  GloveSession s(make_serial_transport(rig.link_path), fast_config());
  ASSERT_EQ(read_records(s, 2, 3'000'000'000), 2) << s.last_error();
  rig.server.stall_for(3'000'000'000);  // nothing will arrive
  // A record on its way before the stall is read here, not by the blocked read below (which
  // then returned kOk before stop(), on a loaded machine one run in two).
  ::usleep(30'000);
  GloveSample pending;
  while (s.read(pending, 0) == Status::kOk) {
  }
  std::atomic<std::uint64_t> returned_ns{0};
  std::atomic<int> status{-1};
  std::thread reader([&] {
    GloveSample smp;
    status = static_cast<int>(s.read(smp, 5'000'000'000));
    returned_ns = monotonic_ns();
  });
  ::usleep(100'000);
  const auto t0 = monotonic_ns();
  s.stop();
  reader.join();
  EXPECT_EQ(status.load(), static_cast<int>(Status::kNotActive));
  EXPECT_LT(returned_ns.load() - t0, 300'000'000u);
  EXPECT_EQ(s.state(), SessionState::kStopped);
}
