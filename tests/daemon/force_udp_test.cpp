// The udp force-device plug-in and hapticd-force-bridge on loopback (docs/FORCE_DEVICES.md, "The
// UDP protocol"): forces reach the bridge's device and the wrist pose comes back; a killed bridge
// faults the daemon's device within the watchdog's bound; a bridge whose daemon vanishes zeroes
// its device within its own; malformed packets are counted and never applied, on both sides; a
// version mismatch is refused with a message naming both versions; the servo calls allocate
// nothing.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <mutex>
#include <random>
#include <thread>

#include "alloc_counter.hpp"
#include "force_plugin.hpp"
#include "loop_thread.hpp"
#include "time_scale.hpp"
#include "udp_support.hpp"

namespace hapticd::test::udp_test {
namespace {

using namespace std::chrono_literals;
using daemon::DeviceHealth;
using daemon::DeviceStatus;

const std::string kWristProfile = HAPTICD_CONFIG_DIR "/devices/cyberforce.ini";
const std::string kFingerProfile = HAPTICD_CONFIG_DIR "/devices/cybergrasp.ini";
const std::string kMotion = "motion=" HAPTICD_CONFIG_DIR "/motions/wrist-explore-demo.ini";
constexpr unsigned kWatchdog = 10;  ///< periods: the watchdog under test
/// The watchdog where it is not what is tested (1 s): a stall of the loaded machine must not end
/// the session in the middle of another test.
constexpr unsigned kCalm = 1000;
constexpr std::uint64_t kPeriodNs = 1'000'000;  ///< the profiles' 1 kHz

std::string bridge_config(std::uint16_t port, unsigned watchdog = kWatchdog) {
  return "bridge=127.0.0.1:" + std::to_string(port) +
         " watchdog_periods=" + std::to_string(watchdog);
}

/// Opens `p` on the bridge at `port` for `profile`'s device, with the calm watchdog: "" or why not.
std::string open_calm(UdpPlugin& p, std::uint16_t port,
                      const std::string& profile = kWristProfile) {
  return p.open(bridge_config(port, kCalm), drivers::load_force_device_profile(profile));
}

daemon::PluginSpec udp_spec(const std::string& section, const std::string& config) {
  daemon::PluginSpec s;
  s.section = section;
  s.source = "force_udp_test.ini";
  s.plugin = "udp";
  s.path = plugin_path("udp");
  s.config = config;
  s.config_dir = HAPTICD_CONFIG_DIR;
  return s;
}

TEST(ForceUdp, ForcesReachTheBridgeAndTheWristPoseComesBack) {
  TempDir dir;
  BridgeProcess bridge(dir, kWristProfile, "sim", kMotion, kCalm);
  UdpPlugin p;
  ASSERT_EQ(open_calm(p, bridge.port()), "");
  EXPECT_TRUE(bridge.wait_for("session ", 5000ms)) << bridge.output();
  const double f[3] = {1.5, -0.5, 0.25};
  hapticd_force_wrist_sample s{};
  int reads_ok = 0;
  std::uint64_t first_time = 0;
  (void)tick_until(
      [&](std::uint64_t /*tick_ns*/) {
        EXPECT_NE(p.health_as_the_daemon(), HAPTICD_FORCE_HEALTH_ERROR) << p.reason();
        if (p.t().read_wrist(p.h(), &s) == HAPTICD_FORCE_OK) {
          // Never stamped in the future: against the clock after the read, not the tick's time
          // before it (the plug-in's receive thread can stamp a newer sample meanwhile; under
          // TSan a preempted test thread saw one 0.5 ms past the tick time + 1 ms).
          const std::uint64_t after = now_ns();
          ++reads_ok;
          EXPECT_GT(s.time_ns, 0u);
          EXPECT_LE(s.time_ns, after + 1'000'000);
          if (first_time == 0) first_time = s.time_ns;
        }
        EXPECT_EQ(p.t().write_wrist(p.h(), f), HAPTICD_FORCE_OK);
        const auto st = p.stats();
        return reads_ok > 300 && st.last_applied_n[0] == f[0];
      },
      3000ms);
  const auto st = p.stats();
  // The bridge's device was given exactly the force sent (within its limits), and echoed it.
  EXPECT_EQ(st.last_applied_n[0], f[0]);
  EXPECT_EQ(st.last_applied_n[1], f[1]);
  EXPECT_EQ(st.last_applied_n[2], f[2]);
  EXPECT_GT(st.last_echo_seq, 0u);
  EXPECT_LE(st.last_echo_seq, st.last_sent_seq);
  EXPECT_GT(reads_ok, 300);
  // The pose is the simulator's: inside the profile's workspace, a unit quaternion, and its time
  // moves on.
  const auto prof = drivers::load_force_device_profile(kWristProfile);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_GE(s.position_m[i], prof.workspace_min_m[i] - 0.05);
    EXPECT_LE(s.position_m[i], prof.workspace_max_m[i] + 0.05);
  }
  const double* q = s.orientation_wxyz;
  EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0, 1e-6);
  EXPECT_GT(s.time_ns, first_time);
  EXPECT_EQ(st.sessions, 1u);
  for (auto r : st.rejected)
    EXPECT_EQ(r, 0u);
  EXPECT_GT(st.last_rtt_ns, 0u);
  p.close();  // a bye: the bridge zeroes at once
  EXPECT_TRUE(bridge.wait_for("bye: session", 5000ms)) << bridge.output();
}

