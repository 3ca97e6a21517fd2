// hapticd-glove-sim and hapticd-glove-probe as processes: pty, faults typed on stdin, TCP, raw
// counts served from a CSV and read back through the real driver.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <stdexcept>
#include <string>
#include <vector>

#include "hapticd/daemon/bag/glove_raw.hpp"
#include "hapticd/daemon/bag/topics.hpp"
#include "hapticd/daemon/bag/writer.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "shell_output.hpp"
#include "test_files.hpp"

namespace {

const std::string kBin = HAPTICD_BIN_DIR;

struct Child {
  pid_t pid = -1;
  FILE* in = nullptr;   // its stdin
  FILE* out = nullptr;  // its stdout
  ~Child() {
    if (in != nullptr) std::fclose(in);
    if (pid > 0) {
      ::kill(pid, SIGTERM);
      int st = 0;
      ::waitpid(pid, &st, 0);
    }
    if (out != nullptr) std::fclose(out);
  }
};

void spawn(Child& c, const std::vector<std::string>& args) {
  int to[2], from[2];
  ASSERT_EQ(::pipe(to), 0);
  ASSERT_EQ(::pipe(from), 0);
  const pid_t parent = ::getpid();
  c.pid = ::fork();
  ASSERT_GE(c.pid, 0);
  if (c.pid == 0) {
    // Never outlives an aborted test (the check closes the race with a parent already gone).
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(to[0], 0);
    ::dup2(from[1], 1);
    ::close(to[1]);
    ::close(from[0]);
    std::vector<char*> argv;
    for (const auto& a : args)
      argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(to[0]);
  ::close(from[1]);
  c.in = ::fdopen(to[1], "w");
  c.out = ::fdopen(from[0], "r");
}

std::string first_line(FILE* f) {
  char buf[512] = {};
  if (std::fgets(buf, sizeof buf, f) == nullptr) return "";
  std::string s(buf);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r'))
    s.pop_back();
  return s;
}

/// The number `key` of the probe's JSON summary line; -1 when there is none.
double json_field(const std::string& json, const std::string& key) {
  const auto j = nlohmann::json::parse(json, nullptr, false);
  if (!j.is_object() || !j.contains(key) || !j.at(key).is_number()) return -1.0;
  return j.at(key).get<double>();
}

std::string run_probe(const std::string& args) {
  return hapticd::test::shell_output(kBin + "/hapticd-glove-probe " + args + " 2>/dev/null").out;
}

std::uint16_t free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(s, reinterpret_cast<sockaddr*>(&sa), sizeof sa);
  socklen_t len = sizeof sa;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&sa), &len);
  ::close(s);
  return ntohs(sa.sin_port);
}

}  // namespace

TEST(GloveProbe, InProcessSimJsonSummary) {
  const auto out = run_probe("--device sim --count 50 --json");
  ASSERT_EQ(json_field(out, "records"), 50.0) << out;
  EXPECT_EQ(json_field(out, "dropped_frames"), 0.0);
  // The rate and the absence of reconnects are timing: under TSan (5-15x slower, beside a soak)
  // the in-process simulator missed 5 periods once and the session reconnected (51 Hz).
#if !defined(__SANITIZE_THREAD__)
  EXPECT_EQ(json_field(out, "reconnects"), 0.0);
  EXPECT_GT(json_field(out, "rate_hz"), 60.0);
#endif
  EXPECT_LT(json_field(out, "rate_hz"), 140.0);
}

TEST(GloveProbe, PrintsWhatItLearnedThenRecords) {
  const auto out = run_probe("--device sim --count 5");
  EXPECT_NE(out.find("sensors: 22"), std::string::npos) << out;
  EXPECT_NE(out.find("hand: right"), std::string::npos) << out;
  EXPECT_NE(out.find("version: hapticd-sim"), std::string::npos) << out;
  EXPECT_NE(out.find("rate: 100.0 Hz"), std::string::npos) << out;
  const std::regex record("\n5 [0-9]+( [0-9]+){22} status=1\n");
  EXPECT_TRUE(std::regex_search(out, record)) << out;
}

TEST(GloveProbe, RejectsBadDevice) {
  const std::string cmd = kBin + "/hapticd-glove-probe --device bogus:1 --count 1 >/dev/null 2>&1";
  EXPECT_NE(std::system(cmd.c_str()), 0);
}

