// Replays every glove capture under tests/drivers/captures/ (hapticd-glove-probe --capture DIR)
// through the real GloveSession and CyberGlove parser: the same identity, the same commands in
// the same order, the same records. The captures here so far come from the simulator (their
// identity.json says so); a real glove's capture drops in as another directory
// (docs/DRIVERS.md, "Glove captures").
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "glove_capture.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/profiles.hpp"

namespace {

using namespace hapticd;
namespace fs = std::filesystem;

const fs::path kCaptures = fs::path(HAPTICD_SOURCE_DIR) / "tests/drivers/captures";

struct Record {
  int sensors = 0;
  std::vector<unsigned> raw;
};

std::vector<Record> load_records(const fs::path& p) {
  std::ifstream in(p);
  std::vector<Record> out;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    Record r;
    ss >> r.sensors;
    unsigned v = 0;
    while (ss >> v)
      r.raw.push_back(v);
    out.push_back(r);
  }
  return out;
}

struct Replayed {
  std::vector<Record> records;
  drivers::GloveInfo info;
  std::size_t tx_mismatches = 0;
};

Replayed replay(const fs::path& dir, std::vector<glove_capture::Event> events, std::size_t n) {
  const auto id = nlohmann::json::parse(std::ifstream(dir / "identity.json"));
  drivers::GloveSessionConfig cfg;
  const std::string profile = id.value("profile", "");
  if (!profile.empty()) {
    cfg = drivers::session_config_from(drivers::load_glove_profile(
        std::string(HAPTICD_CONFIG_DIR) + "/devices/" + fs::path(profile).filename().string()));
  }
  auto transport = std::make_unique<glove_capture::ReplayTransport>(std::move(events));
  const auto* t = transport.get();
  drivers::GloveSession session(std::move(transport), cfg);
  Replayed out;
  drivers::GloveSample s;
  const auto deadline = drivers::monotonic_ns() + 10'000'000'000ULL;
  while (out.records.size() < n && drivers::monotonic_ns() < deadline && !t->finished()) {
    if (session.read(s, 50'000'000) != drivers::Status::kOk) continue;
    Record r;
    r.sensors = s.sensor_count;
    for (int i = 0; i < s.sensor_count; ++i)
      r.raw.push_back(s.raw[static_cast<std::size_t>(i)]);
    out.records.push_back(r);
  }
  out.info = session.info();
  out.tx_mismatches = t->tx_mismatches();
  session.stop();
  return out;
}

std::vector<fs::path> capture_dirs() {
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(kCaptures)) {
    if (e.is_directory()) dirs.push_back(e.path());
  }
  std::sort(dirs.begin(), dirs.end());
  return dirs;
}

TEST(GloveCaptures, EveryCaptureReplaysToItsIdentityCommandsAndRecords) {
  const auto dirs = capture_dirs();
  ASSERT_FALSE(dirs.empty());
  for (const auto& dir : dirs) {
    SCOPED_TRACE(dir.string());
    const auto id = nlohmann::json::parse(std::ifstream(dir / "identity.json"));
    const auto expected = load_records(dir / "records.txt");
    ASSERT_EQ(expected.size(), id.at("records").get<std::size_t>());
    ASSERT_GT(expected.size(), 10u);
    const auto got =
        replay(dir, glove_capture::load_io_log((dir / "io.log").string()), expected.size());
    EXPECT_EQ(got.tx_mismatches, 0u);
    EXPECT_EQ(got.info.sensor_count, id.at("sensors").get<int>());
    EXPECT_EQ(std::string(got.info.version.data()), id.at("version").get<std::string>());
    EXPECT_EQ(std::string(got.info.info.data()), id.at("info").get<std::string>());
    ASSERT_EQ(got.records.size(), expected.size());
    for (std::size_t k = 0; k < expected.size(); ++k) {
      ASSERT_EQ(got.records[k].sensors, expected[k].sensors) << "record " << k;
      ASSERT_EQ(got.records[k].raw, expected[k].raw) << "record " << k;
    }
  }
}

TEST(GloveCaptures, ACorruptedByteOrAWrongCommandIsSeen) {
  const fs::path dir = capture_dirs().front();
  const auto expected = load_records(dir / "records.txt");
  auto events = glove_capture::load_io_log((dir / "io.log").string());
  // Flip one byte in the middle of the record stream: a record changes or is dropped.
  std::size_t rx_seen = 0;
  for (auto& e : events) {
    if (e.kind == glove_capture::Event::Kind::kRx && ++rx_seen == 40 && e.bytes.size() > 8) {
      e.bytes[e.bytes.size() / 2] ^= 0x5a;
      break;
    }
  }
  const auto got = replay(dir, events, expected.size());
  bool same = got.records.size() == expected.size();
  for (std::size_t k = 0; same && k < expected.size(); ++k)
    same = got.records[k].raw == expected[k].raw;
  EXPECT_FALSE(same);

  // A command the capture did not record (the session sends another rate): counted.
  auto events2 = glove_capture::load_io_log((dir / "io.log").string());
  for (auto& e : events2) {
    if (e.kind == glove_capture::Event::Kind::kTx && e.bytes.size() >= 2) {
      e.bytes[1] ^= 0x01;
      break;
    }
  }
  EXPECT_GT(replay(dir, events2, 5).tx_mismatches, 0u);
}

TEST(GloveCaptures, TheProbeWritesACaptureThatReplays) {
  const fs::path dir = fs::temp_directory_path() / ("probe-capture-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string probe = std::string(HAPTICD_BIN_DIR) + "/hapticd-glove-probe";
  ASSERT_EQ(std::system(
                (probe + " --device sim --count 30 --capture " + dir.string() + " > /dev/null 2>&1")
                    .c_str()),
            0);
  const auto expected = load_records(dir / "records.txt");
  ASSERT_EQ(expected.size(), 30u);
  const auto got =
      replay(dir, glove_capture::load_io_log((dir / "io.log").string()), expected.size());
  EXPECT_EQ(got.tx_mismatches, 0u);
  ASSERT_EQ(got.records.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k)
    EXPECT_EQ(got.records[k].raw, expected[k].raw) << k;
  // A capture is never overwritten.
  EXPECT_NE(std::system(
                (probe + " --device sim --count 5 --capture " + dir.string() + " > /dev/null 2>&1")
                    .c_str()),
            0);
  EXPECT_EQ(load_records(dir / "records.txt").size(), 30u);
  fs::remove_all(dir);
}

TEST(GloveCaptures, AMalformedLogIsNamedWithItsLine) {
  const fs::path p = fs::temp_directory_path() / ("bad-io-" + std::to_string(::getpid()) + ".log");
  std::ofstream(p) << "10 open ok\n20 rx 3f5\n";
  try {
    (void)glove_capture::load_io_log(p.string());
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(p.string() + ":2:"), std::string::npos) << e.what();
  }
  std::ofstream(p) << "10 open ok\n5 rx 00\n";
  EXPECT_THROW((void)glove_capture::load_io_log(p.string()), std::runtime_error);
  fs::remove(p);
}

}  // namespace
