// hapticd on config/hapticd-sim-2hands.ini (issue 17): two simulated gloves (the left one a left
// glove) on two ptys, each hand's simulated CyberForce and CyberGrasp behind its own `sim`
// plug-in, the demo scene, each wrist scripted onto its half of the sculpture. Checked over DDS
// (loopback, this test's own domain): each hand's side-keyed topics (rt/hapticd/<side>/joint_states
// with lh_/rh_ names, hapticd/<side>/contacts and force_command); both hands touch the sculpture
// in the same stretch of time with forces on both; one glove unplugged zeroes the forces as
// force.fault_zeroes says (both: both hands'; own: that hand's, the other's go on); commands that
// name their hand (CommandRequest.hand): a sim_fault into one hand's devices, a missing or unknown
// hand refused by name. Bounded, scaled waits everywhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "daemon_process.hpp"
#include "eventually_in_file.hpp"
#include "force_samples.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "hapticd/force_control/controller.hpp"
#include "hapticd/force_control/settings.hpp"
#include "test_domain.hpp"
#include "time_scale.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = daemon::dds;

const std::uint32_t kDomain = dds::test::test_domain_id();
const std::string kBuildScene = HAPTICD_BIN_DIR "/../config/scenes/demo.ini";
constexpr std::array<const char*, 2> kSides{"right", "left"};

/// What a product bound gets on top in these checks (a loaded machine's, or a sanitizer build's,
/// late tick or late read), ns: 100 ms, scaled.
std::uint64_t late_margin_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(scaled(100ms)).count());
}

bool touching(const dds::ContactsMsg& c) {
  for (const auto& f : c.fingers) {
    if (f.in_contact) return true;
  }
  return false;
}

/// One hand's readers and what they took since the last clear().
struct HandReaders {
  HandReaders(const dds::Participant& p, const std::string& side)
      : joints_name(dds::side_topic(dds::kRosJointStatesTopic, side)),
        contacts_name(dds::side_topic(dds::kContactsTopic, side)),
        force_name(dds::side_topic(dds::kForceCommandTopic, side)),
        state_name(dds::side_topic(dds::kHandStateTopic, side)),
        joints_topic(dds::make_topic<dds::RosJointStateMsg>(p, joints_name)),
        contacts_topic(dds::make_topic<dds::ContactsMsg>(p, contacts_name)),
        force_topic(dds::make_topic<dds::ForceCommandMsg>(p, force_name)),
        state_topic(dds::make_topic<dds::HandStateMsg>(p, state_name)),
        joints(p, joints_topic, dds::qos_for_topic(joints_name)),
        contacts(p, contacts_topic, dds::qos_for_topic(contacts_name)),
        forces(p, force_topic, dds::qos_for_topic(force_name)),
        states(p, state_topic, dds::qos_for_topic(state_name)) {}
  void take() {
    joints.take([&](const dds::RosJointStateMsg& m, const dds_sample_info_t&) {
      if (joint_names.empty()) {
        for (std::uint32_t i = 0; i < m.name._length; ++i)
          joint_names.emplace_back(m.name._buffer[i]);
      }
      if (joint_low.size() != m.position._length) {
        joint_low.assign(m.position._length, 1e9);
        joint_high.assign(m.position._length, -1e9);
      }
      for (std::uint32_t i = 0; i < m.position._length; ++i) {
        joint_low[i] = std::min(joint_low[i], m.position._buffer[i]);
        joint_high[i] = std::max(joint_high[i], m.position._buffer[i]);
      }
      ++joint_samples;
    });
    contacts.take([&](const dds::ContactsMsg& m, const dds_sample_info_t&) {
      if (touching(m)) last_touch_ns = m.tick_time_ns;
      ++contact_samples;
    });
    states.take([&](const dds::HandStateMsg& m, const dds_sample_info_t&) {
      if (m.tick_time_ns >= states_from_ns && m.tick_time_ns < states_before_ns) {
        ++(m.stale ? stale_states : fresh_states);
      }
    });
    forces.take([&](const dds::ForceCommandMsg& m, const dds_sample_info_t&) {
      force_log.push_back(m);
      if (any_force(m)) last_force_ns = m.tick_time_ns;
    });
  }
  /// The largest range a joint angle took since the last clear() (rad; 0 without samples).
  [[nodiscard]] double joint_spread() const {
    double s = 0.0;
    for (std::size_t i = 0; i < joint_low.size(); ++i)
      s = std::max(s, joint_high[i] - joint_low[i]);
    return s;
  }
  void clear() {
    force_log.clear();
    joint_low.clear();
    joint_high.clear();
    joint_samples = 0;
    stale_states = fresh_states = 0;
    last_touch_ns = last_force_ns = 0;
  }
  std::string joints_name, contacts_name, force_name, state_name;
  dds::Topic joints_topic, contacts_topic, force_topic, state_topic;
  dds::Reader<dds::RosJointStateMsg> joints;
  dds::Reader<dds::ContactsMsg> contacts;
  dds::Reader<dds::ForceCommandMsg> forces;
  dds::Reader<dds::HandStateMsg> states;
  /// hand_state samples, stale or not, ticked in [states_from_ns, states_before_ns), since the
  /// last clear().
  std::size_t stale_states = 0, fresh_states = 0;
  std::uint64_t states_from_ns = 0, states_before_ns = ~std::uint64_t{0};
  std::vector<std::string> joint_names;
  std::vector<double> joint_low, joint_high;  ///< each joint's range since clear()
  std::size_t joint_samples = 0, contact_samples = 0;
  std::vector<dds::ForceCommandMsg> force_log;
  std::uint64_t last_touch_ns = 0, last_force_ns = 0;  ///< tick times (0: none yet)
};