TEST(GloveSimTool, PtyWithFaultsTypedOnStdin) {
  Child sim;
  spawn(sim, {kBin + "/hapticd-glove-sim", "--pty", "--sensors", "18", "--left"});
  const std::string pty = first_line(sim.out);
  ASSERT_TRUE(pty.starts_with("/dev/pts/")) << pty;
  std::fprintf(sim.in, "drop 3\ngarbage 300\n");  // queued before the probe starts streaming
  std::fflush(sim.in);
  // --stall-periods 30: a loaded test machine must not provoke a stall (and a reconnect).
  const auto out =
      run_probe("--device serial:" + pty + " --count 40 --json --timeout 20 --stall-periods 30");
  ASSERT_EQ(json_field(out, "records"), 40.0) << out;
  // The first streamed record is hit by both (skipped with the garbage), the next two are
  // wrong-length frames: dropped, never delivered, and no reconnect is needed.
  EXPECT_GE(json_field(out, "dropped_frames"), 2.0) << out;
  EXPECT_GE(json_field(out, "resyncs"), 1.0) << out;
  EXPECT_EQ(json_field(out, "reconnects"), 0.0) << out;
}

TEST(GloveSimTool, TcpClientToTheProbesListener) {
  const auto port = free_port();
  const std::string cmd = kBin +
                          "/hapticd-glove-probe --device tcp:127.0.0.1:" + std::to_string(port) +
                          " --count 30 --json --timeout 20 2>/dev/null";
  FILE* probe = ::popen(cmd.c_str(), "r");
  ASSERT_NE(probe, nullptr);
  ::usleep(200'000);  // let the probe listen (the sim retries anyway)
  Child sim;
  spawn(sim, {kBin + "/hapticd-glove-sim", "--tcp", std::to_string(port), "--cg3"});
  EXPECT_EQ(first_line(sim.out), "tcp 127.0.0.1:" + std::to_string(port));
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, probe) != nullptr)
    out += buf;
  ::pclose(probe);
  EXPECT_EQ(json_field(out, "records"), 30.0) << out;
  EXPECT_GT(json_field(out, "rate_hz"), 60.0) << out;
}

namespace {

/// The counts of record k, sensor i of the raw CSVs below: spread over the 8-bit range, unlike
/// anything the sensor model would make of a hand.
int raw_count(int k, int i) {
  return 1 + (k * 37 + i * 101 + k * i) % 255;
}

/// Reads n records of the glove on `pty` through the real serial driver.
std::vector<hapticd::drivers::GloveSample> read_session(const std::string& pty, int n) {
  using namespace hapticd::drivers;
  GloveSessionConfig c;
  c.stall_periods = 30;  // generous: the test machine is shared and loaded
  GloveSession s(make_serial_transport(pty), c);
  std::vector<GloveSample> got;
  const auto end = monotonic_ns() + 15'000'000'000ull;
  GloveSample smp;
  while (static_cast<int>(got.size()) < n && monotonic_ns() < end) {
    if (s.read(smp, 50'000'000) == Status::kOk) got.push_back(smp);
  }
  EXPECT_EQ(s.counters().reconnects, 0u)
      << "a reconnect loses the records served while the session was away";
  return got;
}

}  // namespace

TEST(GloveSimTool, RawCsvServedExactlyThroughTheRealDriver) {
  // 40 records with irregular times (mean 10 ms), 22 sensors.
  std::string csv = "# time_s, then the 22 raw counts in record order\n";
  std::vector<double> times;
  for (int k = 0; k < 40; ++k) {
    times.push_back(0.25 + 0.01 * k + (k % 3 == 1 ? 0.004 : 0.0));
    csv += std::to_string(times.back());
    for (int i = 0; i < 22; ++i)
      csv += "," + std::to_string(raw_count(k, i));
    csv += "\n";
  }
  const auto path = hapticd::test::write_tmp("hapticd_tools_test", "raw22.csv", csv);
  Child sim;
  spawn(sim, {kBin + "/hapticd-glove-sim", "--pty", "--motion", "raw:" + path});
  const auto pty = first_line(sim.out);
  ASSERT_EQ(pty.rfind("/dev/pts/", 0), 0u) << pty;
  const auto got = read_session(pty, 60);  // past the end: it loops
  ASSERT_EQ(got.size(), 60u);
  for (std::size_t j = 0; j < got.size(); ++j) {
    const int k = static_cast<int>(j % 40);
    ASSERT_EQ(got[j].sensor_count, 22);
    for (int i = 0; i < 22; ++i) {
      ASSERT_EQ(got[j].raw[static_cast<std::size_t>(i)], raw_count(k, i))
          << "record " << j << " sensor " << i;
    }
  }
  // At the file's times: the first lap's 40 records span 0.394 s (a burst would take ~0).
  const double span = static_cast<double>(got[39].host_time_ns - got[0].host_time_ns) * 1e-9;
  EXPECT_GT(span, 0.3);
  EXPECT_LT(span, 2.0);
}