TEST(ForceUdp, FingerTensionsReachTheBridge) {
  TempDir dir;
  BridgeProcess bridge(dir, kFingerProfile, "sim", "", kCalm);
  UdpPlugin p;
  ASSERT_EQ(open_calm(p, bridge.port(), kFingerProfile), "");
  const double t5[5] = {0.5, 1.0, 1.5, 2.0, 2.5};
  (void)tick_until(
      [&](std::uint64_t) {
        (void)p.t().health(p.h());
        EXPECT_EQ(p.t().write_fingers(p.h(), t5), HAPTICD_FORCE_OK);
        return p.stats().last_applied_n[4] == t5[4];
      },
      3000ms);
  const auto st = p.stats();
  for (std::size_t i = 0; i < 5; ++i)
    EXPECT_EQ(st.last_applied_n[i], t5[i]);
}

// Through hapticd's loader, as the daemon runs it: a killed bridge is a device error at the first
// tick after watchdog_periods periods without a state (the force controller then ramps to zero
// in fault_ramp_s), reported naming the plug-in and the bridge. The bound is checked against the
// ticks' own timeline: a tick delayed by the loaded machine delays the decision by as much.
// (The daemon-level figure, force zero, is integration_daemon_forces_test's.)
TEST(ForceUdp, AKilledBridgeFaultsTheDeviceWithinTheWatchdogBound) {
  TempDir dir;
  auto bridge = std::make_unique<BridgeProcess>(dir, kWristProfile, "sim", kMotion, kCalm);
  const auto prof = drivers::load_force_device_profile(kWristProfile);
  auto opened = daemon::open_wrist_plugin(udp_spec("wrist", bridge_config(bridge->port())), prof);
  auto& link = *opened.link;
  daemon::WristSample w;
  int ok = 0;
  (void)tick_until(
      [&](std::uint64_t) {
        if (link.read_pose(w) == DeviceStatus::kOk) ++ok;
        (void)link.write_force({1.0, 0.0, 0.0});
        return ok >= 200 && link.health() == DeviceHealth::kOk;
      },
      scaled(5000ms));
  ASSERT_GE(ok, 200);
  ASSERT_EQ(link.health(), DeviceHealth::kOk);
  bridge->kill();  // SIGKILL and reaped: no state is sent after this
  const std::uint64_t killed = now_ns();
  std::uint64_t faulted = 0;
  const std::uint64_t gap = tick_until(
      [&](std::uint64_t t) {
        const DeviceStatus st = link.read_pose(w);
        (void)link.write_force({1.0, 0.0, 0.0});
        if (st == DeviceStatus::kError && link.health() == DeviceHealth::kError) faulted = t;
        return faulted != 0;
      },
      5000ms);
  ASSERT_NE(faulted, 0u) << "the device never faulted after the bridge was killed";
  // The last state may sit in the socket until the next tick takes it (one gap), the watchdog
  // then runs from that take and is seen by the first tick after it (another gap at most).
  const std::uint64_t bound = kWatchdog * kPeriodNs + kPeriodNs + 2 * gap;
  EXPECT_LE(faulted - killed, bound)
      << "faulted " << (faulted - killed) / 1e6 << " ms after the kill";
  const std::string report = link.take_report();
  EXPECT_NE(report.find("plug-in 'udp'"), std::string::npos) << report;
  EXPECT_NE(report.find("no state from the bridge at 127.0.0.1:"), std::string::npos) << report;
  // A new bridge on the same port: the loader's recover() brings the device back.
  const std::uint16_t port = bridge->port();
  bridge.reset();
  BridgeProcess again(dir, kWristProfile, "sim", kMotion, kCalm,
                      "127.0.0.1:" + std::to_string(port));
  (void)tick_until(
      [&](std::uint64_t) {
        (void)link.read_pose(w);
        return link.health() == DeviceHealth::kOk;
      },
      5000ms);
  EXPECT_EQ(link.health(), DeviceHealth::kOk) << again.output();
  EXPECT_EQ(link.read_pose(w), DeviceStatus::kOk);
  link.close();
}

