// tests/support's stand-in threads for the daemon's tests: LoopThread (a step called until its
// owner goes) and GloveFeeder (the acquisition stand-in the servo tests run on).
#include "glove_feeder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>

#include "loop_thread.hpp"
#include "time_scale.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;

/// Waits (scaled, generously) until `done()`.
template <typename Done>
bool eventually(Done done) {
  const auto end = std::chrono::steady_clock::now() + scaled(10s);
  while (!done() && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(1ms);
  return done();
}

TEST(LoopThread, CallsItsStepAgainUntilStoppedAndNotAfter) {
  std::atomic<int> steps{0};
  LoopThread t([&] {
    ++steps;
    std::this_thread::sleep_for(100us);
  });
  EXPECT_TRUE(eventually([&] { return steps.load() >= 3; })) << steps.load();
  t.stop();
  const int at_stop = steps.load();
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(steps.load(), at_stop) << "a step after stop() returned";
  t.stop();  // again: nothing
  EXPECT_EQ(steps.load(), at_stop);
}

TEST(LoopThread, DestructionWaitsForTheStepUnderWay) {
  std::atomic<bool> in_step{false};
  std::atomic<bool> step_done{false};
  {
    LoopThread t([&] {
      in_step = true;
      std::this_thread::sleep_for(20ms);
      step_done = true;
    });
    ASSERT_TRUE(eventually([&] { return in_step.load(); }));
  }
  EXPECT_TRUE(step_done.load()) << "destroyed before its step finished";
}

TEST(GloveFeeder, WritesLiveRecordsInOrderWithTheRampOrZeros) {
  for (const bool ramp : {true, false}) {
    SCOPED_TRACE(ramp ? "ramp" : "zeros");
    daemon::TripleBuffer<daemon::GloveInput> glove;
    GloveFeeder feeder(glove, 1ms, ramp);
    daemon::GloveInput in;
    std::uint64_t last_seq = 0;
    std::uint64_t last_time_ns = 0;
    int seen = 0;
    const bool fed = eventually([&] {
      while (glove.read(in)) {
        EXPECT_GT(in.seq, last_seq);
        EXPECT_GE(in.host_time_ns, last_time_ns);
        EXPECT_LE(in.host_time_ns, daemon::monotonic_ns());
        EXPECT_EQ(in.sensor_count, 22);
        EXPECT_EQ(in.health, daemon::DeviceHealth::kOk);
        const auto want = static_cast<std::uint16_t>(ramp ? in.seq % 250 : 0);
        EXPECT_TRUE(std::all_of(in.raw.begin(), in.raw.end(), [&](auto r) { return r == want; }))
            << "seq " << in.seq;
        last_seq = in.seq;
        last_time_ns = in.host_time_ns;
        ++seen;
      }
      return last_seq > 250;  // past the ramp's first wrap
    });
    EXPECT_TRUE(fed) << seen << " records read, the last seq " << last_seq;
    EXPECT_GE(seen, 2);
    feeder.stop();
    (void)glove.read(in);  // what was written before stop() returned
    std::this_thread::sleep_for(20ms);
    EXPECT_FALSE(glove.read(in)) << "a record after stop(): seq " << in.seq;
  }
}

}  // namespace
}  // namespace hapticd::test