TEST(GloveSimTool, RawCsvWithoutTimesAtTheGlovesRate) {
  std::string csv;
  for (int k = 0; k < 25; ++k) {
    for (int i = 0; i < 18; ++i)
      csv += (i == 0 ? "" : ",") + std::to_string(raw_count(k, i));
    csv += "\n";
  }
  const auto path = hapticd::test::write_tmp("hapticd_tools_test", "raw18.csv", csv);
  Child sim;
  spawn(sim, {kBin + "/hapticd-glove-sim", "--pty", "--sensors", "18", "--motion", "raw:" + path});
  const auto pty = first_line(sim.out);
  ASSERT_EQ(pty.rfind("/dev/pts/", 0), 0u) << pty;
  const auto got = read_session(pty, 30);
  ASSERT_EQ(got.size(), 30u);
  for (std::size_t j = 0; j < got.size(); ++j) {
    ASSERT_EQ(got[j].sensor_count, 18);
    for (int i = 0; i < 18; ++i) {
      ASSERT_EQ(got[j].raw[static_cast<std::size_t>(i)], raw_count(static_cast<int>(j % 25), i))
          << "record " << j << " sensor " << i;
    }
  }
  // One record per period of the session's 100 Hz: 29 periods.
  const double span = static_cast<double>(got[29].host_time_ns - got[0].host_time_ns) * 1e-9;
  EXPECT_GT(span, 0.2);
}

TEST(GloveSimTool, BadRawCsvIsAnErrorAtStartNamingFileLineAndValue) {
  std::string csv = "# header comment\n";
  for (int i = 0; i < 22; ++i)
    csv += (i == 0 ? "" : ",") + std::string(i == 3 ? "300" : "10");
  csv += "\n";
  const auto path = hapticd::test::write_tmp("hapticd_tools_test", "raw_bad.csv", csv);
  const std::string cmd =
      kBin + "/hapticd-glove-sim --pty --duration 5 --motion raw:" + path + " 2>&1 </dev/null";
  const auto [status, out] = hapticd::test::shell_output(cmd);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find(path + ":2: sensor 4 = '300': not an 8-bit raw count"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("/dev/pts/"), std::string::npos) << "served despite the error: " << out;
}

namespace {

/// A hapticd/msg/GloveRaw sample as XCDR1 little-endian (daemon/dds/idl/hapticd_msgs.idl: three
/// uint64, uint8 sensor_count, uint16 raw[22], two uint8, four uint64), as the daemon writes it.
std::vector<std::uint8_t> glove_raw_cdr(std::uint64_t seq, std::uint64_t t_ns,
                                        const std::array<std::uint16_t, 22>& raw) {
  std::vector<std::uint8_t> b(4 + 104, 0);
  b[1] = 0x01;
  auto put = [&](std::size_t off, const void* v, std::size_t n) { std::memcpy(&b[4 + off], v, n); };
  put(0, &seq, 8);
  put(8, &t_ns, 8);
  put(16, &t_ns, 8);
  b[4 + 24] = 22;
  put(26, raw.data(), 44);
  b[4 + 70] = 1;
  b[4 + 71] = 1;
  put(72, &seq, 8);
  return b;
}

}  // namespace

