// The simulated glove in-process: protocol answers, record timing, faults, motion sources.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>

#include "hapticd/drivers/cyberglove_protocol.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "test_files.hpp"

using namespace hapticd;
namespace cg = drivers::cyberglove;
using Bytes = std::vector<std::uint8_t>;
constexpr double kDeg = std::numbers::pi / 180.0;

namespace {

std::string write_tmp(const std::string& name, const std::string& text) {
  return hapticd::test::write_tmp("hapticd_sim_glove_test", name, text);
}

using hapticd::test::error_of;

// Keyframe `k`'s angle of sensor `s` (radians).
double angle(const sim::Keyframe& k, hand::Sensor s) {
  return k.angles_rad[static_cast<std::size_t>(s)];
}

Bytes send(sim::GloveProtocolSim& g, std::initializer_list<std::uint8_t> cmd, std::uint64_t t) {
  Bytes in(cmd), out;
  g.on_input(in.data(), in.size(), t, out);
  return out;
}

}  // namespace

/// The records `p` parses out of `bytes` (its counters keep the rest).
template <class Parser>
int count_records(Parser& p, const Bytes& bytes) {
  std::span<const std::uint8_t> rest(bytes);
  int records = 0;
  while (!rest.empty()) {
    cg::Record r;
    cg::ParseEvent ev;
    rest = rest.subspan(p.parse(rest, r, ev));
    records += ev == cg::ParseEvent::kRecord ? 1 : 0;
  }
  return records;
}

TEST(GloveProtocolSim, AnswersQueriesAndSets) {
  sim::GloveProtocolSim g({}, std::make_shared<sim::RandomMotion>(1));
  EXPECT_EQ(send(g, {'?', 'S'}, 1), (Bytes{'?', 'S', 22, 0}));
  EXPECT_EQ(send(g, {'?', 'G'}, 1), (Bytes{'?', 'G', 3, 0}));
  EXPECT_EQ(send(g, {'?', 'R'}, 1), (Bytes{'?', 'R', 1, 0}));
  EXPECT_EQ(send(g, {'?', 'Q'}, 1), (Bytes{'?', 'Q', 'e', '?', 0}));
  EXPECT_EQ(send(g, {'T', 0x04, 0x80, 0, 1}, 1), (Bytes{'T', 0}));  // 1152 -> 100 Hz
  EXPECT_EQ(send(g, {'F', 0}, 1), (Bytes{'F', 0}));
  EXPECT_FALSE(g.filter_on());
  EXPECT_DOUBLE_EQ(g.rate_hz(), 100.0);
  EXPECT_EQ(send(g, {'T', 0, 1, 0, 1}, 1), (Bytes{'e', 's', 0}));  // too fast
  EXPECT_EQ(send(g, {'Z'}, 1), (Bytes{'e', '?', 0}));
  // Split commands wait for their arguments.
  EXPECT_TRUE(send(g, {'U'}, 1).empty());
  EXPECT_EQ(send(g, {1}, 1), (Bytes{'U', 0}));
  EXPECT_TRUE(g.status_byte_on());
}

TEST(GloveProtocolSim, AsciiDialectSetsOnlyFromWellFormedLines) {
  sim::GloveProtocolSim g({}, std::make_shared<sim::RandomMotion>(1));
  auto line = [&](const std::string& text) {
    Bytes in(text.begin(), text.end()), out;
    g.on_input(in.data(), in.size(), 1, out);
  };
  line("f 0\r");  // the on-glove filter divides the rate
  EXPECT_FALSE(g.filter_on());
  line("t 10 115\r");  // 1150 words: 100.17 Hz
  EXPECT_NEAR(g.rate_hz(), 115200.0 / 1150.0, 1e-9);
  line("t 99999 1\r");   // a number out of range: ignored
  line("t 10\r");        // too few
  line("t 10 115 3\r");  // too many
  line("t 1x 115\r");    // not a number
  line("t 1 1\r");       // too fast (fewer than 115 words)
  EXPECT_NEAR(g.rate_hz(), 115200.0 / 1150.0, 1e-9);
  line("u 1\r");
  EXPECT_TRUE(g.status_byte_on());
  line("u -1\r");
  EXPECT_TRUE(g.status_byte_on());
  line("f 1\r");
  EXPECT_TRUE(g.filter_on());
  line("f 0 0\r");
  EXPECT_TRUE(g.filter_on());
}

