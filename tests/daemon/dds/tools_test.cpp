// hapticd-echo and hapticd-ctl as separate processes against an in-process publisher and
// command server: the samples and replies cross the loopback network.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include "command_server_thread.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/publisher.hpp"
#include "run_tool.hpp"
#include "test_domain.hpp"

namespace hapticd::daemon::dds {
namespace {

using namespace std::chrono_literals;

std::vector<std::string> dds_args() {
  return {"--domain", std::to_string(test::test_domain_id()), "--dds-config",
          test::loopback_config()};
}

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);)
    out.push_back(l);
  return out;
}

class EchoTest : public ::testing::Test {
 protected:
  EchoTest() : participant_({test::test_domain_id(), test::loopback_config(), "echo-test"}) {}
  static PublisherConfig make_config() {
    PublisherConfig c;
    for (std::size_t i = 0; i < kJoints; ++i)
      c.joint_names[i] = "j" + std::to_string(i);
    return c;
  }
  ~EchoTest() override {
    stop_ = true;
    if (feeder_.joinable()) feeder_.join();
  }
  // Publishes hand state, force and diagnostics at about 1 kHz; every 10th hand-state seq is
  // skipped, as if the ring had dropped it.
  void feed() {
    publisher_.start();
    feeder_ = std::thread([this] {
      std::uint64_t seq = 0;
      while (!stop_) {
        ++seq;
        HandStateSample h{};
        h.seq = seq;
        h.tick_time_ns = monotonic_now_ns();
        h.joint_angles_rad[3] = 0.125;
        h.wrist_position_m = {0.25, 0.5, 0.75};
        if (seq % 10 != 0) publisher_.try_publish(h);
        ForceCommandSample f{};
        f.seq = seq;
        f.wrist_force_n = {1.0, 2.0, 3.0};
        publisher_.try_publish(f);
        std::this_thread::sleep_for(1ms);
      }
    });
  }
  PublisherConfig config_ = make_config();
  Participant participant_;
  Publisher publisher_{participant_, config_};
  std::atomic<bool> stop_{false};
  std::thread feeder_;
};

