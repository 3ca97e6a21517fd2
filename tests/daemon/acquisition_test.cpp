// The acquisition thread against a fake glove source.
#include "acquisition.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/daemon/config.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "log.hpp"
#include "modules.hpp"

namespace hapticd::daemon {
namespace {

// Delivers `records` records, then reports an error (unplugged) until `replug` is set.
class FakeGlove final : public GloveSource {
 public:
  explicit FakeGlove(int records) : left_(records) {}
  ReadStatus read(GloveInput& out, std::int64_t timeout_ns) noexcept override {
    if (stopped_.load()) return ReadStatus::kClosed;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (left_.load() > 0 || replug.load()) {
      if (left_.load() > 0) left_.fetch_sub(1);
      health_.store(DeviceHealth::kOk);
      out.seq = ++seq_;
      out.host_time_ns = monotonic_ns();
      out.sensor_count = 18;
      out.raw.fill(static_cast<std::uint16_t>(seq_));
      return ReadStatus::kRecord;
    }
    health_.store(DeviceHealth::kError);
    (void)timeout_ns;
    return ReadStatus::kError;
  }
  [[nodiscard]] DeviceHealth health() const noexcept override { return health_.load(); }
  void stop() noexcept override { stopped_.store(true); }
  std::atomic<bool> replug{false};

 private:
  std::atomic<int> left_;
  std::atomic<DeviceHealth> health_{DeviceHealth::kConnecting};
  std::atomic<bool> stopped_{false};
  std::uint64_t seq_ = 0;
};

TEST(Acquisition, RecordsReachTheBufferAndAnUnplugIsSeenWithoutARecord) {
  TripleBuffer<GloveInput> buf;
  auto glove = std::make_unique<FakeGlove>(20);
  auto* g = glove.get();
  Acquisition acq(std::move(glove), buf, 10'000'000);
  EXPECT_EQ(acq.start(0), "");
  GloveInput in;
  std::uint64_t last_seq = 0;
  bool saw_error = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::chrono::steady_clock::now() < end && !saw_error) {
    if (buf.read(in)) {
      if (in.health == DeviceHealth::kOk) {
        EXPECT_GE(in.seq, last_seq);
        last_seq = in.seq;
      }
      saw_error = in.health == DeviceHealth::kError;
    }
  }
  EXPECT_TRUE(saw_error);
  EXPECT_EQ(in.seq, 20u);  // the error carries the last record, not a new one
  EXPECT_EQ(acq.records(), 20u);
  g->replug.store(true);
  bool back = false;
  while (std::chrono::steady_clock::now() < end && !back) {
    back = buf.read(in) && in.health == DeviceHealth::kOk && in.seq > 20;
  }
  EXPECT_TRUE(back);
  acq.stop();
  // After stop the servo thread sees the device as gone.
  GloveInput last;
  while (buf.read(last)) {
  }
  EXPECT_EQ(last.health, DeviceHealth::kError);
}

// The daemon's own glove source (the GloveSession build_modules makes for a serial glove), on
// an acquisition thread that is held up 300 ms now and then (a loaded machine, steal time on a
// VM): every record arrives, in order, and the glove is never reconnected for the delay.
class LateGlove final : public GloveSource {
 public:
  explicit LateGlove(std::unique_ptr<GloveSource> inner) : inner_(std::move(inner)) {}
  ReadStatus read(GloveInput& out, std::int64_t timeout_ns) noexcept override {
    const ReadStatus st = inner_->read(out, timeout_ns);
    if (st == ReadStatus::kRecord && ++records_ % 25 == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the thread is held up
    }
    return st;
  }
  [[nodiscard]] DeviceHealth health() const noexcept override { return inner_->health(); }
  void stop() noexcept override { inner_->stop(); }