// The daemon stops sending (it vanished: no bye): the bridge commands zero after its watchdog and
// says how long after the last command.
TEST(ForceUdp, ABridgeWhoseDaemonVanishesZeroesItsDevice) {
  TempDir dir;
  BridgeProcess bridge(dir, kWristProfile, "sim", kMotion, kWatchdog);
  {
    UdpPlugin p;
    ASSERT_EQ(open_calm(p, bridge.port()), "");
    const double f[3] = {2.0, 0.0, 0.0};
    (void)tick_until(
        [&](std::uint64_t) {
          (void)p.t().health(p.h());
          (void)p.t().write_wrist(p.h(), f);
          return p.stats().last_applied_n[0] == 2.0;
        },
        3000ms);
    ASSERT_EQ(p.stats().last_applied_n[0], 2.0);
    // Vanish: the handle is dropped without its close (no bye); the socket goes with the
    // process in real life, here it simply stops sending.
    ASSERT_TRUE(bridge.wait_for("watchdog: no command", 5000ms)) << bridge.output();
  }
  // The last watchdog line (a stall of this loaded machine before the force arrived may have
  // ended an earlier session the same way).
  std::string out = bridge.output();
  out = out.substr(out.rfind("watchdog: no command"));
  const auto at = out.find("(last ");
  const auto was = out.find("; was ", at);
  ASSERT_TRUE(at != std::string::npos && was != std::string::npos) << out;
  const double after_ms = std::stod(out.substr(at + 6));
  EXPECT_EQ(std::stod(out.substr(was + 6)), 2.0) << "the force it was holding";
  // Its bound: watchdog_periods periods plus one (the loop's check), and what the machine's load
  // added to the bridge's own loop (its period lateness is not visible here: generous, scaled).
  EXPECT_GE(after_ms, kWatchdog - 0.001) << "not before its watchdog";
  EXPECT_LE(after_ms, kWatchdog + 1.0 + scaled(50ms).count()) << out;
}

