// The acquisition thread against a fake glove source.
#include "acquisition.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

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

}  // namespace
}  // namespace hapticd::daemon