TEST_F(EchoTest, JsonSamplesOfHandState) {
  feed();
  const auto r = test::run_tool(
      "hapticd-echo", with({"hand_state", "--json", "--count", "3", "-t", "15"}, dds_args()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto ls = lines(r.out);
  ASSERT_EQ(ls.size(), 3U) << r.out;
  std::uint64_t last = 0;
  for (const auto& l : ls) {
    const auto j = nlohmann::json::parse(l, nullptr, /*allow_exceptions=*/false);
    ASSERT_TRUE(j.is_object()) << l;
    ASSERT_TRUE(j["joint_names"].is_array()) << l;
    ASSERT_GE(j["joint_names"].size(), 2U) << l;
    EXPECT_EQ(j["joint_names"][0], "j0");
    EXPECT_EQ(j["joint_names"][1], "j1");
    const auto& p = j["wrist_pose"]["position_m"];
    EXPECT_EQ(p["x"], 0.25) << l;
    EXPECT_EQ(p["y"], 0.5) << l;
    EXPECT_EQ(p["z"], 0.75) << l;
    ASSERT_TRUE(j["seq"].is_number_unsigned()) << l;
    const auto seq = j["seq"].get<std::uint64_t>();
    EXPECT_GT(seq, last);
    EXPECT_NE(seq % 10, 0U);
    last = seq;
  }
}

// A two-hand daemon's per-hand topics: --side left reads hapticd/left/..., as does the keyed
// name; a shared topic with --side, or a keyed name with the other side, is a usage error.
class EchoSideTest : public EchoTest {
 protected:
  static PublisherConfig left_config() {
    PublisherConfig c = make_config();
    c.side = "left";
    c.shared_topics = false;
    return c;
  }
  ~EchoSideTest() override {  // the feeder writes to left_: stopped before left_ goes
    stop_ = true;
    if (feeder_.joinable()) feeder_.join();
  }
  PublisherConfig left_config_ = left_config();
  Publisher left_{participant_, left_config_};
};

TEST_F(EchoSideTest, SideReadsThatHandsTopics) {
  left_.start();
  feeder_ = std::thread([this] {
    for (std::uint64_t seq = 1; !stop_; ++seq) {
      HandStateSample h{};
      h.seq = seq;
      h.tick_time_ns = monotonic_now_ns();
      h.joint_angles_rad[0] = 0.5;
      left_.try_publish(h);
      std::this_thread::sleep_for(1ms);
    }
  });
  for (const auto& args :
       std::vector<std::vector<std::string>>{{"hand_state", "--side", "left"},
                                             {"hapticd/left/hand_state"},
                                             {"/hapticd/joint_states", "--side", "left"},
                                             {"/hapticd/left/joint_states"}}) {
    const auto r = test::run_tool("hapticd-echo",
                                  with(with(args, {"--json", "-n", "1", "-t", "15"}), dds_args()));
    EXPECT_EQ(r.exit_code, 0) << args[0] << ": " << r.err;
    const auto j = nlohmann::json::parse(r.out, nullptr, false);
    ASSERT_TRUE(j.is_object()) << args[0] << ": " << r.out;
    if (args[0].find("joint_states") != std::string::npos) {
      EXPECT_EQ(j["position"][0], 0.5) << r.out;
    } else {
      EXPECT_EQ(j["joint_angles_rad"][0], 0.5) << r.out;
    }
  }
  // Nothing on the right hand's.
  auto r = test::run_tool(
      "hapticd-echo", with({"hand_state", "--side", "right", "-n", "1", "-t", "1"}, dds_args()));
  EXPECT_EQ(r.exit_code, 1) << r.out;
  r = test::run_tool("hapticd-echo", with({"status", "--side", "left", "-t", "1"}, dds_args()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("is not per hand"), std::string::npos) << r.err;
  r = test::run_tool("hapticd-echo",
                     with({"hapticd/left/contacts", "--side", "right"}, dds_args()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("is the left hand's"), std::string::npos) << r.err;
  r = test::run_tool("hapticd-echo", with({"hand_state", "--side", "middle"}, dds_args()));
  EXPECT_EQ(r.exit_code, 2);
}

TEST_F(EchoTest, HumanReadableHandStateAndRosMirrors) {
  feed();
  const auto hand = test::run_tool("hapticd-echo", with({"hand_state", "-n", "1"}, dds_args()));
  ASSERT_EQ(hand.exit_code, 0) << hand.err;
  EXPECT_EQ(hand.out.rfind("seq: ", 0), 0U) << hand.out;
  EXPECT_NE(hand.out.find("\nphalanges:\n  - a_m: {x: 0, y: 0, z: 0}\n    b_m: "),
            std::string::npos)
      << hand.out;
  EXPECT_NE(hand.out.find("\nfingertips_m:\n  - {x: 0, y: 0, z: 0}\n  - {"), std::string::npos);
  EXPECT_NE(hand.out.find("\nwrist_pose:\n  position_m: {x: 0.25, y: 0.5, z: 0.75}\n"
                          "  orientation: {x: 0, y: 0, z: 0, w: 1}\n---\n"),
            std::string::npos)
      << hand.out;
  const auto joints =
      test::run_tool("hapticd-echo", with({"/hapticd/joint_states", "-n", "1"}, dds_args()));
  ASSERT_EQ(joints.exit_code, 0) << joints.err;
  EXPECT_NE(joints.out.find("name: [\"j0\", \"j1\""), std::string::npos) << joints.out;
  EXPECT_NE(joints.out.find("position: [0, 0, 0, 0.125,"), std::string::npos) << joints.out;
  EXPECT_NE(joints.out.find("\n---\n"), std::string::npos);
  const auto wrench =
      test::run_tool("hapticd-echo", with({"rt/hapticd/wrist_wrench", "-n", "1"}, dds_args()));
  ASSERT_EQ(wrench.exit_code, 0) << wrench.err;
  EXPECT_NE(wrench.out.find("force: {x: 1, y: 2, z: 3}"), std::string::npos) << wrench.out;
  EXPECT_NE(wrench.out.find("frame_id: \"world\""), std::string::npos) << wrench.out;
}

TEST_F(EchoTest, RateReportsTheSequenceGaps) {
  feed();
  const auto r =
      test::run_tool("hapticd-echo", with({"hand_state", "--rate", "-t", "2.5"}, dds_args()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      r.out, m,
      std::regex(
          R"(total: ([0-9.]+) Hz over [0-9.]+ s, (\d+) samples, gaps (\d+) \(missing (\d+)\))")))
      << r.out;
  const double hz = std::stod(m[1]);
  const std::uint64_t samples = std::stoull(m[2]);
  const std::uint64_t gaps = std::stoull(m[3]);
  const std::uint64_t missing = std::stoull(m[4]);
  EXPECT_GT(hz, 50.0);  // ~900 Hz nominal; loose, the machine is shared
  EXPECT_LT(hz, 1000.0);
  // One seq in ten is never sent: at least that many gaps over the span received.
  EXPECT_GE(gaps, samples / 12);
  EXPECT_GE(missing, gaps);
  EXPECT_NE(r.out.find("window: "), std::string::npos) << r.out;
}

TEST_F(EchoTest, LatchedStatusReachesALateEcho) {
  DaemonStatus st;
  st.state = "running";
  st.scene_file = "/scenes/bust.ini";
  ASSERT_TRUE(publisher_.publish_status(st));
  const auto r = test::run_tool("hapticd-echo", with({"status", "--json", "-n", "1"}, dds_args()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(R"("state":"running")"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(R"("scene_file":"/scenes/bust.ini")"), std::string::npos) << r.out;
}

// hapticd/fault keeps its events for a late reader (transient-local, keep-last 256): an echo that
// starts after two faults still gets both, in order, every field printed.
TEST_F(EchoTest, FaultEventsReachALateEchoInOrder) {
  FaultEvent e;
  e.seq = 1;
  e.reason = "stale_input";
  e.input = "glove";
  e.last_input_time_ns = 1'000'000'000;
  e.latch_tick_ns = 1'051'000'000;
  e.zero_tick_ns = 1'055'500'000;
  e.last_record_to_zero_ms = 55.5;
  e.latch_to_zero_ms = 4.5;
  e.bound_ms = 60.0;
  e.within_bound = true;
  e.force_before_n = 1.25;
  ASSERT_TRUE(publisher_.publish_fault(e));
  e.seq = 2;
  e.reason = "finger_device_error";
  e.input = "tick";
  ASSERT_TRUE(publisher_.publish_fault(e));
  const auto r = test::run_tool("hapticd-echo", with({"fault", "--json", "-n", "2"}, dds_args()));
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto first = r.out.find(R"("reason":"stale_input")");
  const auto second = r.out.find(R"("reason":"finger_device_error")");
  ASSERT_NE(first, std::string::npos) << r.out;
  ASSERT_NE(second, std::string::npos) << r.out;
  EXPECT_LT(first, second) << r.out;
  EXPECT_NE(r.out.find(R"("last_input_time_ns":1000000000)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(R"("zero_tick_ns":1055500000)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(R"("within_bound":true)"), std::string::npos) << r.out;
}

TEST(EchoTool, NoPublisherTimesOutWithStatusOne) {
  const auto r = test::run_tool("hapticd-echo", with({"hand_state", "-t", "0.3"}, dds_args()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(r.out.empty());
}

TEST(EchoTool, UnknownTopicIsAUsageError) {
  const auto r = test::run_tool("hapticd-echo", with({"hand_stat"}, dds_args()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown hapticd topic 'hapticd/hand_stat'"), std::string::npos) << r.err;
}

class Handler : public CommandHandler {
 public:
  CommandResult status() override { return CommandResult::success(R"({"state":"running"})"); }
  CommandResult reload_calibration() override {
    return CommandResult::failure("glove.cal:4: key 'offset' = 'q': not a number");
  }
  CommandResult set_calibration_file(const std::string& p, const std::string& hand) override {
    set_last_path(p);
    return CommandResult::success("using " + p +
                                  (hand.empty() ? "" : " for the " + hand + " hand"));
  }
  CommandResult load_scene(const std::string& p) override {
    set_last_path(p);
    return CommandResult::success("scene " + p);
  }
  CommandResult set_forces_enabled(bool e) override {
    return CommandResult::success(e ? "forces enabled" : "forces disabled");
  }
  CommandResult set_detail(std::uint32_t level, const std::string& object) override {
    return CommandResult::success("detail " + std::to_string(level) + " [" + object + "]");
  }
  CommandResult set_scale(double factor) override {
    return CommandResult::success("scale " + std::to_string(factor));
  }
  CommandResult sim_fault(const std::string& device, std::uint32_t ms,
                          const std::string& hand) override {
    return CommandResult::success(device + " " + std::to_string(ms) + " [" + hand + "]");
  }
  /// Written on the server's polling thread, read by the test body.
  std::string last_path() const {
    const std::lock_guard lock(mu_);
    return last_path_;
  }

 private:
  void set_last_path(const std::string& p) {
    const std::lock_guard lock(mu_);
    last_path_ = p;
  }
  mutable std::mutex mu_;
  std::string last_path_;
};

class CtlTest : public ::testing::Test {
 protected:
  CtlTest() : participant_({test::test_domain_id(), test::loopback_config(), "ctl-test"}) {
    server_thread_.start();
  }
  Participant participant_;
  Handler handler_;
  CommandServer server_{participant_, handler_};
  test::CommandServerThread server_thread_{server_};
};

TEST_F(CtlTest, RepliesAndExitCodes) {
  auto r = test::run_tool("hapticd-ctl", with({"status"}, dds_args()));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "{\"state\":\"running\"}\n");
  r = test::run_tool("hapticd-ctl", with({"enable-forces", "--json"}, dds_args()));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "{\"ok\":true,\"code\":0,\"message\":\"forces enabled\"}\n");
  r = test::run_tool("hapticd-ctl", with({"reload-calibration"}, dds_args()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("glove.cal:4"), std::string::npos) << r.err;
  r = test::run_tool("hapticd-ctl", with({"self-destruct"}, dds_args()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown command 'self_destruct'"), std::string::npos) << r.err;
  r = test::run_tool("hapticd-ctl", with({"load-scene", "/nonexistent/scene.ini"}, dds_args()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no such file"), std::string::npos) << r.err;
}

TEST_F(CtlTest, DetailAndScaleAreSetDetailAndSetScale) {
  auto r = test::run_tool("hapticd-ctl", with({"detail", "2"}, dds_args()));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "detail 2 []\n");
  r = test::run_tool("hapticd-ctl", with({"detail", "1", "sculpture"}, dds_args()));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "detail 1 [sculpture]\n");
  r = test::run_tool("hapticd-ctl", with({"scale", "2.5"}, dds_args()));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "scale 2.500000\n");
  r = test::run_tool("hapticd-ctl", with({"scale", "big"}, dds_args()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("set_scale 'big'"), std::string::npos) << r.err;
  r = test::run_tool("hapticd-ctl", with({"scale", "2", "extra"}, dds_args()));
  EXPECT_EQ(r.exit_code, 2);
}

TEST_F(CtlTest, RelativePathsAreSentAbsolute) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string name = "hapticd_ctl_test_" + std::to_string(::getpid()) + ".cal";
  std::ofstream(dir / name) << "x\n";
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir);  // the tool inherits the working directory
  const auto r = test::run_tool("hapticd-ctl", with({"set-calibration-file", name}, dds_args()));
  std::filesystem::current_path(cwd);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(handler_.last_path(), (dir / name).string());
  std::filesystem::remove(dir / name);
}

// --hand names the hand the command acts on (CommandRequest.hand); only left or right.
TEST_F(CtlTest, HandIsSentWithTheCommand) {
  auto r =
      test::run_tool("hapticd-ctl", with({"--hand", "left", "sim-fault", "wrist 20"}, dds_args()));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "wrist 20 [left]\n");
  r = test::run_tool("hapticd-ctl",
                     with({"sim-fault", "fingers 5", "--hand", "right"}, dds_args()));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "fingers 5 [right]\n");
  r = test::run_tool("hapticd-ctl", with({"sim-fault", "wrist 20"}, dds_args()));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "wrist 20 []\n");
  r = test::run_tool("hapticd-ctl", with({"--hand", "both", "sim-fault", "wrist 20"}, dds_args()));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--hand"), std::string::npos) << r.err;
  r = test::run_tool("hapticd-ctl", with({"--hand", "left", "status"}, dds_args()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("status takes no hand"), std::string::npos) << r.err;
}

TEST(CtlTool, NoDaemonTimesOutWithStatusThree) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = test::run_tool("hapticd-ctl", with({"status", "-t", "0.5"}, dds_args()));
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("is hapticd running"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 10s);
}

}  // namespace
}  // namespace hapticd::daemon::dds