/// A relay between the plug-in and the bridge that loses and delays datagrams both ways, in user
/// space: what netem does, for where the kernel has no sch_netem (the namespace test's netem case
/// then skips). Seeded, so a run's losses are the same every time.
class LossyRelay {
 public:
  LossyRelay(std::uint16_t bridge_port, double loss, std::uint64_t delay_ns, std::uint64_t seed)
      : bridge_(RawSocket::address("127.0.0.1", bridge_port)),
        delay_ns_(delay_ns),
        rng_(seed),
        loss_(loss) {}
  [[nodiscard]] std::uint16_t port() const { return front_.port(); }
  void set_loss(double l) { loss_ = l; }

 private:
  struct Item {
    std::uint64_t release_ns;
    bool to_bridge;
    std::size_t n;
    udp::Buffer b;
  };
  void take(const RawSocket& from_sock, bool to_bridge) {
    Item it{};
    sockaddr_in from{};
    it.n = from_sock.recv(it.b, from, 0);
    if (it.n == 0) return;
    if (to_bridge) {
      plugin_ = from;
      have_plugin_ = true;
    }
    if (std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < loss_.load()) return;
    it.to_bridge = to_bridge;
    it.release_ns = now_ns() + delay_ns_;
    queue_.push_back(it);
  }
  /// One pass of the relay's thread: what arrived, each way, then what is due.
  void relay() {
    take(front_, true);
    take(back_, false);
    const std::uint64_t t = now_ns();
    while (!queue_.empty() && queue_.front().release_ns <= t) {
      const Item& it = queue_.front();
      if (it.to_bridge) {
        back_.send_to(bridge_, it.b.data(), it.n);
      } else if (have_plugin_) {
        front_.send_to(plugin_, it.b.data(), it.n);
      }
      queue_.pop_front();
    }
    std::this_thread::sleep_for(50us);
  }

  RawSocket front_;  ///< the plug-in's side
  RawSocket back_;   ///< the bridge's side
  sockaddr_in bridge_;
  sockaddr_in plugin_{};
  bool have_plugin_ = false;
  std::uint64_t delay_ns_;
  std::mt19937_64 rng_;
  std::atomic<double> loss_;
  std::deque<Item> queue_;
  LoopThread thread_{[this] { relay(); }};
};

// Loss (10 % each way) and delay (2 ms each way) between the two: forces arrive, the pose comes
// back, the round trip shows the delay; then everything lost: the plug-in faults within its
// watchdog and the bridge zeroes after its own.
TEST(ForceUdp, ThroughALossyDelayingRelayForcesArriveAndTotalLossZeroesBothSides) {
  constexpr unsigned kW = 50;
  TempDir dir;
  BridgeProcess bridge(dir, kWristProfile, "sim", kMotion, kW);
  LossyRelay relay(bridge.port(), 0.10, 2'000'000, 7);
  UdpPlugin p;
  ASSERT_EQ(p.open(bridge_config(relay.port(), kW) + " handshake_ms=5000",
                   drivers::load_force_device_profile(kWristProfile)),
            "");
  const double f[3] = {1.25, 0.0, -0.5};
  hapticd_force_wrist_sample s{};
  int ok = 0, ticks = 0;
  (void)tick_until(
      [&](std::uint64_t) {
        (void)p.health_as_the_daemon();
        if (p.t().read_wrist(p.h(), &s) == HAPTICD_FORCE_OK) ++ok;
        (void)p.t().write_wrist(p.h(), f);
        return ++ticks >= 1000;
      },
      10000ms);
  auto st = p.stats();
  EXPECT_GE(ok, ticks / 2) << bridge.output();
  EXPECT_EQ(st.last_applied_n[0], f[0]) << "the force reached the bridge's device";
  EXPECT_EQ(st.last_applied_n[2], f[2]);
  EXPECT_GT(st.lost, 0u) << "the relay lost no state";
  EXPECT_GE(st.last_rtt_ns, 3'500'000u) << "2 ms each way";
  EXPECT_GT(s.time_ns, 0u);
  // Everything lost from now on.
  const std::size_t from = bridge.output().size();
  relay.set_loss(1.0);
  const std::uint64_t cut = now_ns();
  std::uint64_t faulted = 0;
  const std::uint64_t gap = tick_until(
      [&](std::uint64_t t) {
        (void)p.t().write_wrist(p.h(), f);
        if (p.t().health(p.h()) == HAPTICD_FORCE_HEALTH_ERROR) faulted = t;
        return faulted != 0;
      },
      5000ms);
  ASSERT_NE(faulted, 0u);
  // Packets already in the relay's 2 ms queue still arrive after the cut.
  EXPECT_LE(faulted - cut, kW * kPeriodNs + kPeriodNs + 2'000'000 + 2 * gap);
  EXPECT_NE(p.reason().find("no state from the bridge"), std::string::npos) << p.reason();
  ASSERT_TRUE(eventually(
      [&] { return bridge.output().find("watchdog: no command", from) != std::string::npos; },
      5000ms))
      << bridge.output();
  const std::string out = bridge.output().substr(from);
  const double after_ms = std::stod(out.substr(out.find("(last ") + 6));
  EXPECT_GE(after_ms, kW - 0.001);
  EXPECT_LE(after_ms, kW + 1.0 + scaled(50ms).count()) << out;
}