TEST(GloveSimTool, BagGloveRawServedExactlyThroughTheRealDriver) {
  namespace bag = hapticd::daemon::bag;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("hapticd_tools_test_bag_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::vector<std::array<std::uint16_t, 22>> recs;
  {
    bag::BagWriter w(dir, {bag::find_topic("glove_raw")}, {});
    for (int k = 0; k < 50; ++k) {
      std::array<std::uint16_t, 22> r{};
      for (int i = 0; i < 22; ++i)
        r[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(raw_count(k, i));
      recs.push_back(r);
      // 10 ms apart, but records 20 and 21 read in one burst (the same arrival time).
      const std::uint64_t t =
          5'000'000'000ull + 10'000'000ull * static_cast<std::uint64_t>(k == 21 ? 20 : k);
      const auto cdr = glove_raw_cdr(static_cast<std::uint64_t>(100 + k), t, r);
      ASSERT_TRUE(w.write(0, static_cast<std::int64_t>(t), cdr)) << w.error();
    }
    w.close();
  }
  const auto decoded = bag::read_glove_raw(dir);  // the library's own decoder
  ASSERT_EQ(decoded.size(), 50u);
  EXPECT_EQ(decoded[7].seq, 107u);
  EXPECT_EQ(decoded[7].raw, recs[7]);
  Child sim;
  spawn(sim, {kBin + "/hapticd-glove-sim", "--pty", "--motion", "bag:" + dir.string()});
  const auto pty = first_line(sim.out);
  ASSERT_EQ(pty.rfind("/dev/pts/", 0), 0u) << pty;
  const auto got = read_session(pty, 70);  // past the end: it loops
  ASSERT_EQ(got.size(), 70u);
  for (std::size_t j = 0; j < got.size(); ++j) {
    for (int i = 0; i < 22; ++i) {
      ASSERT_EQ(got[j].raw[static_cast<std::size_t>(i)], recs[j % 50][static_cast<std::size_t>(i)])
          << "record " << j << " sensor " << i;
    }
  }
  const double span = static_cast<double>(got[49].host_time_ns - got[0].host_time_ns) * 1e-9;
  EXPECT_GT(span, 0.4);  // at the recorded times (0.49 s), not in a burst
  std::filesystem::remove_all(dir);
}

// A stored message that is not a GloveRaw is refused by name (a hostile or mislabelled bag),
// not served as counts: a sensor count the glove cannot have, a has_status that is not a
// boolean, or more bytes after the message than a serializer's padding.
TEST(GloveSimTool, TheBagDecoderRefusesWhatIsNotAGloveRaw) {
  namespace bag = hapticd::daemon::bag;
  std::array<std::uint16_t, 22> r{};
  r[3] = 200;
  const auto good = glove_raw_cdr(7, 5'000'000'000ull, r);
  const auto decoded = bag::decode_glove_raw(good);
  EXPECT_EQ(decoded.seq, 7u);
  EXPECT_EQ(decoded.sensor_count, 22u);
  EXPECT_EQ(decoded.raw, r);
  const auto refused = [](std::vector<std::uint8_t> cdr) {
    try {
      (void)bag::decode_glove_raw(cdr);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("(decoded)");
  };
  auto eighteen = good;
  eighteen[4 + 24] = 18;
  EXPECT_EQ(bag::decode_glove_raw(eighteen).sensor_count, 18u);
  auto count = good;
  count[4 + 24] = 30;
  EXPECT_EQ(refused(count), "cdr: sensor_count = 30: not 18 or 22 (not a GloveRaw message?)");
  auto status = good;
  status[4 + 70] = 2;
  EXPECT_EQ(refused(status), "cdr: has_status = 2: not a boolean (not a GloveRaw message?)");
  auto longer = good;
  longer.resize(longer.size() + 8, 0);
  EXPECT_EQ(refused(longer), "cdr: 8 bytes after the message (not a GloveRaw message?)");
  auto padded = good;
  padded.resize(padded.size() + 7, 0);  // at most a serializer's padding
  EXPECT_EQ(bag::decode_glove_raw(padded).seq, 7u);
  auto shorter = good;
  shorter.pop_back();
  EXPECT_NE(refused(shorter), "(decoded)");
}

TEST(GloveSimTool, ABagWithoutGloveRawIsAnErrorAtStart) {
  namespace bag = hapticd::daemon::bag;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("hapticd_tools_test_nobag_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  { bag::BagWriter(dir, {bag::find_topic("hand_state")}, {}).close(); }
  const std::string cmd = kBin +
                          "/hapticd-glove-sim --pty --duration 5 --motion bag:" + dir.string() +
                          " 2>&1 </dev/null";
  const auto [status, out] = hapticd::test::shell_output(cmd);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("no /hapticd/glove_raw topic"), std::string::npos) << out;
  std::filesystem::remove_all(dir);
}
