// hapticd-soak's choice of the bound it judges each fault episode of the daemon's against
// (tools/hapticd-soak/soak.hpp, judged_bound_ms): the in-process device bound for force_via sim,
// the bound through the link (force_control/fault_bounds.hpp) for udp and udp-netns, and the
// daemon's own for every other reason. And the process figures it compares at the start and the
// end (settled: a descriptor open for a moment is not a leak).
#include <gtest/gtest.h>

#include "hapticd/force_control/fault_bounds.hpp"
#include "soak.hpp"

namespace hapticd::soak {
namespace {

constexpr std::uint64_t kBridgePeriodNs = 1'000'000;  // the shipped profiles' 1 kHz
constexpr std::uint64_t kWristStaleNs = 10'000'000;   // force_control.ini as shipped
constexpr double kDaemonDeviceBoundMs = 10.0;         // what the daemon's event says

double judged(const std::string& via, const std::string& reason, double daemon_bound_ms,
              std::uint64_t wrist_stale_ns = kWristStaleNs) {
  return judged_bound_ms(via, reason, daemon_bound_ms, kBridgePeriodNs, wrist_stale_ns);
}

TEST(SoakBounds, SimDeviceFaultsAreJudgedAgainstTheInProcessBound) {
  EXPECT_DOUBLE_EQ(judged("sim", "wrist_device_error", kDaemonDeviceBoundMs), 10.0);
  EXPECT_DOUBLE_EQ(judged("sim", "finger_device_error", kDaemonDeviceBoundMs), 10.0);
  EXPECT_FALSE(devices_behind_bridges("sim"));
}

TEST(SoakBounds, UdpWristDeviceFaultsAreJudgedAgainstTheBoundThroughTheLink) {
  for (const char* via : {"udp", "udp-netns"}) {
    EXPECT_TRUE(devices_behind_bridges(via));
    // The daemon says 10 ms; the link's detection time (here the stale check's 10 ms, no hop
    // being stated) is added.
    EXPECT_DOUBLE_EQ(judged(via, "wrist_device_error", kDaemonDeviceBoundMs), 20.0) << via;
    EXPECT_DOUBLE_EQ(judged(via, "wrist_device_error", kDaemonDeviceBoundMs, 5'000'000), 15.0)
        << via;
    force::DeviceFaultTiming t;
    t.link = force::DeviceLink::kUdp;
    EXPECT_DOUBLE_EQ(judged(via, "wrist_device_error", kDaemonDeviceBoundMs),
                     static_cast<double>(force::device_fault_bound_ns(t)) * 1e-6);
  }
}

TEST(SoakBounds, UdpFingerFaultsKeepTheDaemonsBound) {
  // The fingers' interval starts at the daemon's own tick: the link adds nothing to it.
  EXPECT_DOUBLE_EQ(judged("udp", "finger_device_error", kDaemonDeviceBoundMs), 10.0);
  EXPECT_DOUBLE_EQ(judged("udp-netns", "finger_device_error", kDaemonDeviceBoundMs), 10.0);
}

TEST(SoakBounds, OtherReasonsKeepTheDaemonsBoundWhereverTheDevicesAre) {
  for (const char* via : {"sim", "udp", "udp-netns"}) {
    EXPECT_DOUBLE_EQ(judged(via, "stale_wrist", 20.0), 20.0) << via;
    EXPECT_DOUBLE_EQ(judged(via, "stale_input", 60.0), 60.0) << via;
    EXPECT_DOUBLE_EQ(judged(via, "glove_error", 60.0), 60.0) << via;
    EXPECT_DOUBLE_EQ(judged(via, "overrun_streak", 10.0), 10.0) << via;
  }
}

// As shipped (no slack): over when the time passes the judged bound or, where that bound is the
// daemon's own, when the daemon says it was not within it.
TEST(SoakBounds, AnEpisodeIsOverItsBoundByTheTimeOrByTheDaemonsOwnVerdict) {
  EXPECT_FALSE(over_the_bound(54.3, true, 60.0, true, 60.0, 0.0));
  EXPECT_TRUE(over_the_bound(63.7, true, 60.0, false, 60.0, 0.0));  // a TSan run before stop 28
  EXPECT_TRUE(over_the_bound(59.0, true, 60.0, false, 60.0, 0.0));  // the daemon's verdict
  EXPECT_TRUE(over_the_bound(5.0, false, 60.0, true, 60.0, 0.0));   // never reached zero
  // Behind a bridge the judged bound is wider than the daemon's: its verdict does not count.
  EXPECT_FALSE(over_the_bound(15.0, true, 10.0, false, 20.0, 0.0));
  EXPECT_TRUE(over_the_bound(21.0, true, 10.0, false, 20.0, 0.0));
}

// A sanitizer build's slack widens both: the time against bound + slack, also for the daemon's
// own bound; an episode that never reached zero stays over.
TEST(SoakBounds, ASlackWidensTheBoundAndNeverExcusesAForceThatNeverReachedZero) {
  EXPECT_FALSE(over_the_bound(63.7, true, 60.0, false, 60.0, 20.0));
  EXPECT_TRUE(over_the_bound(80.5, true, 60.0, false, 60.0, 20.0));
  EXPECT_TRUE(over_the_bound(5.0, false, 60.0, true, 60.0, 20.0));
  EXPECT_FALSE(over_the_bound(39.0, true, 10.0, false, 20.0, 20.0));
  EXPECT_TRUE(over_the_bound(41.0, true, 10.0, false, 20.0, 20.0));
}

ProcessSnapshot figures(int fds, int threads, std::uint64_t rss_kib, bool valid = true) {
  return {.rss_kib = rss_kib, .threads = threads, .fds = fds, .valid = valid};
}

// A descriptor or a thread held for a moment (the daemon's status file being rewritten) is in
// some snapshots only: the fewest count. The resident size is the last one's.
TEST(SoakSettled, TheFewestDescriptorsAndThreadsAndTheLastResidentSize) {
  const ProcessSnapshot s =
      settled({figures(20, 12, 1000), figures(18, 11, 1100), figures(19, 12, 1300)});
  EXPECT_TRUE(s.valid);
  EXPECT_EQ(s.fds, 18);
  EXPECT_EQ(s.threads, 11);
  EXPECT_EQ(s.rss_kib, 1300u);
}

// A leak is open in every snapshot: it stays in the figure.
TEST(SoakSettled, ALeakInEverySnapshotStaysAndAnUnreadOneMakesItInvalid) {
  EXPECT_EQ(settled({figures(19, 11, 1000), figures(20, 11, 1000), figures(19, 11, 1000)}).fds, 19);
  EXPECT_FALSE(settled({figures(18, 11, 1000), figures(0, 0, 0, false)}).valid);
  EXPECT_FALSE(settled({}).valid);
}

}  // namespace
}  // namespace hapticd::soak