class TwoHands : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kBuildScene)) GTEST_SKIP() << "no demo scene (target demo-scene)";
    for (std::size_t i = 0; i < gloves_.size(); ++i) {
      sim::GloveSimConfig gc;
      gc.realtime_priority = 60;
      gc.sensor_count = 22;
      gc.seed = 21 + i;
      gc.right_hand = i == 0;
      gloves_[i] =
          std::make_unique<sim::SimGloveServer>(gc, std::make_shared<sim::RandomMotion>(gc.seed));
      links_[i] = (dir_.path() / (std::string("glove-") + kSides[i])).string();
      gloves_[i]->serve_pty(links_[i]);
      cals_[i] = (dir_.path() / (std::string("calibration-") + kSides[i] + ".ini")).string();
      calib::save_calibration(
          cals_[i], sim::truth_calibration(sim::GloveSensorModel::random_glove(gc.seed, 22, 8), 1.0,
                                           gc.right_hand));
    }
    dds::ParticipantConfig pc;
    pc.domain_id = kDomain;
    pc.config = HAPTICD_CONFIG_DIR "/dds/cyclonedds-loopback.xml";
    participant_ = std::make_unique<dds::Participant>(pc);
    for (std::size_t i = 0; i < hands_.size(); ++i)
      hands_[i].emplace(*participant_, kSides[i]);
  }

  void start_daemon(const std::string& fault_zeroes, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args{"--config", HAPTICD_CONFIG_DIR "/hapticd-sim-2hands.ini"};
    for (std::size_t i = 0; i < gloves_.size(); ++i) {
      const std::string hand = std::string("hand.") + kSides[i] + ".glove.";
      args.insert(args.end(), {"--set", hand + "device=" + links_[i], "--set",
                               hand + "calibration_file=" + cals_[i]});
    }
    args.insert(
        args.end(),
        {"--set", "touch.scene=" + kBuildScene, "--set", "dds.domain_id=" + std::to_string(kDomain),
         "--set", "force.enable_on_start=true", "--set", "force.fault_zeroes=" + fault_zeroes,
         "--set", "touch.mesh_import_timeout_s=60"});
    args.insert(args.end(), extra.begin(), extra.end());
    daemon_ = std::make_unique<ChildProcess>(HAPTICD_BIN_DIR "/hapticd", args,
                                             std::vector<std::string>{}, err_path());
  }

  std::string err_path() const { return (dir_.path() / "hapticd.err").string(); }

  /// Takes every hand's samples for up to `d` (scaled), until `until()` holds; its last value.
  template <typename Until>
  bool collect(std::chrono::milliseconds d, Until until) {
    const auto end = std::chrono::steady_clock::now() + scaled(d);
    while (std::chrono::steady_clock::now() < end) {
      (void)hands_[0]->forces.wait(5ms);
      for (auto& h : hands_)
        h->take();
      if (until()) return true;
    }
    return until();
  }

  /// Unplugs hand `i`'s glove; the tick time from which that hand's forces must be zero: its
  /// force stage sees the last record go stale `stale_input_s` (50 ms, config/force_control.ini)
  /// after the record and ramps to zero within force::kFaultToZero_ns (10 ms) more
  /// (docs/FORCE_CONTROL.md, the fault table). The last record is stamped when the daemon reads
  /// it, which a loaded machine can do a little after the unplug: a scaled margin on top. Before
  /// that time the hand may still push (it was touching, or its wrist, still scripted, brings it
  /// into contact), so a zero command then proves nothing: every check starts from this time.
  std::uint64_t unplug_glove(std::size_t i) {
    const std::uint64_t unplug_ns = drivers::monotonic_ns();
    gloves_[i]->unplug();
    // The daemon's force settings (force.settings_file of hapticd-sim-2hands.ini).
    const double stale_s =
        force::load_settings(HAPTICD_CONFIG_DIR "/force_control.ini").stale_input_s;
    return unplug_ns + static_cast<std::uint64_t>(stale_s * 1e9) + force::kFaultToZero_ns +
           late_margin_ns();
  }

  /// Starts the daemon with force.fault_zeroes = `fault_zeroes`, waits until both hands touch
  /// the sculpture with forces, clears the logs and unplugs the left glove: the tick time from
  /// which the left hand's forces must be zero (unplug_glove), in `zero_from_ns`. A fatal
  /// failure when the hands never touched (ASSERT_NO_FATAL_FAILURE around it).
  void touching_then_left_unplugged(const std::string& fault_zeroes, std::uint64_t& zero_from_ns) {
    start_daemon(fault_zeroes);
    ASSERT_TRUE(collect(60s, [&] { return both_touch_with_forces(); })) << read_file(err_path());
    for (auto& h : hands_)
      h->clear();
    zero_from_ns = unplug_glove(1);
  }

  /// Every force command of hand `i` in its log ticked from `from_ns` on is all zero (a test
  /// failure naming the first that is not, `what` and the daemon's log); how many there were.
  std::size_t expect_zero_from(std::size_t i, std::uint64_t from_ns, std::string_view what) {
    std::size_t n = 0;
    for (const auto& f : hands_[i]->force_log) {
      if (f.tick_time_ns < from_ns) continue;
      ++n;
      if (!all_zero(f)) {
        ADD_FAILURE() << kSides[i] << " hand force " << what << ": tick "
                      << (f.tick_time_ns - from_ns) / 1'000'000 << " ms past the bound, ramp "
                      << f.ramp << ", wrist " << norm3(f) << " N, largest tension "
                      << max_tension(f) << " N\n"
                      << read_file(err_path());
        return n;
      }
    }
    return n;
  }

  /// Both hands touching with forces on within the same half second of tick time.
  bool both_touch_with_forces() const {
    const auto& r = *hands_[0];
    const auto& l = *hands_[1];
    if (r.last_touch_ns == 0 || l.last_touch_ns == 0 || r.last_force_ns == 0 ||
        l.last_force_ns == 0)
      return false;
    const auto near = [](std::uint64_t a, std::uint64_t b) {
      return (a > b ? a - b : b - a) < 500'000'000;
    };
    return near(r.last_touch_ns, l.last_touch_ns) && near(r.last_force_ns, l.last_force_ns) &&
           near(r.last_touch_ns, r.last_force_ns);
  }

  void stop_daemon() {
    daemon_->signal(SIGTERM);
    EXPECT_EQ(daemon_->wait_exit(scaled(5s)).value_or(-1), 0) << read_file(err_path());
    EXPECT_NE(read_file(err_path()).find("stopped cleanly"), std::string::npos);
  }

  /// A command to the daemon naming `hand`; fails the test when no reply comes.
  dds::CommandReply command(std::string_view name, std::string_view argument, std::string_view hand,
                            std::chrono::milliseconds timeout = 20s) {
    if (!client_) client_ = std::make_unique<dds::CommandClient>(*participant_);
    const auto r = client_->call(name, argument, hand, scaled(timeout));
    EXPECT_TRUE(r) << name << ": no reply\n" << read_file(err_path());
    return r.value_or(dds::CommandReply{});
  }

  TempDir dir_;
  std::unique_ptr<dds::CommandClient> client_;
  std::array<std::unique_ptr<sim::SimGloveServer>, 2> gloves_;
  std::array<std::string, 2> links_, cals_;
  std::unique_ptr<dds::Participant> participant_;
  std::array<std::optional<HandReaders>, 2> hands_;
  std::unique_ptr<ChildProcess> daemon_;
};