TEST(GloveProtocolSim, PollRecordDecodesToTheModelOfTheMotion) {
  hand::SensorAngles pose{};
  pose.fill(0.4);
  sim::GloveProtocolSim g({}, std::make_shared<sim::ConstantMotion>(pose));
  const Bytes rec = send(g, {'G'}, 5);
  ASSERT_EQ(rec.size(), 24u);
  cg::Binary8Parser p({22, false, false});
  cg::Record r;
  cg::ParseEvent ev;
  p.parse(rec, r, ev);
  ASSERT_EQ(ev, cg::ParseEvent::kRecord);
  EXPECT_EQ(r.header, 'G');
  const auto& m = g.model();
  const auto* layout = hand::layout_for(22);
  for (int i = 0; i < 22; ++i) {
    const auto s = static_cast<std::size_t>(layout->order[static_cast<std::size_t>(i)]);
    EXPECT_NEAR(m.gain_rad[s] * (r.raw[static_cast<std::size_t>(i)] - m.offset[s]), 0.4,
                m.gain_rad[s] * 2.6);
  }
}

TEST(GloveProtocolSim, StreamsAtTheConfiguredRateAndFilterHalvesIt) {
  sim::GloveProtocolSim g({}, std::make_shared<sim::RandomMotion>(2));
  const std::uint64_t t0 = 1'000'000'000;
  send(g, {'T', 0x04, 0x80, 0, 1}, t0);
  send(g, {'S'}, t0);  // filter still on (firmware default)
  Bytes out;
  for (std::uint64_t t = t0; t <= t0 + 1'000'000'000; t += 1'000'000)
    g.tick(t, out);
  EXPECT_NEAR(static_cast<double>(out.size()) / 24.0, 40.0, 1.0);
  send(g, {0x03}, t0 + 1'000'000'001);
  send(g, {'F', '0'}, t0 + 1'000'000'001);
  send(g, {'S'}, t0 + 1'000'000'001);
  out.clear();
  for (std::uint64_t t = t0 + 1'000'000'001; t <= t0 + 2'000'000'000; t += 1'000'000)
    g.tick(t, out);
  EXPECT_NEAR(static_cast<double>(out.size()) / 24.0, 100.0, 1.0);
}

TEST(GloveProtocolSim, FaultsGarbageDropsAndStalls) {
  sim::GloveProtocolSim g({}, std::make_shared<sim::RandomMotion>(3));
  const std::uint64_t t0 = 1'000'000'000;
  send(g, {'F', 0}, t0);
  send(g, {'S'}, t0);
  g.inject_garbage(50);
  g.drop_bytes(2);
  Bytes out;
  for (std::uint64_t t = t0; t <= t0 + 200'000'000; t += 1'000'000)
    g.tick(t, out);
  cg::Binary8Parser p({22, false, false});
  const int records = count_records(p, out);
  EXPECT_EQ(out.size(), 20u * 24u + 50u - 2u);
  EXPECT_GE(records, 17);
  EXPECT_LE(records, 18);
  EXPECT_GE(p.counters().dropped_frames + p.counters().skipped_bytes / 24, 2u);
  EXPECT_EQ(g.longest_record_gap_ns(), 10'000'000u) << "streaming at 100 Hz, ticked every ms";
  g.stall_until(t0 + 500'000'000);
  out.clear();
  for (std::uint64_t t = t0 + 200'000'001; t < t0 + 500'000'000; t += 1'000'000)
    g.tick(t, out);
  EXPECT_TRUE(out.empty());
  EXPECT_TRUE(send(g, {'?', 'S'}, t0 + 300'000'000).empty());  // a stalled glove is silent
  for (std::uint64_t t = t0 + 500'000'000; t < t0 + 600'000'000; t += 1'000'000)
    g.tick(t, out);
  EXPECT_NEAR(static_cast<double>(out.size()) / 24.0, 10.0, 1.0);
  // The stall is the longest gap: from the last record before it to the first after it.
  EXPECT_GE(g.longest_record_gap_ns(), 300'000'000u);
  EXPECT_LE(g.longest_record_gap_ns(), 320'000'000u);
  // A stream started again starts its gaps afresh: the time it was off is no gap.
  send(g, {'S'}, t0 + 5'000'000'000);
  const std::uint64_t before = g.longest_record_gap_ns();
  for (std::uint64_t t = t0 + 5'000'000'000; t < t0 + 5'100'000'000; t += 1'000'000)
    g.tick(t, out);
  EXPECT_EQ(g.longest_record_gap_ns(), before);
}

TEST(GloveProtocolSim, Cg3SixteenBitRecords) {
  sim::GloveSimConfig cfg;
  cfg.cg3 = true;
  sim::GloveProtocolSim g(cfg, std::make_shared<sim::RandomMotion>(4));
  const std::uint64_t t0 = 1'000'000'000;
  Bytes in = {'1', 'm', ' ', '3', '1', 'e', 'u', '1', 'S'}, out;
  g.on_input(in.data(), in.size(), t0, out);
  EXPECT_DOUBLE_EQ(g.rate_hz(), 90.0);
  for (std::uint64_t t = t0; t <= t0 + 1'000'000'000; t += 1'000'000)
    g.tick(t, out);
  EXPECT_EQ(out.size() % 61, 0u);
  EXPECT_NEAR(static_cast<double>(out.size()) / 61.0, 90.0, 1.0);
  cg::Cg3Parser p;
  const int records = count_records(p, out);
  EXPECT_EQ(records, static_cast<int>(out.size() / 61));
}

TEST(Motion, PoseProfileKeyframes) {
  const auto path = write_tmp("poses.ini",
                              "[profile]\nname = t\nposes = a1 b1\n"
                              "[pose.a1]\nsay = flat\n[pose.a1.targets]\nindex_mp = 0\n"
                              "[pose.a1.implied]\nthumb_mp = 5 +- 5\n"
                              "[pose.b1]\n[pose.b1.targets]\nindex_mp = 90\nindex_pip = 110\n"
                              "index_dip = 73.3\n");
  const auto frames = sim::load_pose_keyframes(path, 0.5, 2.0);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[1].name, "b1");
  EXPECT_NEAR(angle(frames[0], hand::Sensor::kThumbMp), 5 * kDeg, 1e-12);
  EXPECT_NEAR(angle(frames[1], hand::Sensor::kIndexDip), 73.3 * kDeg, 1e-12);
  sim::KeyframeMotion m(frames, true);
  hand::SensorAngles a{};
  m.angles_at(1.0, a);  // holding a1 (move 0.5 then hold 2)
  EXPECT_NEAR(a[static_cast<std::size_t>(hand::Sensor::kIndexMp)], 0.0, 1e-12);
  m.angles_at(2.75, a);  // half way through the move to b1
  EXPECT_NEAR(a[static_cast<std::size_t>(hand::Sensor::kIndexMp)], 45 * kDeg, 1e-9);
  m.angles_at(4.0, a);
  EXPECT_NEAR(a[static_cast<std::size_t>(hand::Sensor::kIndexMp)], 90 * kDeg, 1e-12);
  EXPECT_EQ(m.frame_at(4.0), 1u);
  const auto bad =
      write_tmp("bad.ini", "[profile]\nposes = a1\n[pose.a1.targets]\nindex_mpp = 3\n");
  EXPECT_NE(error_of([&] {
              sim::load_pose_keyframes(bad, 1, 1);
            }).find("bad.ini:4: key 'pose.a1.targets.index_mpp'"),
            std::string::npos);
}

TEST(Motion, ScriptedSequence) {
  const auto path = write_tmp("script.txt",
                              "# move hold name sensors\n0 1 start index_mp=10\n"
                              "1 1 bend index_pip=50  # keeps index_mp\n");
  const auto frames = sim::load_motion_script(path);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_NEAR(angle(frames[1], hand::Sensor::kIndexMp), 10 * kDeg, 1e-12);
  EXPECT_NEAR(angle(frames[1], hand::Sensor::kIndexPip), 50 * kDeg, 1e-12);
  const auto bad = write_tmp("script_bad.txt", "0 1 a index_mp=ten\n");
  EXPECT_NE(error_of([&] { sim::load_motion_script(bad); }).find("script_bad.txt:1"),
            std::string::npos);
}

TEST(Motion, RandomMotionIsSmoothInRangeAndInsideConstraints) {
  sim::RandomMotion m(9), same(9), other(10);
  hand::SensorAngles a{}, b{}, prev{};
  m.angles_at(0.0, prev);
  double max_step = 0.0;
  for (double t = 0.001; t < 20.0; t += 0.01) {
    m.angles_at(t, a);
    same.angles_at(t, b);
    ASSERT_EQ(a, b);
    for (std::size_t i = 0; i < a.size(); ++i)
      max_step = std::max(max_step, std::abs(a[i] - prev[i]));
    using S = hand::Sensor;
    auto at = [&](S s) { return a[static_cast<std::size_t>(s)]; };
    ASSERT_NEAR(at(S::kIndexDip), 2.0 / 3.0 * at(S::kIndexPip), 1e-12);
    ASSERT_GE(at(S::kIndexPip), 0.0);
    ASSERT_LE(at(S::kIndexPip), 110 * kDeg + 1e-12);
    ASSERT_LE(
        at(S::kMiddleIndexAbduction),
        15 * kDeg * std::max(0.0, 1 - std::max(at(S::kIndexMp), at(S::kMiddleMp)) / (90 * kDeg)) +
            1e-12);
    prev = a;
  }
  EXPECT_LT(max_step, 0.05);  // rad per 10 ms: smooth
  other.angles_at(1.0, b);
  m.angles_at(1.0, a);
  EXPECT_NE(a, b);
}

TEST(Motion, CsvReplayInterpolatesAndLoops) {
  const auto path =
      write_tmp("rec.csv", "time_s,index_mp_deg,wrist_pitch\n0,0,0.1\n1,90,0.3\n2,0,0.1\n");
  const auto m = sim::CsvReplayMotion::load(path);
  EXPECT_EQ(m.rows(), 3u);
  hand::SensorAngles a{};
  m.angles_at(0.5, a);
  EXPECT_NEAR(a[static_cast<std::size_t>(hand::Sensor::kIndexMp)], 45 * kDeg, 1e-12);
  EXPECT_NEAR(a[static_cast<std::size_t>(hand::Sensor::kWristPitch)], 0.2, 1e-12);
  m.angles_at(2.5, a);  // looped
  EXPECT_NEAR(a[static_cast<std::size_t>(hand::Sensor::kIndexMp)], 45 * kDeg, 1e-12);
  const auto bad = write_tmp("rec_bad.csv", "time_s,index_mp\n0,1\n0,2\n");
  EXPECT_NE(error_of([&] { sim::CsvReplayMotion::load(bad); }).find("rec_bad.csv:3"),
            std::string::npos);
  const auto bad2 = write_tmp("rec_bad2.csv", "time_s,pinky\n0,1\n");
  EXPECT_NE(error_of([&] { sim::CsvReplayMotion::load(bad2); }).find("pinky"), std::string::npos);
}

TEST(Motion, ShippedPoseProfilesPlayAsKeyframes) {
  // The calibration module's pose profiles, read as data only.
  const std::string dir = std::string(HAPTICD_CONFIG_DIR) + "/poses/";
  const auto seven = sim::load_pose_keyframes(dir + "default-seven.ini", 0.8, 3.0);
  ASSERT_EQ(seven.size(), 7u);
  EXPECT_EQ(seven[1].name, "b1");
  EXPECT_NEAR(angle(seven[1], hand::Sensor::kIndexPip), 110 * kDeg, 1e-12);
  EXPECT_NEAR(angle(seven[2], hand::Sensor::kThumbIp), 90 * kDeg, 1e-12);
  EXPECT_NEAR(angle(seven[6], hand::Sensor::kPalmArch), 25 * kDeg, 1e-12);
  EXPECT_EQ(sim::load_pose_keyframes(dir + "paper-strict.ini", 0.8, 3.0).size(), 7u);
  EXPECT_EQ(sim::load_pose_keyframes(dir + "vendor-two-pose.ini", 0.8, 3.0).size(), 2u);
}

namespace {

/// rt_priority of each thread of this process whose policy is SCHED_FIFO (/proc/self/task/*/stat).
std::vector<int> fifo_thread_priorities() {
  std::vector<int> out;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream in(task.path() / "stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto close = stat.rfind(')');  // the command name may hold spaces
    if (close == std::string::npos) continue;
    std::istringstream fields(stat.substr(close + 2));
    std::vector<std::string> f;
    for (std::string x; fields >> x;)
      f.push_back(x);
    // After "pid (comm)": field 3 is f[0]; rt_priority is field 40, policy field 41.
    if (f.size() > 38 && f[38] == "1") out.push_back(std::stoi(f[37]));
  }
  return out;
}

}  // namespace

/// Whether this process may run a thread under SCHED_FIFO at `priority` (root with CAP_SYS_NICE,
/// or an RLIMIT_RTPRIO that high): a short-lived thread asks for it. Root alone is not enough:
/// /work/bin/quiet and containers drop CAP_SYS_NICE.
bool fifo_granted(int priority) {
  int rc = -1;
  std::thread probe([&rc, priority] {
    sched_param sp{};
    sp.sched_priority = priority;
    rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  });
  probe.join();
  return rc == 0;
}

TEST(SimGloveServer, StreamsAtTheRequestedRealtimePriority) {
  if (!fifo_granted(60)) GTEST_SKIP() << "this process may not use SCHED_FIFO 60";
  const auto before = fifo_thread_priorities();
  EXPECT_EQ(std::count(before.begin(), before.end(), 60), 0);
  sim::GloveSimConfig cfg;
  cfg.realtime_priority = 60;
  const std::string link = write_tmp("rt_link", "") + ".pty";
  {
    sim::SimGloveServer server(cfg, std::make_shared<sim::RandomMotion>(1));
    server.serve_pty(link);
    const auto during = fifo_thread_priorities();
    EXPECT_EQ(std::count(during.begin(), during.end(), 60), 1);
  }
  const auto after = fifo_thread_priorities();
  EXPECT_EQ(std::count(after.begin(), after.end(), 60), 0);
}

// ---- recorded raw records
// ------------------------------------------------------------------------------

TEST(RawRecording, LoadsCountsWithOrWithoutATimeColumn) {
  std::string timed = "# a capture\n\n";
  std::string untimed;
  for (int k = 0; k < 3; ++k) {
    timed += std::to_string(0.5 + 0.01 * k);
    for (int i = 0; i < 22; ++i) {
      timed += "," + std::to_string(1 + (k * 31 + i * 11) % 255);
      untimed += (i == 0 ? "" : ", ") + std::to_string(1 + (k * 7 + i) % 255);
    }
    timed += "  # record " + std::to_string(k) + "\n";
    untimed += "\n";
  }
  const auto t = sim::RawRecording::load_csv(write_tmp("raw_timed.csv", timed), 22, 8);
  ASSERT_EQ(t.records.size(), 3u);
  ASSERT_EQ(t.times_s.size(), 3u);
  EXPECT_DOUBLE_EQ(t.times_s[2], 0.52);
  EXPECT_EQ(t.records[1][4], 1 + (31 + 44) % 255);
  EXPECT_EQ(t.records[2][21], 1 + (62 + 231) % 255);
  const auto u = sim::RawRecording::load_csv(write_tmp("raw_untimed.csv", untimed), 22, 8);
  ASSERT_EQ(u.records.size(), 3u);
  EXPECT_TRUE(u.times_s.empty());
  EXPECT_EQ(u.records[2][3], 1 + (14 + 3) % 255);
  EXPECT_EQ(u.records[0][21], 22);
}

TEST(RawRecording, BadInputNamesFileLineAndValue) {
  auto row = [](int n, const std::string& first) {
    std::string s = first;
    for (int i = 1; i < n; ++i)
      s += ",100";
    return s + "\n";
  };
  const auto ok18 = row(18, "100");
  auto err = [&](const std::string& name, const std::string& text, int bits = 8) {
    return error_of([&] { sim::RawRecording::load_csv(write_tmp(name, text), 18, bits); });
  };
  // Wrong column count: 22 values for an 18-sensor glove.
  auto e = err("raw_cols.csv", "# x\n" + row(22, "100"));
  EXPECT_NE(e.find("raw_cols.csv:2: 22 values"), std::string::npos) << e;
  // A later line with another shape than the first.
  e = err("raw_cols2.csv", ok18 + ok18 + row(19, "0.5"));
  EXPECT_NE(e.find("raw_cols2.csv:3: 19 values"), std::string::npos) << e;
  // Out of the 8-bit range (0 ends a record on the wire; 256 does not fit).
  e = err("raw_256.csv", ok18 + row(18, "256"));
  EXPECT_NE(e.find("raw_256.csv:2: sensor 1 = '256'"), std::string::npos) << e;
  e = err("raw_0.csv", row(18, "0"));
  EXPECT_NE(e.find("raw_0.csv:1: sensor 1 = '0'"), std::string::npos) << e;
  // 12 bits: 4094 fits, 4095 does not.
  EXPECT_NO_THROW(sim::RawRecording::load_csv(write_tmp("raw_4094.csv", row(18, "4094")), 18, 12));
  e = err("raw_4095.csv", row(18, "4095"), 12);
  EXPECT_NE(e.find("raw_4095.csv:1: sensor 1 = '4095'"), std::string::npos) << e;
  EXPECT_NE(e.find("12-bit"), std::string::npos) << e;
  // Not an integer count, a NaN count.
  e = err("raw_frac.csv", row(18, "12.5"));
  EXPECT_NE(e.find("raw_frac.csv:1: sensor 1 = '12.5'"), std::string::npos) << e;
  e = err("raw_nan.csv", row(18, "nan"));
  EXPECT_NE(e.find("raw_nan.csv:1: sensor 1 = 'nan'"), std::string::npos) << e;
  // Times: non-monotonic, NaN.
  e = err("raw_time.csv", row(19, "0.1") + row(19, "0.2") + row(19, "0.2"));
  EXPECT_NE(e.find("raw_time.csv:3: time = 0.2"), std::string::npos) << e;
  e = err("raw_tnan.csv", row(19, "0.1") + row(19, "NaN"));
  EXPECT_NE(e.find("raw_tnan.csv:2: time = 'NaN'"), std::string::npos) << e;
  // Nothing to serve; a file that is not there.
  e = err("raw_empty.csv", "# only a comment\n");
  EXPECT_NE(e.find("raw_empty.csv: no records"), std::string::npos) << e;
  EXPECT_NE(error_of([] {
              sim::RawRecording::load_csv("/nonexistent/x.csv", 18, 8);
            }).find("/nonexistent/x.csv"),
            std::string::npos);
}

TEST(RawRecording, ValidateAndTheGloveRefuseAMismatch) {
  auto rec = std::make_shared<sim::RawRecording>();
  rec->sensor_count = 18;
  rec->records.assign(2, hand::RawCounts{});
  for (auto& r : rec->records)
    std::fill(r.begin(), r.begin() + 18, std::uint16_t{9});
  rec->records[1][5] = 300;
  auto e = error_of([&] { rec->validate("bag x"); });
  EXPECT_NE(e.find("bag x: record 2: sensor 6 = 300"), std::string::npos) << e;
  rec->records[1][5] = 9;
  rec->times_s = {0.0, 0.0};
  e = error_of([&] { rec->validate("bag x"); });
  EXPECT_NE(e.find("bag x: record 2: time"), std::string::npos) << e;
  rec->times_s.clear();
  sim::GloveSimConfig cfg;  // 22 sensors
  e = error_of([&] { sim::GloveProtocolSim g(cfg, rec); });
  EXPECT_NE(e.find("18 sensors"), std::string::npos) << e;
  cfg.sensor_count = 18;
  EXPECT_NO_THROW(sim::GloveProtocolSim(cfg, rec));
}

/// The records `g` sends on ticks every 1 ms from `from` to `to`, parsed by `p`, each with the time
/// of the tick that sent it.
template <class Parser>
std::vector<std::pair<hand::RawCounts, std::uint64_t>> ticked_records(sim::GloveProtocolSim& g,
                                                                      Parser& p, std::uint64_t from,
                                                                      std::uint64_t to) {
  std::vector<std::pair<hand::RawCounts, std::uint64_t>> got;
  for (std::uint64_t t = from; t <= to; t += 1'000'000) {
    Bytes out;
    g.tick(t, out);
    std::span<const std::uint8_t> rest(out);
    while (!rest.empty()) {
      cg::Record r;
      cg::ParseEvent ev;
      rest = rest.subspan(p.parse(rest, r, ev));
      if (ev == cg::ParseEvent::kRecord) got.emplace_back(r.raw, t);
    }
  }
  return got;
}

/// Four raw records (every count 10, 11, 12, 13) at 0, 0.1, 0.2 and 0.3 s: a lap lasts 0.4 s.
std::shared_ptr<sim::RawRecording> four_timed_records() {
  auto rec = std::make_shared<sim::RawRecording>();
  rec->sensor_count = 22;
  for (int k = 0; k < 4; ++k) {
    hand::RawCounts r{};
    std::fill(r.begin(), r.begin() + 22, static_cast<std::uint16_t>(10 + k));
    rec->records.push_back(r);
  }
  rec->times_s = {0.0, 0.1, 0.2, 0.3};
  return rec;
}

/// A simulator serving four_timed_records() (filter off: the rate is the period's) and a parser
/// of what it sends.
struct TimedRawStream {
  explicit TimedRawStream(bool keep_time) : g(config(keep_time), four_timed_records()) {
    send(g, {'F', 0}, 0);
    period = static_cast<std::uint64_t>(1e9 / g.rate_hz());
  }
  static sim::GloveSimConfig config(bool keep_time) {
    sim::GloveSimConfig cfg;
    cfg.raw_keep_time = keep_time;
    return cfg;
  }
  /// The records served from `from` to `to` (ticked every ms): each one's first count and its
  /// time in ms after `origin`.
  std::vector<std::pair<int, double>> served(std::uint64_t from, std::uint64_t to,
                                             std::uint64_t origin) {
    std::vector<std::pair<int, double>> got;
    for (const auto& [raw, t] : ticked_records(g, p, from, to))
      got.emplace_back(raw[0], static_cast<double>(t - origin) * 1e-6);
    return got;
  }
  sim::GloveProtocolSim g;
  cg::Binary8Parser p{{22, false, false}};
  std::uint64_t period = 0;
};

TEST(GloveProtocolSim, ARestartedStreamResumesTheRawRecordingWhereItWas) {
  // A host that reconnects (stop, then S again) gets the next record not yet served, one period
  // after its S, and the rest at their spacing: nothing of the recording is skipped or repeated.
  TimedRawStream st(false);
  auto& g = st.g;
  const std::uint64_t t0 = 1'000'000'000;
  const auto period = st.period;
  auto served = [&](std::uint64_t from, std::uint64_t to, std::uint64_t origin) {
    return st.served(from, to, origin);
  };
  send(g, {'S'}, t0);
  auto a = served(t0, t0 + period + 150'000'000, t0 + period);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].first, 10);
  EXPECT_EQ(a[1].first, 11);
  send(g, {cg::kStop}, t0 + 500'000'000);
  const std::uint64_t t1 = t0 + 2'000'000'000;  // away 1.5 s: nothing served meanwhile
  EXPECT_TRUE(served(t0 + 500'000'000, t1 - 1'000'000, t0).empty());
  send(g, {'S'}, t1);
  auto b = served(t1, t1 + period + 250'000'000, t1 + period);
  ASSERT_EQ(b.size(), 3u);
  const int expect_count[] = {12, 13, 10};  // then the next lap begins
  const double expect_ms[] = {0, 100, 200};
  for (std::size_t j = 0; j < b.size(); ++j) {
    EXPECT_EQ(b[j].first, expect_count[j]) << j;
    EXPECT_NEAR(b[j].second, expect_ms[j], 1.0) << j;
  }
}

TEST(GloveProtocolSim, WithKeepTimeARestartedStreamGoesOnWithTheRecordingsTime) {
  // raw_keep_time (hapticd-glove-sim --keep-time): the host's new S does not shift the recording:
  // the records due while it was away are not served, the next is the one due by the first
  // stream's time.
  TimedRawStream st(true);
  auto& g = st.g;
  const std::uint64_t t0 = 1'000'000'000;
  const std::uint64_t start = t0 + st.period;  // the recording's first record
  send(g, {'S'}, t0);
  ASSERT_EQ(st.served(t0, start + 150'000'000, start).size(), 2u);
  send(g, {cg::kStop}, t0 + 500'000'000);
  EXPECT_TRUE(st.served(t0 + 500'000'000, t0 + 2'000'000'000, t0).empty());
  // Again 2.05 s after the first S: 5 laps and 50 ms of the recording's time have passed since its
  // first record, so the next is record 1 of the sixth lap, due at start + 2.1 s.
  const std::uint64_t t1 = t0 + 2'050'000'000;
  send(g, {'S'}, t1);
  const auto b = st.served(t1, start + 2'360'000'000, start);
  ASSERT_EQ(b.size(), 3u);
  const int expect_count[] = {11, 12, 13};
  const double expect_ms[] = {2100, 2200, 2300};
  for (std::size_t j = 0; j < b.size(); ++j) {
    EXPECT_EQ(b[j].first, expect_count[j]) << j;
    EXPECT_NEAR(b[j].second, expect_ms[j], 1.0) << j;
  }
}

TEST(GloveProtocolSim, ServesRawRecordsExactlyAtTheirTimesAndLoops) {
  auto rec = std::make_shared<sim::RawRecording>();
  rec->sensor_count = 22;
  rec->bits = 12;
  for (int k = 0; k < 4; ++k) {
    hand::RawCounts r{};
    for (int i = 0; i < 22; ++i)
      r[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(1 + (k * 997 + i * 181) % 4094);
    rec->records.push_back(r);
  }
  rec->times_s = {10.0, 10.1, 10.15, 10.45};  // mean interval 0.15 s: a lap lasts 0.6 s
  sim::GloveSimConfig cfg;
  cfg.cg3 = true;
  sim::GloveProtocolSim g(cfg, rec);
  const std::uint64_t t0 = 1'000'000'000;
  send(g, {'1', 'S'}, t0);
  const std::uint64_t start = t0 + static_cast<std::uint64_t>(1e9 / g.rate_hz());
  cg::Cg3Parser p;
  std::vector<hand::RawCounts> got;
  std::vector<std::uint64_t> when;
  for (const auto& [raw, t] : ticked_records(g, p, t0, start + 1'300'000'000)) {
    got.push_back(raw);
    when.push_back(t - start);
  }
  // Laps at 0, 0.6 and 1.2 s: records at 0, .1, .15, .45, .6, .7, .75, 1.05, 1.2 s.
  ASSERT_EQ(got.size(), 9u);
  const std::uint64_t expect_ms[] = {0, 100, 150, 450, 600, 700, 750, 1050, 1200};
  for (std::size_t j = 0; j < got.size(); ++j) {
    EXPECT_EQ(got[j], rec->records[j % 4]) << j;
    EXPECT_NEAR(static_cast<double>(when[j]) * 1e-6, static_cast<double>(expect_ms[j]), 1.0) << j;
  }
  // Asked for 8-bit records, a CG3 sends count / 16 as for its own sensors.
  sim::GloveProtocolSim g8(cfg, rec);
  send(g8, {'S'}, t0);
  Bytes out;
  g8.tick(t0 + 100'000'000, out);
  cg::Binary8Parser p8({22, false, false});
  cg::Record r;
  cg::ParseEvent ev;
  p8.parse(out, r, ev);
  ASSERT_EQ(ev, cg::ParseEvent::kRecord);
  EXPECT_EQ(r.raw[7], std::clamp(rec->records[0][7] / 16, 1, 255));
}