// Malformed packets to the bridge, from a raw client that speaks the protocol: every kind is
// counted by reason and none changes what the device is given.
TEST(ForceUdp, TheBridgeCountsAndIgnoresMalformedPackets) {
  TempDir dir;
  BridgeProcess bridge(dir, kWristProfile, "sim", kMotion, kCalm);
  RawSocket c;
  const sockaddr_in to = RawSocket::address("127.0.0.1", bridge.port());
  udp::Buffer b{}, r{};
  udp::Header h;
  h.session = 77;
  h.seq = 1;
  h.type = udp::Type::kHello;
  udp::Hello hello;
  hello.max_force_n = 8.8;
  c.send_to(to, b.data(), udp::encode(h, hello, b));
  udp::Header rh;
  ASSERT_GT(recv_type(c, udp::Type::kWelcome, r, rh, 5000), 0u) << bridge.output();
  std::uint32_t seq = 1;
  auto command = [&](std::array<double, 5> f, std::uint32_t s, std::uint32_t session = 77) {
    udp::Header ch;
    ch.type = udp::Type::kCommand;
    ch.session = session;
    ch.seq = s;
    ch.send_time_ns = now_ns();
    udp::Command cmd;
    cmd.force_n = f;
    const std::size_t n = udp::encode(ch, cmd, b);
    c.send_to(to, b.data(), n);
    return n;
  };
  // The applied force as the bridge's states echo it, once it is `want`.
  auto applied_becomes = [&](double want) {
    const std::uint64_t end = now_ns() + scaled(5000ms).count() * 1'000'000ull;
    while (now_ns() < end) {
      command({want, 0, 0, 0, 0}, ++seq);
      udp::State s;
      udp::Reject why{};
      const std::size_t n = recv_type(c, udp::Type::kState, r, rh, 50);
      if (n > 0 && udp::decode({r.data(), n}, s, why) && s.applied_n[0] == want) return true;
      std::this_thread::sleep_for(1ms);
    }
    return false;
  };
  ASSERT_TRUE(applied_becomes(1.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Each malformed packet, then a check that the device still holds 1.0 N.
  const std::size_t n = command({0.5, 0, 0, 0, 0}, ++seq);
  const std::uint32_t good_seq = seq;
  c.send_to(to, b.data(), n - 8);  // wrong size (and seq already used: size is checked first)
  b[0] ^= 0xff;
  c.send_to(to, b.data(), n);           // bad magic
  command({3.0, 0, 0, 0, 0}, seq);      // sequence going back (repeated)
  command({3.0, 0, 0, 0, 0}, seq - 1);  // older
  command({nan, 0, 0, 0, 0}, ++seq);    // NaN
  command({0, std::numeric_limits<double>::infinity(), 0, 0, 0}, ++seq);
  command({50.0, 0, 0, 0, 0}, ++seq);     // beyond the CyberForce's 8.8 N
  command({1.0, 0, 0, 0, 0}, ++seq, 78);  // another session
  {
    udp::Header vh;
    vh.type = udp::Type::kCommand;
    vh.session = 77;
    vh.seq = ++seq;
    vh.version = 2;
    c.send_to(to, b.data(), udp::encode(vh, udp::Command{}, b));  // other version
    vh.version = udp::kProtocolVersion;
    vh.type = udp::Type::kState;
    c.send_to(to, b.data(), udp::encode(vh, udp::State{}, b));  // a type the bridge does not take
  }
  // The last good command was 0.5 N: the states keep echoing it, not 3, 50 or NaN.
  // (States sent before it arrived are still queued: only those echoing it or later count.)
  int after = 0;
  for (int i = 0; i < 200; ++i) {
    udp::State s;
    udp::Reject why{};
    const std::size_t got = recv_type(c, udp::Type::kState, r, rh, 50);
    if (got == 0) break;  // the bridge's watchdog ended the session: no more states
    if (udp::decode({r.data(), got}, s, why) && s.echo_seq >= good_seq) {
      ++after;
      EXPECT_EQ(s.echo_seq, good_seq);
      EXPECT_EQ(s.applied_n[0], 0.5);
    }
  }
  EXPECT_GT(after, 0);
  ASSERT_TRUE(bridge.wait_for("wrong size", 5000ms)) << bridge.output();
  const std::string needle =
      "1 wrong size, 1 bad magic, 1 other protocol version, 1 unexpected "
      "type, 1 other session, 2 sequence going back, 2 NaN or infinity, 1 "
      "value out of range";
  EXPECT_TRUE(bridge.wait_for(needle, 5000ms)) << bridge.output();
}

/// A stand-in bridge on loopback for the plug-in's side: welcomes a hello, then sends a state
/// each millisecond from its own thread; inject() sends a crafted packet to the plug-in.
class FakeBridge {
 public:
  explicit FakeBridge(std::uint16_t refuse_version = 0) : refuse_version_(refuse_version) {}
  [[nodiscard]] std::uint16_t port() const { return sock_.port(); }

  /// Sends `edit(header, state)` to the plug-in (after its hello), `cut` bytes short, its type
  /// byte replaced by `type_byte` when non-zero.
  template <typename Edit>
  void inject(Edit edit, std::size_t cut = 0, std::uint8_t type_byte = 0) {
    std::lock_guard<std::mutex> l(m_);
    udp::Header h = next_header();
    udp::State s = good_state();
    edit(h, s);
    udp::Buffer b{};
    const std::size_t n = udp::encode(h, s, b);
    if (type_byte != 0) b[6] = type_byte;
    sock_.send_to(peer_, b.data(), n - cut);
  }
  [[nodiscard]] bool welcomed() const { return welcomed_; }

 private:
  udp::Header next_header() {
    udp::Header h;
    h.type = udp::Type::kState;
    h.session = session_;
    h.seq = ++seq_;
    h.send_time_ns = now_ns();
    return h;
  }
  static udp::State good_state() {
    udp::State s;
    s.health = udp::kHealthOk;
    s.position_m = {0.1, 0.0, 0.1};
    return s;
  }
  /// One pass of the bridge's thread: a hello answered (refused or welcomed), then, once
  /// welcomed, a state.
  void serve() {
    udp::Buffer b{};
    sockaddr_in from{};
    const std::size_t n = sock_.recv(b, from, 1);
    std::lock_guard<std::mutex> l(m_);
    udp::Header h;
    udp::Reject why{};
    if (n > 0 && udp::decode_header({b.data(), n}, h, why) && h.type == udp::Type::kHello) {
      peer_ = from;
      session_ = h.session;
      if (refuse_version_ != 0) {
        udp::Header rh;
        rh.version = refuse_version_;
        rh.type = udp::Type::kRefuse;
        rh.session = h.session;
        rh.seq = 1;
        udp::Refuse rf;
        udp::put_text(rf.reason, "a newer bridge");
        udp::Buffer o{};
        sock_.send_to(peer_, o.data(), udp::encode(rh, rf, o));
        return;
      }
      udp::Welcome w;
      w.max_force_n = 8.8;
      udp::Buffer o{};
      sock_.send_to(peer_, o.data(), udp::encode(next_header_of(udp::Type::kWelcome), w, o));
      welcomed_ = true;
    }
    if (welcomed_) {
      udp::Buffer o{};
      sock_.send_to(peer_, o.data(), udp::encode(next_header(), good_state(), o));
    }
  }
  udp::Header next_header_of(udp::Type t) {
    udp::Header h = next_header();
    h.type = t;
    return h;
  }

  RawSocket sock_;
  std::uint16_t refuse_version_;
  std::mutex m_;
  sockaddr_in peer_{};
  std::uint32_t session_ = 0;
  std::uint32_t seq_ = 0;
  std::atomic<bool> welcomed_{false};
  LoopThread thread_{[this] { serve(); }};
};

TEST(ForceUdp, ThePluginCountsAndIgnoresMalformedStates) {
  FakeBridge fake;
  UdpPlugin p;
  ASSERT_EQ(open_calm(p, fake.port()), "");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  fake.inject([](udp::Header&, udp::State&) {}, 8);                  // size
  fake.inject([](udp::Header& h, udp::State&) { h.version = 9; });   // version
  fake.inject([](udp::Header& h, udp::State&) { h.session ^= 1; });  // session
  (void)p.t().health(p.h());
  fake.inject([](udp::Header& h, udp::State&) { h.seq = 1; });  // sequence: the welcome's, taken
  fake.inject([&](udp::Header&, udp::State& s) { s.position_m[0] = nan; });             // NaN
  fake.inject([](udp::Header&, udp::State& s) { s.orientation_wxyz = {2, 0, 0, 0}; });  // range
  fake.inject([](udp::Header&, udp::State& s) { s.health = 0; });                       // range
  fake.inject([](udp::Header&, udp::State&) {}, 0, 1);  // a hello's type: size (a hello is 48)
  hapticd_force_wrist_sample s{};
  udp::Stats st;
  const auto end = std::chrono::steady_clock::now() + scaled(3000ms);
  while (std::chrono::steady_clock::now() < end) {
    (void)p.t().health(p.h());
    ASSERT_EQ(p.t().read_wrist(p.h(), &s), HAPTICD_FORCE_OK);
    EXPECT_EQ(s.position_m[0], 0.1) << "a rejected state was applied";
    st = p.stats();
    if (st.rejected[static_cast<std::size_t>(udp::Reject::kRange)] >= 2) break;
    std::this_thread::sleep_for(1ms);
  }
  auto n = [&](udp::Reject r) { return st.rejected[static_cast<std::size_t>(r)]; };
  EXPECT_EQ(n(udp::Reject::kSize), 2u);
  EXPECT_EQ(n(udp::Reject::kVersion), 1u);
  EXPECT_EQ(n(udp::Reject::kSession), 1u);
  EXPECT_EQ(n(udp::Reject::kSequence), 1u);
  EXPECT_EQ(n(udp::Reject::kNonFinite), 1u);
  EXPECT_EQ(n(udp::Reject::kRange), 2u);
  EXPECT_EQ(p.t().health(p.h()), HAPTICD_FORCE_HEALTH_OK);
}

TEST(ForceUdp, AVersionMismatchIsRefusedWithAClearMessage) {
  {  // the plug-in meets a bridge of version 2
    FakeBridge fake(2);
    UdpPlugin p;
    const std::string msg = p.open(bridge_config(fake.port()) + " handshake_ms=2000",
                                   drivers::load_force_device_profile(kWristProfile));
    EXPECT_NE(msg.find("refused: it speaks UDP protocol version 2, this plug-in version 1"),
              std::string::npos)
        << msg;
  }
  {  // the bridge meets a plug-in of version 2
    TempDir dir;
    BridgeProcess bridge(dir, kWristProfile, "sim", kMotion, kWatchdog);
    RawSocket c;
    udp::Buffer b{}, r{};
    udp::Header h;
    h.version = 2;
    h.session = 5;
    h.seq = 1;
    h.type = udp::Type::kHello;
    c.send_to(RawSocket::address("127.0.0.1", bridge.port()), b.data(),
              udp::encode(h, udp::Hello{}, b));
    udp::Header rh;
    const std::size_t n = recv_type(c, udp::Type::kRefuse, r, rh, 5000);
    ASSERT_GT(n, 0u);
    udp::Refuse rf;
    udp::Reject why{};
    ASSERT_TRUE(udp::decode({r.data(), n}, rf, why));
    EXPECT_STREQ(rf.reason.data(),
                 "this bridge speaks UDP protocol version 1, the plug-in sent version 2");
    EXPECT_EQ(rh.version, udp::kProtocolVersion);
  }
  {  // no bridge at all: open fails in handshake_ms, naming the address
    RawSocket silent;
    UdpPlugin p;
    const std::string msg = p.open(bridge_config(silent.port()) + " handshake_ms=200",
                                   drivers::load_force_device_profile(kWristProfile));
    EXPECT_NE(msg.find("no welcome from a bridge at 127.0.0.1:"), std::string::npos) << msg;
  }
}

TEST(ForceUdp, BadConfigurationIsRefusedNamingTheItem) {
  const auto prof = drivers::load_force_device_profile(kWristProfile);
  auto refusal = [&](const std::string& cfg) {
    try {
      daemon::check_force_plugin(udp_spec("wrist", cfg), prof);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refusal("").find("no bridge=HOST:PORT"), std::string::npos);
  EXPECT_NE(refusal("bridge=127.0.0.1").find("item 'bridge=127.0.0.1'"), std::string::npos);
  EXPECT_NE(refusal("bridge=h:1 watchdog_periods=0")
                .find("'watchdog_periods=0': must be a whole number in 1..1000"),
            std::string::npos);
  EXPECT_NE(refusal("bridge=h:1 speed=3").find("item 'speed=3'"), std::string::npos);
  EXPECT_NE(refusal("bridge=h:1 x").find("force_udp_test.ini: key 'wrist.plugin' = 'udp'"),
            std::string::npos);
  EXPECT_EQ(refusal("bridge=127.0.0.1:7510 watchdog_periods=20 handshake_ms=500"), "");
}

// The plug-in's servo calls, through hapticd's loader, allocate nothing per packet.
TEST(ForceUdp, TheServoCallsAllocateNothing) {
  TempDir dir;
  BridgeProcess bridge(dir, kWristProfile, "sim", kMotion, kCalm);
  const auto prof = drivers::load_force_device_profile(kWristProfile);
  auto opened =
      daemon::open_wrist_plugin(udp_spec("wrist", bridge_config(bridge.port(), kCalm)), prof);
  daemon::WristSample w;
  (void)opened.link->read_pose(w);
  std::size_t allocations = 0;
  int ok = 0;
  {
    const ThreadAllocationScope scope;
    for (int i = 0; i < 300; ++i) {
      if (opened.link->read_pose(w) == DeviceStatus::kOk) ++ok;
      (void)opened.link->write_force({0.01 * (i % 10), 0.0, 0.0});
      std::this_thread::sleep_for(1ms);
    }
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(ok, 100) << "packets did flow";
  const ThreadAllocationScope probe;
  auto q = std::make_unique<int>(1);
  EXPECT_GE(probe.count(), 1u);
}

}  // namespace
}  // namespace hapticd::test::udp_test
