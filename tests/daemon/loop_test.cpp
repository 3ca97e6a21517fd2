// The servo loop's building blocks: schedule, histograms, triple buffer, SPSC ring, RT log.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "log.hpp"
#include "loop_stats.hpp"
#include "periodic.hpp"
#include "triple_buffer.hpp"

namespace hapticd::daemon {
namespace {

TEST(PeriodicSchedule, OnTimeTicksKeepAbsoluteDeadlines) {
  PeriodicSchedule s(10'000, 1'000);
  // Ticks finishing at varying times inside their period: deadlines stay on the grid (no drift).
  for (int k = 0; k < 1000; ++k) {
    const auto deadline = s.deadline_ns();
    EXPECT_EQ(deadline, 10'000u + 1'000u * k);
    EXPECT_EQ(s.advance(deadline + 100 + (k % 7) * 120), 0u);
  }
  EXPECT_EQ(s.deadline_ns(), 10'000u + 1'000u * 1000);
}

TEST(PeriodicSchedule, OverrunSkipsToTheNextFuturePeriod) {
  PeriodicSchedule s(0, 1'000);
  // The tick for deadline 0 ends at 3'500: periods 1000, 2000, 3000 are missed, next is 4000.
  EXPECT_EQ(s.advance(3'500), 3u);
  EXPECT_EQ(s.deadline_ns(), 4'000u);
  // Ending exactly on the next deadline counts as missing it.
  EXPECT_EQ(s.advance(5'000), 1u);
  EXPECT_EQ(s.deadline_ns(), 6'000u);
  EXPECT_EQ(s.advance(6'999), 0u);
  EXPECT_EQ(s.deadline_ns(), 7'000u);
}

TEST(PeriodicSchedule, RealSleepDoesNotDrift) {
  constexpr std::uint64_t kPeriod = 1'000'000;
  const auto start = monotonic_ns() + kPeriod;
  PeriodicSchedule s(start, kPeriod);
  std::uint64_t skipped = 0;
  for (int k = 0; k < 200; ++k) {
    sleep_until_ns(s.deadline_ns());
    EXPECT_GE(monotonic_ns(), s.deadline_ns());
    skipped += s.advance(monotonic_ns());
  }
  // 200 ticks plus the skipped ones land exactly on the grid: the schedule has no drift.
  EXPECT_EQ(s.deadline_ns(), start + (200 + skipped) * kPeriod);
}

TEST(Histogram, QuantilesAndOverflow) {
  Histogram<1000, 100> h;
  for (int i = 0; i < 100; ++i)
    h.add(i * 1000 + 500);  // one per bin
  EXPECT_EQ(h.count(), 100u);
  EXPECT_EQ(h.quantile_ns(0.5), 50'000u);
  EXPECT_EQ(h.quantile_ns(0.0), 1'000u);
  h.add(10'000'000);  // overflow bin
  h.add(-5);          // clamps to 0
  EXPECT_EQ(h.max_ns(), 10'000'000u);
  EXPECT_EQ(h.quantile_ns(1.0), 10'000'000u);
  EXPECT_EQ(h.bin(0), 2u);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.quantile_ns(0.5), 0u);
}

struct Pattern {
  std::uint64_t seq = 0;
  std::array<std::uint64_t, 16> copy{};
};

TEST(TripleBuffer, ReaderSeesCompleteLatestValues) {
  TripleBuffer<Pattern> tb;
  Pattern p;
  EXPECT_FALSE(tb.read(p));
  constexpr std::uint64_t kN = 200'000;
  std::thread writer([&] {
    Pattern w;
    for (std::uint64_t i = 1; i <= kN; ++i) {
      w.seq = i;
      w.copy.fill(i);
      tb.write(w);
    }
  });
  std::uint64_t last = 0, reads = 0;
  while (last < kN) {
    if (!tb.read(p)) continue;
    ++reads;
    ASSERT_GT(p.seq, last);  // never older, never repeated
    for (auto v : p.copy)
      ASSERT_EQ(v, p.seq);  // never torn
    last = p.seq;
  }
  writer.join();
  EXPECT_FALSE(tb.read(p));
  EXPECT_GT(reads, 0u);
}

TEST(RtLog, DrainsRecordsAndCountsDrops) {
  RtLog log;
  for (int i = 0; i < 300; ++i)
    log.log(LogLevel::kDebug, "record %lld of %lld", i, 300);
  EXPECT_EQ(log.dropped(), 300u - 256u);
  set_log_level(LogLevel::kError);  // keep the test output quiet
  EXPECT_EQ(log.drain(), 256);
  EXPECT_EQ(log.drain(), 0);
  set_log_level(LogLevel::kInfo);
}

}  // namespace
}  // namespace hapticd::daemon
