// hapticd on config/hapticd-sim-2hands.ini (issue 17): two simulated gloves (the left one a left
// glove) on two ptys, each hand's simulated CyberForce and CyberGrasp behind its own `sim`
// plug-in, the demo scene, each wrist scripted onto its half of the sculpture. Checked over DDS
// (loopback, this test's own domain): each hand's side-keyed topics (rt/hapticd/<side>/joint_states
// with lh_/rh_ names, hapticd/<side>/contacts and force_command); both hands touch the sculpture
// in the same stretch of time with forces on both; one glove unplugged zeroes the forces as
// force.fault_zeroes says (both: both hands'; own: that hand's, the other's go on). Bounded,
// scaled waits everywhere.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "daemon_process.hpp"
#include "force_samples.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "test_domain.hpp"
#include "time_scale.hpp"

namespace hapticd::test {
namespace {

using namespace std::chrono_literals;
namespace dds = daemon::dds;

const std::uint32_t kDomain = dds::test::test_domain_id();
const std::string kBuildScene = HAPTICD_BIN_DIR "/../config/scenes/demo.ini";
constexpr std::array<const char*, 2> kSides{"right", "left"};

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
        joints_topic(dds::make_topic<dds::RosJointStateMsg>(p, joints_name)),
        contacts_topic(dds::make_topic<dds::ContactsMsg>(p, contacts_name)),
        force_topic(dds::make_topic<dds::ForceCommandMsg>(p, force_name)),
        joints(p, joints_topic, dds::qos_for_topic(joints_name)),
        contacts(p, contacts_topic, dds::qos_for_topic(contacts_name)),
        forces(p, force_topic, dds::qos_for_topic(force_name)) {}
  void take() {
    joints.take([&](const dds::RosJointStateMsg& m, const dds_sample_info_t&) {
      if (joint_names.empty()) {
        for (std::uint32_t i = 0; i < m.name._length; ++i)
          joint_names.emplace_back(m.name._buffer[i]);
      }
      ++joint_samples;
    });
    contacts.take([&](const dds::ContactsMsg& m, const dds_sample_info_t&) {
      if (touching(m)) last_touch_ns = m.tick_time_ns;
      ++contact_samples;
    });
    forces.take([&](const dds::ForceCommandMsg& m, const dds_sample_info_t&) {
      force_log.push_back(m);
      if (any_force(m)) last_force_ns = m.tick_time_ns;
    });
  }
  void clear() {
    force_log.clear();
    last_touch_ns = last_force_ns = 0;
  }
  std::string joints_name, contacts_name, force_name;
  dds::Topic joints_topic, contacts_topic, force_topic;
  dds::Reader<dds::RosJointStateMsg> joints;
  dds::Reader<dds::ContactsMsg> contacts;
  dds::Reader<dds::ForceCommandMsg> forces;
  std::vector<std::string> joint_names;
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

  void start_daemon(const std::string& fault_zeroes) {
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

  TempDir dir_;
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
  start_daemon("both");
  ASSERT_TRUE(collect(60s, [&] { return both_touch_with_forces(); })) << read_file(err_path());
  gloves_[1]->unplug();
  for (auto& h : hands_)
    h->clear();
  // The left hand goes stale (stale_timeout_ms 100), its force controller latches the fault and
  // ramps to zero (20 ms); with fault_zeroes = both the right hand's forces go to zero with it.
  ASSERT_TRUE(collect(5s, [&] {
    return !hands_[0]->force_log.empty() && !hands_[1]->force_log.empty() &&
           all_zero(hands_[0]->force_log.back()) && all_zero(hands_[1]->force_log.back());
  })) << read_file(err_path());
  // And they stay zero while the glove is away.
  for (auto& h : hands_)
    h->clear();
  (void)collect(2s, [] { return false; });
  for (std::size_t i = 0; i < hands_.size(); ++i) {
    ASSERT_FALSE(hands_[i]->force_log.empty()) << kSides[i];
    for (const auto& f : hands_[i]->force_log)
      ASSERT_TRUE(all_zero(f)) << kSides[i] << " hand force while the left glove is unplugged";
  }
  // The fault episode is the left hand's (its force stage latched it), and the log says so.
  EXPECT_TRUE(eventually(
      [&] {
        return read_file(err_path()).find(" (left hand) stale_input: last good glove") !=
               std::string::npos;
      },
      5s))
      << read_file(err_path());
  stop_daemon();
}

TEST_F(TwoHands, OneGloveUnpluggedZeroesOnlyItsHandsForcesWithFaultZeroesOwn) {
  start_daemon("own");
  ASSERT_TRUE(collect(60s, [&] { return both_touch_with_forces(); })) << read_file(err_path());
  gloves_[1]->unplug();
  for (auto& h : hands_)
    h->clear();
  ASSERT_TRUE(collect(5s, [&] {
    return !hands_[1]->force_log.empty() && all_zero(hands_[1]->force_log.back());
  })) << read_file(err_path());
  // The right hand goes on feeling the sculpture (within one loop of its script) while the left
  // hand's forces stay zero.
  for (auto& h : hands_)
    h->clear();
  // Until the left hand's commands came in too: the right hand's force can arrive before them.
  EXPECT_TRUE(
      collect(30s, [&] { return hands_[0]->last_force_ns != 0 && !hands_[1]->force_log.empty(); }))
      << "no right-hand force after the left glove was unplugged\n"
      << read_file(err_path());
  ASSERT_FALSE(hands_[1]->force_log.empty());
  for (const auto& f : hands_[1]->force_log)
    ASSERT_TRUE(all_zero(f)) << "left hand force while its glove is unplugged";
  stop_daemon();
}

}  // namespace
}  // namespace hapticd::test