 private:
  std::unique_ptr<GloveSource> inner_;
  int records_ = 0;
};

TEST(Acquisition, AThreadHeldUpThreeHundredMillisecondsLosesNoRecordAndNeverReconnects) {
  sim::GloveSimConfig gc;
  gc.seed = 4;
  gc.realtime_priority = 60;  // best effort: streams like hardware on a loaded machine
  sim::SimGloveServer server(gc, std::make_shared<sim::RandomMotion>(4));
  const auto dir =
      std::filesystem::temp_directory_path() / ("hapticd_acq_late_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string link = (dir / "glove").string();
  server.serve_pty(link);
  // The shipped simulated set-up, its glove on this test's pty.
  const auto cfg =
      load_config(std::string(HAPTICD_CONFIG_DIR) + "/hapticd-sim.ini", {"glove.device=" + link});
  ModuleSet m = build_modules(cfg);
  ASSERT_TRUE(m.glove);
  TripleBuffer<GloveInput> buf;
  Acquisition acq(std::make_unique<LateGlove>(std::move(m.glove)), buf, 50'000'000);
  EXPECT_EQ(acq.start(0), "");
  GloveInput in;
  std::uint64_t first_seq = 0;
  std::uint64_t last_seq = 0;
  std::uint64_t reconnects = 0;
  // Ten hold-ups of 300 ms: 100 records read with a 300 ms pause after every 25th.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < end && last_seq < first_seq + 100) {
    if (buf.read(in) && in.health == DeviceHealth::kOk && in.seq != 0) {
      if (first_seq == 0) first_seq = in.seq;
      last_seq = in.seq;
      reconnects = in.reconnects;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  acq.stop();
  server.stop();
  std::filesystem::remove_all(dir);
  EXPECT_GE(last_seq, first_seq + 100) << "records stopped";
  EXPECT_EQ(reconnects, 0u);
}

// Delivers the scripted counts of sensor 0 (the others constant) as fast as asked: a burst the
// servo's ticks could never take one by one. Then times out.
class ScriptGlove final : public GloveSource {
 public:
  explicit ScriptGlove(std::vector<std::uint16_t> counts) : counts_(std::move(counts)) {}
  ReadStatus read(GloveInput& out, std::int64_t /*timeout_ns*/) noexcept override {
    if (stopped_.load()) return ReadStatus::kClosed;
    if (next_ >= counts_.size()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return ReadStatus::kTimeout;
    }
    out.seq = next_ + 1;
    out.host_time_ns = 1000 + next_;
    out.sensor_count = 22;
    out.raw.fill(50);
    out.raw[0] = counts_[next_++];
    return ReadStatus::kRecord;
  }
  [[nodiscard]] DeviceHealth health() const noexcept override { return DeviceHealth::kOk; }
  void stop() noexcept override { stopped_.store(true); }

 private:
  std::vector<std::uint16_t> counts_;
  std::size_t next_ = 0;
  std::atomic<bool> stopped_{false};
};

struct HeldSink final : RawSink {
  void push(const GloveInput& in) noexcept override {
    if (n < held.size()) held[n++] = in.held[0];
  }
  std::array<std::uint16_t, 16> held{};
  std::atomic<std::size_t> n{0};
};

TEST(Acquisition, TheDeadbandHoldsEveryRecordInArrivalOrderWhateverTheServoTakes) {
  // +/-1 count: a move of 2 or more replaces the hold, a move of 1 from it is held.
  const std::vector<std::uint16_t> counts{100, 101, 102, 101, 100, 99, 101, 103, 104, 102};
  const std::vector<std::uint16_t> held{100, 100, 102, 102, 100, 100, 100, 103, 103, 103};
  TripleBuffer<GloveInput> buf;
  HeldSink sink;
  Acquisition acq(std::make_unique<ScriptGlove>(counts), buf, 10'000'000, &sink);
  EXPECT_EQ(acq.start(0), "");
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (sink.n.load() < counts.size() && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  acq.stop();
  ASSERT_EQ(sink.n.load(), counts.size());
  for (std::size_t k = 0; k < counts.size(); ++k)
    EXPECT_EQ(sink.held[k], held[k]) << "record " << k + 1;
  // The servo's buffer holds the newest record and the hold of the whole stream (filtering only
  // the records ticks took, say records 1, 6 and 10: 100, 99, 102, would hold 102, not 103).
  GloveInput in;
  ASSERT_TRUE(buf.read(in));
  EXPECT_EQ(in.seq, counts.size());
  EXPECT_EQ(in.held[0], 103);
  EXPECT_EQ(in.held[1], 50);
}

}  // namespace
}  // namespace hapticd::daemon
