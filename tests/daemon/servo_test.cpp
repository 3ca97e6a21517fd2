// The servo tick against fakes of its seams (stages.hpp): data flow, stale input, zero force,
// lock-free swaps, no allocation per tick, and the threaded loop (run under TSan in CI's tsan).
#include "servo.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <alloc_counter.hpp>
#include <atomic>
#include <glove_feeder.hpp>
#include <servo_fakes.hpp>
#include <thread>

namespace hapticd::daemon {
namespace {

constexpr std::uint64_t kMs = 1'000'000;

struct FakeSensor final : SensorStage {
  explicit FakeSensor(double gain) : gain_rad(gain) {}
  bool apply(const GloveInput& in, hand::SensorAngles& out) noexcept override {
    ++calls;
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
      out[i] = gain_rad * in.raw[i];
    return true;
  }
  double gain_rad;
  int calls = 0;
};

struct FakeHand final : HandStage {
  void update(const hand::SensorAngles& m, const Eigen::Isometry3d& wrist,
              HandOutput& out) noexcept override {
    out.projected_rad = m;
    out.projection_distance_rad = 0.5;
    for (auto& tip : out.pose.fingertips_world_m)
      tip = wrist.translation();
  }
};

struct FakeTouch final : TouchStage {
  void update(const HandOutput& hand, TouchOutput& out) noexcept override {
    out.contacts = hand.projected_rad[0] > 0.0 ? 1 : 0;
    out.fingers[0].in_contact = out.contacts != 0;
  }
};

// A touch stage that counts its updates and its destruction (which must not be on the servo
// thread: the test checks which thread ran the destructor).
struct CountingTouch final : TouchStage {
  CountingTouch(int id_, std::atomic<int>* destroyed_) : id(id_), destroyed(destroyed_) {}
  ~CountingTouch() override {
    if (destroyed != nullptr) destroyed->fetch_add(1);
    destroyer = std::this_thread::get_id();
  }
  void update(const HandOutput&, TouchOutput& out) noexcept override {
    ++updates;
    out.contacts = static_cast<std::uint32_t>(id);
  }
  int id;
  std::atomic<int>* destroyed;
  int updates = 0;
  static inline std::thread::id destroyer{};
};

// Outputs a fixed force whenever enabled, fault or not (a fault it reports from fault_time_ns on,
// when set): the tick must zero it itself in time.
struct FakeForce final : ForceStage {
  void set_enabled(bool on) noexcept override {
    enabled = on;
    if (!on) ++disables;
  }
  void compute(const HandOutput& /*hand*/, const TouchOutput& touch, const ForceSignals& sig,
               ForceOutput& out) noexcept override {
    signals = sig;
    out.command.wrist_force_n = {value, 0, 0};
    out.command.finger_tension_n = {value, value, value, value, touch.contacts * 1.0};
    out.fault = fault_time_ns != 0 && sig.now_ns >= fault_time_ns;
    out.fault_time_ns = out.fault ? fault_time_ns : 0;
    out.fault_reason = out.fault ? force::FaultReason::kExternal : force::FaultReason::kNone;
    out.fault_seq = out.fault ? fault_seq : 0;
  }
  bool enabled = false;
  int disables = 0;
  std::uint64_t fault_time_ns = 0;
  std::uint64_t fault_seq = 0;  ///< reported with a fault (0: no episode to time)
  double value = 2.0;
  ForceSignals signals{};
};

struct FakeWrist final : test::RecordingWrist {
  DeviceStatus read_pose(WristSample& w) noexcept override {
    w.pose = Eigen::Isometry3d::Identity();
    w.pose.translation() = Eigen::Vector3d(0.1, 0.2, 0.3);
    w.time_ns = ++sample_time_ns;
    return read_status;
  }
  DeviceStatus read_status = DeviceStatus::kOk;
  std::uint64_t sample_time_ns = 0;
};

using FakeFingers = test::RecordingFingers;

struct FakeSink final : StateSink {
  void push(const HandStateRecord& s) noexcept override {
    last = s;
    ++pushes;
  }
  HandStateRecord last{};
  int pushes = 0;
};

ServoParams test_params() {
  ServoParams p;
  p.stale_timeout_ns = 100 * kMs;
  p.fault_ramp_s = 0.02;
  return p;
}

/// One hand's fakes: its glove buffer, its devices and sink, and the stages built on them.
struct FakeHandSet {
  /// The stages on these fakes (the sensor stage's gain `gain_rad` per count).
  ServoStages stages(double gain_rad) {
    ServoStages st;
    auto s = std::make_unique<FakeSensor>(gain_rad);
    sensor = s.get();
    st.sensor = std::move(s);
    st.hand = std::make_unique<FakeHand>();
    st.touch = std::make_unique<FakeTouch>();
    auto f = std::make_unique<FakeForce>();
    force = f.get();
    st.force = std::move(f);
    st.wrist = &wrist;
    st.fingers = &fingers;
    st.sink = &sink;
    return st;
  }
  void record(std::uint64_t t_ns, std::uint16_t value = 100, DeviceHealth h = DeviceHealth::kOk) {
    GloveInput in;
    in.host_time_ns = t_ns;
    in.seq = ++seq;
    in.sensor_count = 22;
    in.raw.fill(value);
    in.health = h;
    in.records = seq;
    glove.write(in);
  }
  TripleBuffer<GloveInput> glove;
  FakeWrist wrist;
  FakeFingers fingers;
  FakeSink sink;
  FakeSensor* sensor = nullptr;
  FakeForce* force = nullptr;
  std::uint64_t seq = 0;
};

struct Rig : FakeHandSet {
  Rig() : servo(std::make_unique<Servo>(stages(0.01), glove, test_params(), kMs)) {}
  std::unique_ptr<Servo> servo;
};

TEST(Servo, OneTickCarriesTheSampleThroughEveryStage) {
  Rig r;
  r.servo->request_forces(true);
  r.record(1000 * kMs, 100);
  r.servo->tick(1001 * kMs);
  const auto& s = r.sink.last;
  EXPECT_EQ(r.sink.pushes, 1);
  EXPECT_FALSE(s.stale);
  EXPECT_TRUE(s.calibrated);
  EXPECT_EQ(s.glove_seq, 1u);
  EXPECT_EQ(s.sample_time_ns, 1000 * kMs);
  EXPECT_DOUBLE_EQ(s.measured_rad[5], 1.0);                     // deadband/calibration stage
  EXPECT_DOUBLE_EQ(s.hand.projected_rad[5], 1.0);               // hand stage
  EXPECT_DOUBLE_EQ(s.hand.pose.fingertips_world_m[2][1], 0.2);  // FK posed by the wrist device
  EXPECT_DOUBLE_EQ(s.wrist_position_m[2], 0.3);
  EXPECT_EQ(s.touch.contacts, 1u);                // touch stage
  EXPECT_DOUBLE_EQ(r.fingers.tension_n[4], 1.0);  // force stage -> device
  EXPECT_DOUBLE_EQ(r.wrist.force_n[0], 2.0);
  EXPECT_TRUE(s.force.enabled);
  ServoStatus st;
  ASSERT_TRUE(r.servo->status(st));
  EXPECT_EQ(st.contacts, 1u);
  EXPECT_FALSE(st.stale);
}

TEST(Servo, CalibrationRunsOncePerRecordNotPerTick) {
  Rig r;
  r.record(0);
  for (int k = 1; k <= 10; ++k)
    r.servo->tick(k * kMs);
  EXPECT_EQ(r.sensor->calls, 1);
  r.record(10 * kMs);
  r.servo->tick(11 * kMs);
  EXPECT_EQ(r.sensor->calls, 2);
}

TEST(Servo, ForcesStayZeroUntilEnabled) {
  Rig r;
  r.record(0);
  r.servo->tick(kMs);
  EXPECT_FALSE(r.sink.last.stale);
  EXPECT_EQ(r.fingers.tension_n, (std::array<double, 5>{}));
  EXPECT_EQ(r.wrist.force_n, Eigen::Vector3d::Zero());
  r.servo->request_forces(true);
  r.servo->tick(2 * kMs);
  EXPECT_TRUE(r.force->enabled);
  EXPECT_DOUBLE_EQ(r.wrist.force_n[0], 2.0);
  r.servo->request_forces(false);
  r.servo->tick(3 * kMs);
  EXPECT_FALSE(r.force->enabled);
  EXPECT_EQ(r.wrist.force_n, Eigen::Vector3d::Zero());
}

TEST(Servo, NoGloveRecordForTheTimeoutIsStaleAndTheForceStageGetsTheRecordsTime) {
  Rig r;
  r.servo->request_forces(true);
  r.record(0);
  std::uint64_t t = kMs;
  for (; t <= 100 * kMs; t += kMs)
    r.servo->tick(t, 2);
  EXPECT_FALSE(r.sink.last.stale);
  // The force stage is given the record's own sample time, not the tick's: its stale check runs
  // from the last good record.
  EXPECT_EQ(r.force->signals.glove_time_ns, 0u);
  EXPECT_TRUE(r.force->signals.glove_ok);
  EXPECT_EQ(r.force->signals.now_ns, 100 * kMs);
  EXPECT_EQ(r.force->signals.overrun_streak, 2u);
  r.servo->tick(t);  // 101 ms after the record: the hand state is stale
  t += kMs;
  EXPECT_TRUE(r.sink.last.stale);
  EXPECT_EQ(r.force->signals.glove_time_ns, 0u);
  // The glove comes back: fresh.
  r.record(t);
  r.servo->tick(t + kMs);
  EXPECT_FALSE(r.sink.last.stale);
  EXPECT_EQ(r.force->signals.glove_time_ns, t);
}

TEST(Servo, AForceStageFaultIsHardStoppedOnePeriodAfterItsRamp) {
  Rig r;  // fault ramp 20 ms, period 1 ms
  r.servo->request_forces(true);
  std::uint64_t t = kMs;
  r.force->fault_time_ns = 10 * kMs;
  for (; t < 31 * kMs; t += kMs) {
    r.record(t);
    r.servo->tick(t);
    ASSERT_DOUBLE_EQ(r.wrist.force_n[0], 2.0) << t;  // the stage's own ramp (none here)
  }
  r.record(t);
  r.servo->tick(t);  // 21 ms after the fault's start
  EXPECT_EQ(r.wrist.force_n, Eigen::Vector3d::Zero());
  EXPECT_EQ(r.fingers.tension_n, (std::array<double, 5>{}));
}

TEST(Servo, GloveInErrorIsStaleAtOnce) {
  Rig r;
  r.record(0);
  r.servo->tick(kMs);
  EXPECT_FALSE(r.sink.last.stale);
  r.record(kMs, 100, DeviceHealth::kError);
  r.servo->tick(2 * kMs);
  EXPECT_TRUE(r.sink.last.stale);
  r.record(2 * kMs, 100, DeviceHealth::kConnecting);
  r.servo->tick(3 * kMs);
  EXPECT_TRUE(r.sink.last.stale);
  r.record(3 * kMs);
  r.servo->tick(4 * kMs);
  EXPECT_FALSE(r.sink.last.stale);
}

TEST(Servo, WristDeviceErrorReachesTheForceStage) {
  Rig r;
  r.servo->request_forces(true);
  r.record(0);
  r.servo->tick(kMs);
  EXPECT_TRUE(r.force->signals.wrist_ok);
  EXPECT_TRUE(r.force->signals.wrist_tracked);
  const std::uint64_t good_sample = r.force->signals.wrist_time_ns;
  EXPECT_NE(good_sample, 0u);
  r.wrist.read_status = DeviceStatus::kError;
  std::uint64_t t = 2 * kMs;
  for (; t < 30 * kMs; t += kMs) {
    r.record(t);
    r.servo->tick(t);
  }
  EXPECT_TRUE(r.sink.last.stale);
  EXPECT_FALSE(r.force->signals.wrist_ok);
  EXPECT_EQ(r.force->signals.wrist_time_ns, good_sample);  // the last good sample ages
  EXPECT_DOUBLE_EQ(r.sink.last.wrist_position_m[0], 0.0);  // a failed read does not pose the hand
  r.wrist.read_status = DeviceStatus::kOk;
  r.record(t);
  r.servo->tick(t);
  EXPECT_FALSE(r.sink.last.stale);
  EXPECT_TRUE(r.force->signals.wrist_ok);
  // A device in its error state is not ok even while its calls succeed.
  r.fingers.health_state = DeviceHealth::kError;
  r.servo->tick(t + kMs);
  EXPECT_FALSE(r.force->signals.fingers_ok);
  EXPECT_TRUE(r.force->signals.wrist_ok);
}

TEST(Servo, NonFiniteForceIsNeverSent) {
  Rig r;
  r.servo->request_forces(true);
  r.record(0);
  r.force->value = std::numeric_limits<double>::quiet_NaN();
  r.servo->tick(kMs);
  EXPECT_EQ(r.wrist.force_n, Eigen::Vector3d::Zero());
  EXPECT_EQ(r.fingers.tension_n, (std::array<double, 5>{}));
  r.force->value = -1.0;  // a finger tension must never push
  r.servo->tick(2 * kMs);
  EXPECT_EQ(r.fingers.tension_n, (std::array<double, 5>{}));
}

TEST(Servo, SensorStageSwapIsTakenAtTheNextTickAndRetiredOffTheServoThread) {
  Rig r;
  r.record(0, 100);
  r.servo->tick(kMs);
  EXPECT_DOUBLE_EQ(r.sink.last.measured_rad[0], 1.0);
  std::unique_ptr<SensorStage> next = std::make_unique<FakeSensor>(0.02);
  ASSERT_TRUE(r.servo->offer_sensor_stage(next));
  EXPECT_EQ(next, nullptr);
  EXPECT_FALSE(r.servo->sensor_swap_done());
  std::unique_ptr<SensorStage> another = std::make_unique<FakeSensor>(0.03);
  EXPECT_FALSE(r.servo->offer_sensor_stage(another));  // one at a time
  EXPECT_NE(another, nullptr);
  r.servo->tick(2 * kMs);
  EXPECT_TRUE(r.servo->sensor_swap_done());
  // The current record is re-applied with the new calibration.
  EXPECT_DOUBLE_EQ(r.sink.last.measured_rad[0], 2.0);
  ASSERT_TRUE(r.servo->offer_sensor_stage(another));  // collects the retired one first
  r.servo->tick(3 * kMs);
  EXPECT_NEAR(r.sink.last.measured_rad[0], 3.0, 1e-12);
}

TEST(Servo, TouchStageSwapIsTakenAtTheNextTickRearmsForcesAndIsRetiredOffTheServoThread) {
  Rig r;
  std::atomic<int> destroyed{0};
  r.servo->request_forces(true);
  r.record(0, 100);
  r.servo->tick(kMs);
  ASSERT_TRUE(r.force->enabled);
  const int disables_before = r.force->disables;
  std::unique_ptr<TouchStage> next = std::make_unique<CountingTouch>(7, &destroyed);
  auto* next_raw = static_cast<CountingTouch*>(next.get());
  ASSERT_TRUE(r.servo->offer_touch_stage(next));
  EXPECT_EQ(next, nullptr);
  EXPECT_FALSE(r.servo->touch_swap_done());
  std::unique_ptr<TouchStage> another = std::make_unique<CountingTouch>(9, &destroyed);
  EXPECT_FALSE(r.servo->offer_touch_stage(another));  // one at a time
  EXPECT_NE(another, nullptr);
  {
    test::ThreadAllocationScope scope;  // the swap itself allocates and frees nothing
    r.servo->tick(2 * kMs);
    EXPECT_EQ(scope.count(), 0u);
  }
  EXPECT_TRUE(r.servo->touch_swap_done());
  EXPECT_EQ(next_raw->updates, 1);
  EXPECT_EQ(r.sink.last.touch.contacts, 7u);
  // Forces were re-armed: disabled (ramp to zero) then enabled again (arming, ramp in).
  EXPECT_EQ(r.force->disables, disables_before + 1);
  EXPECT_TRUE(r.force->enabled);
  // The next offer first frees the retired stage (the Rig's FakeTouch) here, then the one after
  // that frees the CountingTouch 7, on this (control) thread.
  ASSERT_TRUE(r.servo->offer_touch_stage(another));
  r.servo->tick(3 * kMs);
  EXPECT_EQ(r.sink.last.touch.contacts, 9u);
  EXPECT_EQ(destroyed.load(), 0);
  r.servo->collect_retired();
  EXPECT_EQ(destroyed.load(), 1);
  EXPECT_EQ(CountingTouch::destroyer, std::this_thread::get_id());
}

TEST(Servo, TouchStageSwapWithForcesOffLeavesThemOff) {
  Rig r;
  std::unique_ptr<TouchStage> next = std::make_unique<CountingTouch>(3, nullptr);
  ASSERT_TRUE(r.servo->offer_touch_stage(next));
  r.servo->tick(kMs);
  EXPECT_FALSE(r.force->enabled);
  EXPECT_EQ(r.force->disables, 0);
  EXPECT_EQ(r.wrist.force_n, Eigen::Vector3d::Zero());
}

TEST(Servo, TicksAllocateNothing) {
  Rig r;
  r.servo->request_forces(true);
  r.servo->tick(0);  // first tick outside the count
  test::ThreadAllocationScope scope;
  std::uint64_t t = kMs;
  for (int k = 0; k < 20'000; ++k, t += kMs) {
    if (k % 10 == 0) r.record(t, static_cast<std::uint16_t>(k % 200));
    if (k % 5000 == 0) r.wrist.read_status = k % 10000 ? DeviceStatus::kError : DeviceStatus::kOk;
    r.servo->tick(t);
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(r.sink.pushes, 20'001);
}

TEST(Servo, ThreadedLoopWithAcquisitionAndControlThreads) {
  Rig r;
  std::atomic<bool> stop{false};
  std::thread servo([&] { r.servo->run(stop); });
  test::GloveFeeder acquisition(r.glove, std::chrono::milliseconds(8), true);
  // Control thread (this one): swap calibrations and scenes, toggle forces, read status and
  // stats.
  int swaps = 0;
  int touch_swaps = 0;
  std::atomic<int> destroyed{0};
  ServoStatus st;
  for (int k = 0; k < 40; ++k) {
    std::unique_ptr<SensorStage> next = std::make_unique<FakeSensor>(0.01 * (k + 1));
    if (r.servo->offer_sensor_stage(next)) ++swaps;
    std::unique_ptr<TouchStage> touch = std::make_unique<CountingTouch>(k, &destroyed);
    if (r.servo->offer_touch_stage(touch)) ++touch_swaps;
    r.servo->request_forces(k % 2 == 0);
    (void)r.servo->status(st);
    (void)r.servo->stats().wakeup_latency.quantile_ns(0.99);
    r.servo->log().drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  stop.store(true);
  servo.join();
  acquisition.stop();
  r.servo->collect_retired();
  EXPECT_GT(swaps, 10);
  EXPECT_GT(touch_swaps, 10);
  // Every scene but the one in force (and a last pending one) was freed here.
  EXPECT_GE(destroyed.load(), touch_swaps - 2);
  const auto& stats = r.servo->stats();
  // About 200 ms at 1 kHz; a loaded machine may skip periods, which are then counted.
  EXPECT_GT(stats.ticks.load() + stats.skipped_periods.load(), 100u);
  EXPECT_EQ(stats.compute.count(), stats.ticks.load());
  EXPECT_EQ(stats.wakeup_latency.count(), stats.ticks.load());
  EXPECT_EQ(r.sink.pushes, static_cast<int>(stats.ticks.load()));
}

// Two hands in one servo (Servo(std::array<ServoHand, 2>, ...)): each hand its own glove, stages
// and devices in the same tick; force.fault_zeroes decides whether one hand's fault zeroes both.
struct TwoHandRig {
  explicit TwoHandRig(FaultScope scope) {
    std::array<ServoHand, 2> hands;
    for (std::size_t i = 0; i < 2; ++i) {
      hands[i].stages = hand[i].stages(0.01 * static_cast<double>(i + 1));
      hands[i].glove = &hand[i].glove;
    }
    servo = std::make_unique<Servo>(std::move(hands), scope, test_params(), kMs);
  }
  void record(std::size_t i, std::uint64_t t_ns, std::uint16_t value = 100) {
    hand[i].record(t_ns, value);
  }
  void tick(std::uint64_t t_ns) {
    record(0, t_ns);
    record(1, t_ns);
    servo->tick(t_ns);
  }
  std::array<FakeHandSet, 2> hand;
  std::unique_ptr<Servo> servo;
};

TEST(ServoTwoHands, EachHandTicksItsOwnGloveStagesAndDevicesInOneTick) {
  TwoHandRig r(FaultScope::kBoth);
  EXPECT_EQ(r.servo->hand_count(), 2u);
  r.servo->request_forces(true);
  r.record(0, kMs, 100);
  r.record(1, kMs, 50);
  r.servo->tick(kMs);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& h = r.hand[i];
    EXPECT_EQ(h.sink.pushes, 1) << i;
    EXPECT_EQ(h.sensor->calls, 1) << i;
    EXPECT_EQ(h.sink.last.raw[0], i == 0 ? 100 : 50) << i;
    EXPECT_DOUBLE_EQ(h.wrist.force_n[0], 2.0) << i;
    ServoStatus s;
    ASSERT_TRUE(r.servo->status(s, i)) << i;
    EXPECT_FALSE(s.stale) << i;
    EXPECT_FALSE(s.held_by_other_hand) << i;
  }
  // Each hand's own calibration of its own record: 100 x 0.01 and 50 x 0.02.
  EXPECT_DOUBLE_EQ(r.hand[0].sink.last.measured_rad[0], 1.0);
  EXPECT_DOUBLE_EQ(r.hand[1].sink.last.measured_rad[0], 1.0);
  // A hand whose glove stops goes stale alone.
  std::uint64_t t = 2 * kMs;
  for (; t < 150 * kMs; t += kMs) {
    r.record(0, t);
    r.servo->tick(t);
  }
  EXPECT_FALSE(r.hand[0].sink.last.stale);
  EXPECT_TRUE(r.hand[1].sink.last.stale);
  ServoStatus s;
  EXPECT_FALSE(r.servo->status(s, 2));  // no third hand
}

TEST(ServoTwoHands, AFaultInOneHandZeroesBothWithinItsBoundAndTheOtherComesBackAfterIt) {
  TwoHandRig r(FaultScope::kBoth);  // fault ramp 20 ms, period 1 ms
  r.servo->request_forces(true);
  std::uint64_t t = kMs;
  for (; t < 10 * kMs; t += kMs)
    r.tick(t);
  EXPECT_DOUBLE_EQ(r.hand[0].wrist.force_n[0], 2.0);
  r.hand[1].force->fault_time_ns = 10 * kMs;
  r.hand[1].force->fault_seq = 1;
  for (; t < 31 * kMs; t += kMs) {
    r.tick(t);
    // The other hand under the faulted hand's ramp: 1 at its time zero, 0 at fault_ramp_s.
    const double k = std::max(0.0, 1.0 - static_cast<double>(t - 10 * kMs) / (20.0 * kMs));
    ASSERT_NEAR(r.hand[0].wrist.force_n[0], 2.0 * k, 1e-12) << t;
    ASSERT_NEAR(r.hand[0].fingers.tension_n[0], 2.0 * k, 1e-12) << t;
    ASSERT_FALSE(r.hand[0].force->enabled) << t;  // switched off in its own force stage
  }
  r.tick(t);  // the hard stop: 21 ms after the fault's time zero, both hands exactly zero
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(r.hand[i].wrist.force_n, Eigen::Vector3d::Zero()) << i;
    EXPECT_EQ(r.hand[i].fingers.tension_n, (std::array<double, 5>{})) << i;
  }
  ServoStatus s;
  ASSERT_TRUE(r.servo->status(s, 0));
  EXPECT_TRUE(s.held_by_other_hand);
  EXPECT_STREQ(s.force_fault, "none");  // hand 0's own stage has no fault
  ASSERT_TRUE(r.servo->status(s, 1));
  EXPECT_FALSE(s.held_by_other_hand);
  // A forces request while held does not release the held hand.
  r.servo->request_forces(true);
  r.tick(t += kMs);
  EXPECT_FALSE(r.hand[0].force->enabled);
  // The faulted hand's episode, timed to its zero, names its hand.
  FaultEpisode e;
  ASSERT_TRUE(r.servo->take_fault(e));
  EXPECT_EQ(e.hand, 1);
  EXPECT_EQ(e.fault_time_ns, 10 * kMs);
  EXPECT_EQ(e.zero_ns, 31 * kMs);
  // The fault clears: the held hand is switched on again (its stage re-arms and ramps in).
  r.hand[1].force->fault_time_ns = 0;
  r.tick(t += kMs);
  EXPECT_TRUE(r.hand[0].force->enabled);
  EXPECT_DOUBLE_EQ(r.hand[0].wrist.force_n[0], 2.0);
  ASSERT_TRUE(r.servo->status(s, 0));
  EXPECT_FALSE(s.held_by_other_hand);
}

TEST(ServoTwoHands, WithFaultZeroesOwnTheOtherHandsForcesGoOn) {
  TwoHandRig r(FaultScope::kOwn);
  r.servo->request_forces(true);
  r.hand[0].force->fault_time_ns = 10 * kMs;
  std::uint64_t t = kMs;
  for (; t < 40 * kMs; t += kMs) {
    r.tick(t);
    ASSERT_DOUBLE_EQ(r.hand[1].wrist.force_n[0], 2.0) << t;
    ASSERT_TRUE(r.hand[1].force->enabled) << t;
  }
  EXPECT_EQ(r.hand[0].wrist.force_n, Eigen::Vector3d::Zero());
  ServoStatus s;
  ASSERT_TRUE(r.servo->status(s, 1));
  EXPECT_FALSE(s.held_by_other_hand);
}

TEST(ServoTwoHands, TicksAllocateNothing) {
  TwoHandRig r(FaultScope::kBoth);
  r.servo->request_forces(true);
  r.servo->tick(0);  // first tick outside the count
  test::ThreadAllocationScope scope;
  std::uint64_t t = kMs;
  for (int k = 0; k < 20'000; ++k, t += kMs) {
    if (k % 10 == 0) {
      r.record(0, t, static_cast<std::uint16_t>(k % 200));
      r.record(1, t, static_cast<std::uint16_t>(k % 150));
    }
    // A fault in each hand in turn, held and released.
    if (k % 4000 == 0) {
      const std::size_t h = static_cast<std::size_t>(k / 4000) % 2;
      r.hand[h].force->fault_time_ns = t;
      r.hand[1 - h].force->fault_time_ns = 0;
    }
    r.servo->tick(t);
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(r.hand[0].sink.pushes, 20'001);
  EXPECT_EQ(r.hand[1].sink.pushes, 20'001);
}

}  // namespace
}  // namespace hapticd::daemon