TEST_F(TwoHands, EachHandsTopicsAndBothTouchTheSculptureWithForces) {
  start_daemon("both");
  // Each hand's JointState, its names prefixed by its side (hand::ros_name).
  ASSERT_TRUE(collect(20s, [&] {
    return !hands_[0]->joint_names.empty() && !hands_[1]->joint_names.empty();
  })) << read_file(err_path());
  for (std::size_t i = 0; i < hands_.size(); ++i) {
    const auto& names = hands_[i]->joint_names;
    EXPECT_EQ(names.size(), 23u) << kSides[i];
    const std::string prefix = i == 0 ? "rh_" : "lh_";
    for (const auto& n : names)
      EXPECT_EQ(n.rfind(prefix, 0), 0u) << kSides[i] << ": " << n;
  }
  // Both wrists' scripts bring the hands onto the sculpture at once (about 6 s into their
  // 20 s loop): contacts and forces on both in the same half second.
  EXPECT_TRUE(collect(60s, [&] { return both_touch_with_forces(); }))
      << "right touch " << hands_[0]->last_touch_ns << " force " << hands_[0]->last_force_ns
      << ", left touch " << hands_[1]->last_touch_ns << " force " << hands_[1]->last_force_ns
      << "\n"
      << read_file(err_path());
  stop_daemon();
  EXPECT_EQ(read_file(err_path()).find("<3>"), std::string::npos) << read_file(err_path());
}

TEST_F(TwoHands, OneGloveUnpluggedZeroesBothHandsForcesWithFaultZeroesBoth) {
  // The left hand's force stage latches the stale glove and ramps to zero; with fault_zeroes =
  // both the right hand's forces go to zero with it (the servo holds it off in the same tick,
  // its stop ramp as short as the fault's). From the bound on, and while the glove is away (2 s
  // more), neither hand pushes.
  std::uint64_t zero_from_ns = 0;
  ASSERT_NO_FATAL_FAILURE(touching_then_left_unplugged("both", zero_from_ns));
  (void)collect(3s, [&] { return drivers::monotonic_ns() > zero_from_ns + 2'000'000'000ULL; });
  for (std::size_t i = 0; i < hands_.size(); ++i) {
    EXPECT_GT(expect_zero_from(i, zero_from_ns, "while the left glove is unplugged"), 50u)
        << kSides[i] << ": too few force commands taken after the bound (best effort, keep last 1)";
  }
  // The fault episode is the left hand's (its force stage latched it), and the log says so: the
  // glove's, stale_input. On a loaded machine the left hand can be latched already when its glove
  // goes, by an overrun streak: its glove gone, that fault stays latched (no new episode starts),
  // and that episode, the left hand's last, is the one the log names.
  const auto left_glove_fault = [&] {
    return read_file(err_path()).find(" (left hand) stale_input: last good glove") !=
           std::string::npos;
  };
  const auto left_still_latched_by_overruns = [&] {
    const std::string log = read_file(err_path());
    const auto last = log.rfind(" (left hand) ");
    return last != std::string::npos && log.compare(last, 27, " (left hand) overrun_streak") == 0;
  };
  EXPECT_TRUE(eventually(left_glove_fault, 5s) || left_still_latched_by_overruns())
      << read_file(err_path());
  stop_daemon();
}

TEST_F(TwoHands, OneGloveUnpluggedZeroesOnlyItsHandsForcesWithFaultZeroesOwn) {
  std::uint64_t zero_from_ns = 0;
  ASSERT_NO_FATAL_FAILURE(touching_then_left_unplugged("own", zero_from_ns));
  // The right hand goes on feeling the sculpture (within one loop of its script, after the
  // left hand's bound) while the left hand's forces stay zero; until the left hand's commands
  // past the bound came in too (the right hand's can arrive before them).
  const auto left_past_bound = [&] {
    const auto& l = hands_[1]->force_log;
    return !l.empty() && l.back().tick_time_ns > zero_from_ns;
  };
  EXPECT_TRUE(
      collect(30s, [&] { return hands_[0]->last_force_ns > zero_from_ns && left_past_bound(); }))
      << "no right-hand force after the left glove was unplugged\n"
      << read_file(err_path());
  EXPECT_GT(expect_zero_from(1, zero_from_ns, "while its glove is unplugged"), 0u);
  stop_daemon();
}

// sim_fault names its hand: the fault goes into that hand's devices (its simulated CyberForce:
// the left hand's wrist_device_error, none of the right's), and with fault_zeroes = own only that
// hand's forces go to zero; the right hand's force stage stays on meanwhile (with fault_zeroes =
// both it is held off, ramp 0, for the whole fault). A loaded machine faults either hand now and
// then by an overrun streak (each re-arms and ramps in again), so the right hand need not be at
// full ramp, only on (ramp > 0) in some sample within the fault, and never held by the left.
TEST_F(TwoHands, ASimFaultIntoOneHandZeroesOnlyThatHandWithFaultZeroesOwn) {
  start_daemon("own");
  ASSERT_TRUE(collect(60s, [&] { return both_touch_with_forces(); })) << read_file(err_path());
  const auto ms = dds::kMaxSimFaultMs;
  const std::uint64_t sent_ns = drivers::monotonic_ns();
  const std::uint64_t fault_end_ns = sent_ns + std::uint64_t{ms} * 1'000'000;
  const auto r = command(dds::kCmdSimFault, "wrist " + std::to_string(ms), "left");
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.message,
            "simulated wrist device fault for " + std::to_string(ms) + " ms (left hand)");
  // The simulated CyberForce is in error from the reply on; the left hand's force stage sees it
  // at its next tick and is at zero within force::kFaultToZero_ns (a scaled margin for a late
  // tick on top). Before that a zero command proves nothing (a hand off the sculpture sends
  // exactly zero): the left hand's checks start from then.
  const std::uint64_t zero_from_ns =
      drivers::monotonic_ns() + force::kFaultToZero_ns + late_margin_ns();
  for (auto& h : hands_) {
    h->clear();
    h->states_from_ns = zero_from_ns;  // not a sample ticked before the fault, still in flight
    h->states_before_ns = fault_end_ns - 500'000'000;
  }
  const auto on = [&](const dds::ForceCommandMsg& f) {
    return f.enabled && f.ramp > 0.0 && f.tick_time_ns < fault_end_ns;
  };
  const auto watched_from = std::chrono::steady_clock::now();
  (void)collect(8s, [&] {
    const auto& right = hands_[0]->force_log;
    return std::chrono::steady_clock::now() - watched_from > 1500ms &&
           std::any_of(right.begin(), right.end(), on);
  });
  const auto& right = hands_[0]->force_log;
  EXPECT_TRUE(std::any_of(right.begin(), right.end(), on))
      << "the right hand's forces were off during the whole left hand's fault (" << right.size()
      << " samples)\n"
      << read_file(err_path());
  std::size_t left_in_fault = 0;
  for (const auto& f : hands_[1]->force_log) {
    if (f.tick_time_ns < zero_from_ns) continue;
    if (f.tick_time_ns + 500'000'000 >= fault_end_ns) continue;  // near the fault's end
    ++left_in_fault;
    ASSERT_TRUE(all_zero(f)) << "left hand force during its wrist device's fault";
  }
  EXPECT_GT(left_in_fault, 0u);
  const std::string log = read_file(err_path());
  EXPECT_NE(log.find("sim_fault: simulated wrist device fault for " + std::to_string(ms) +
                     " ms (left hand)"),
            std::string::npos)
      << log;
  // The fault is in the left hand's device: its hand state is stale (a device in error) in every
  // sample within the fault, the right hand's in few if any (a starved glove on a loaded machine).
  EXPECT_GT(hands_[1]->stale_states, 0u);
  EXPECT_EQ(hands_[1]->fresh_states, 0u) << "left hand state not stale during its device's fault";
  EXPECT_GT(hands_[0]->fresh_states, hands_[0]->stale_states) << "right hand state stale";
  // Its force stage latched it, unless an overrun streak had it in a fault already (load).
  EXPECT_EQ(log.find("(right hand) wrist_device_error"), std::string::npos) << log;
  EXPECT_EQ(log.find("hand 0 forces 1 by hand 1's fault"), std::string::npos) << log;
  // hapticd/fault names the hand of each episode (FaultEvent.hand; the topic is transient-local:
  // a reader that joins now gets the episodes so far).
  const auto fault_topic = dds::make_topic<dds::FaultEventMsg>(*participant_, dds::kFaultTopic);
  dds::Reader<dds::FaultEventMsg> faults(*participant_, fault_topic,
                                         dds::qos_for_topic(dds::kFaultTopic));
  std::vector<std::pair<std::string, std::string>> episodes;  // reason, hand
  const bool latched_left = log.find("(left hand) wrist_device_error") != std::string::npos;
  EXPECT_TRUE(eventually(
      [&] {
        faults.take([&](const dds::FaultEventMsg& m, const dds_sample_info_t&) {
          episodes.emplace_back(m.reason != nullptr ? m.reason : "",
                                m.hand != nullptr ? m.hand : "");
        });
        // Every episode the log shows (at least the left hand's wrist_device_error when it
        // latched one) is on the topic, with its hand.
        return !episodes.empty() &&
               (!latched_left || std::find(episodes.begin(), episodes.end(),
                                           std::pair<std::string, std::string>{
                                               "wrist_device_error", "left"}) != episodes.end());
      },
      10s))
      << episodes.size() << " episodes";
  for (const auto& [reason, hand] : episodes) {
    EXPECT_TRUE(hand == "left" || hand == "right") << reason << ": hand '" << hand << "'";
    EXPECT_FALSE(reason == "wrist_device_error" && hand == "right");
  }
  stop_daemon();
}

// set_calibration names its hand: a calibration for the left hand (every gain a billionth of a
// radian per count: a flat hand whatever the glove does) is checked against the left glove, written
// as USER-left.ini and put in force for the left hand alone: the left hand's joint angles stop
// following its glove, the right hand's go on moving. The same text for the right hand is refused
// (a left hand's calibration), and without a hand by name.
TEST_F(TwoHands, ACalibrationSetForTheLeftHandChangesItsJointAnglesAndNotTheRights) {
  const auto cal_dir = dir_.path() / "calibrations";
  start_daemon("own", {"--set", "hand.left.glove.calibration_dir=" + cal_dir.string(), "--set",
                       "hand.right.glove.calibration_dir=" + cal_dir.string()});
  ASSERT_TRUE(collect(20s, [&] {
    return hands_[0]->joint_samples > 50 && hands_[1]->joint_samples > 50;
  })) << read_file(err_path());
  // Both gloves move (sim::RandomMotion): both hands' joint angles range.
  for (auto& h : hands_)
    h->clear();
  (void)collect(1500ms, [] { return false; });
  for (std::size_t i = 0; i < hands_.size(); ++i)
    ASSERT_GT(hands_[i]->joint_spread(), 0.02) << kSides[i] << " hand before";

  calib::Calibration flat = calib::load_calibration(cals_[1]);
  ASSERT_EQ(flat.meta.hand, "left");
  flat.meta.user = "flat";
  for (auto& g : flat.gain_rad_per_count)
    g = 1e-9;
  const std::string text = calib::format_calibration(flat);
  auto r = command(dds::kCmdSetCalibration, text, "right");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("calibration in force stays"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("left"), std::string::npos) << r.message;
  r = command(dds::kCmdSetCalibration, text, "");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.message.rfind("set_calibration: hand none: this daemon has two hands", 0), 0u)
      << r.message;
  EXPECT_FALSE(std::filesystem::exists(cal_dir / "flat-left.ini"));
  r = command(dds::kCmdSetCalibration, text, "left");
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.message, "calibration in force (left hand): " + (cal_dir / "flat-left.ini").string());
  EXPECT_TRUE(std::filesystem::exists(cal_dir / "flat-left.ini"));

  // In force within a tick or two; then the left hand is still, the right one moves on.
  (void)collect(300ms, [] { return false; });
  for (auto& h : hands_)
    h->clear();
  (void)collect(1500ms, [] { return false; });
  ASSERT_GT(hands_[1]->joint_samples, 10u);
  EXPECT_LT(hands_[1]->joint_spread(), 1e-5) << "left hand after its flat calibration";
  EXPECT_GT(hands_[0]->joint_spread(), 0.02) << "right hand after the left hand's calibration";
  stop_daemon();
}

// With two hands a command that acts on one hand must name it: none, or an unknown one, is
// refused by name and nothing is faulted.
TEST_F(TwoHands, ACommandWithoutItsHandOrWithAnUnknownOneIsRefusedByName) {
  start_daemon("both");
  ASSERT_TRUE(collect(20s, [&] {
    return !hands_[0]->joint_names.empty() && !hands_[1]->joint_names.empty();
  })) << read_file(err_path());
  auto r = command(dds::kCmdSimFault, "wrist 100", "");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code, dds::CommandCode::kFailed);
  EXPECT_EQ(r.message,
            "sim_fault: hand none: this daemon has two hands, name the one it acts on (left or "
            "right; hapticd-ctl --hand)");
  r = command(dds::kCmdSimFault, "wrist 100", "both");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code, dds::CommandCode::kBadArgument);
  EXPECT_NE(r.message.find("sim_fault: hand 'both': expected 'left' or 'right'"), std::string::npos)
      << r.message;
  r = command(dds::kCmdSetCalibrationFile, cals_[1], "");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.message.rfind("set_calibration_file: hand none: this daemon has two hands", 0), 0u)
      << r.message;
  const std::string tour = HAPTICD_CONFIG_DIR "/paths/demo-tour.csv";
  r = command(dds::kCmdGuide, tour, "");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.message.rfind("guide: hand none: this daemon has two hands", 0), 0u) << r.message;
  // A command that acts on the daemon takes no hand.
  r = command(dds::kCmdStatus, "", "right");
  EXPECT_EQ(r.code, dds::CommandCode::kBadArgument) << r.message;
  EXPECT_EQ(read_file(err_path()).find("sim_fault: simulated"), std::string::npos);
  EXPECT_EQ(read_file(err_path()).find("guidance 1"), std::string::npos);
  // Named, guide goes to that hand's force controller (the servo's hand 1 is the left).
  r = command(dds::kCmdGuide, tour, "left");
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_NE(r.message.find("guidance on along demo-tour (left hand)"), std::string::npos)
      << r.message;
  EXPECT_TRUE(eventually_in_file(err_path(), "guidance 1 (1 = on) for hand 1", 5s))
      << read_file(err_path());
  EXPECT_EQ(read_file(err_path()).find("(1 = on) for hand 0"), std::string::npos);
  r = command(dds::kCmdGuide, "off", "left");
  EXPECT_TRUE(r.ok) << r.message;
  r = command(dds::kCmdGuide, "off", "right");
  EXPECT_EQ(r.message, "guidance is already off (right hand)");
  stop_daemon();
}

// The scene commands act on the one scene both hands share: each hand's touch world is rebuilt
// over one new TouchScene and swapped in, and both hands go on touching it.
TEST_F(TwoHands, SceneCommandsActOnTheSceneBothHandsShare) {
  start_daemon("both");
  ASSERT_TRUE(collect(20s, [&] {
    return hands_[0]->contact_samples > 20 && hands_[1]->contact_samples > 20;
  })) << read_file(err_path());
  const auto both_flow = [&] {
    for (auto& h : hands_)
      h->contact_samples = 0;
    return collect(
        10s, [&] { return hands_[0]->contact_samples > 20 && hands_[1]->contact_samples > 20; });
  };
  auto r = command(dds::kCmdSetDetail, "1", "");
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_NE(r.message.find("level of detail 1"), std::string::npos) << r.message;
  EXPECT_TRUE(both_flow());
  r = command(dds::kCmdSetScale, "1.5", "");
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_TRUE(both_flow());
  const auto count = [&](const std::string& what) {
    const std::string log = read_file(err_path());
    std::size_t n = 0;
    for (auto at = log.find(what); at != std::string::npos; at = log.find(what, at + 1))
      ++n;
    return n;
  };
  EXPECT_EQ(count("new view of the scene in force"), 4u) << read_file(err_path());
  r = command(dds::kCmdLoadScene, kBuildScene, "", 120s);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_TRUE(both_flow());
  EXPECT_EQ(count("new scene in force"), 2u) << read_file(err_path());
  r = command(dds::kCmdSetDetail, "1", "left");
  EXPECT_EQ(r.code, dds::CommandCode::kBadArgument) << r.message;
  stop_daemon();
}

}  // namespace
}  // namespace hapticd::test
