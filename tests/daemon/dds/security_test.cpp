// DDS Security on loopback (docs/SECURITY.md): an in-process "daemon" participant authenticated
// as /hapticd/daemon publishes hand state and answers commands; hapticd-echo and hapticd-ctl run
// as separate processes with other identities. A viewer reads hand state but cannot command; an
// operator's command runs; a participant without security, one from another CA and one with
// tampered permissions receive nothing and change nothing.
#include "hapticd/daemon/dds/security.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include "command_server_thread.hpp"
#include "daemon_process.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/publisher.hpp"
#include "keystore.hpp"
#include "keystore_edit.hpp"
#include "run_tool.hpp"
#include "test_domain.hpp"

namespace hapticd::daemon::dds {
namespace {

using namespace std::chrono_literals;

class RecordingHandler : public CommandHandler {
 public:
  CommandResult status() override {
    ++commands;
    return CommandResult::success(R"({"state":"running"})");
  }
  CommandResult reload_calibration() override {
    ++commands;
    return CommandResult::success("reloaded");
  }
  CommandResult set_calibration_file(const std::string&, const std::string&) override {
    ++commands;
    return CommandResult::success("ok");
  }
  CommandResult load_scene(const std::string&) override {
    ++commands;
    return CommandResult::success("ok");
  }
  CommandResult set_forces_enabled(bool enabled) override {
    ++commands;
    forces_enabled = enabled;
    return CommandResult::success(enabled ? "forces enabled" : "forces disabled");
  }
  std::atomic<int> commands{0};
  std::atomic<bool> forces_enabled{false};
};

class SecureDaemon : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new hapticd::test::TempDir();
    hapticd::test::make_test_keystores(dir_->path());  // ks (with "tampered") and other-ca
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }

  SecureDaemon() {
    ParticipantConfig pc;
    pc.domain_id = test::test_domain_id();
    pc.config = test::loopback_config();
    pc.name = "secure-test-daemon";
    pc.security = {SecurityMode::enforce, keystore(), "/hapticd/daemon"};
    participant_ = std::make_unique<Participant>(pc);
    PublisherConfig c;
    for (std::size_t i = 0; i < kJoints; ++i)
      c.joint_names[i] = "j" + std::to_string(i);
    publisher_ = std::make_unique<Publisher>(*participant_, c);
    server_ = std::make_unique<CommandServer>(*participant_, handler_);
    server_thread_ = std::make_unique<test::CommandServerThread>(*server_);
    server_thread_->start();
    publisher_->start();
    feeder_ = std::thread([this] {
      std::uint64_t seq = 0;
      while (!stop_) {
        HandStateSample h{};
        h.seq = ++seq;
        h.wrist_position_m = {0.25, 0.5, 0.75};
        publisher_->try_publish(h);
        std::this_thread::sleep_for(2ms);
      }
    });
  }
  ~SecureDaemon() override {
    stop_ = true;
    feeder_.join();
    server_thread_.reset();
    server_.reset();
    publisher_->stop();
  }

  static std::string keystore() { return (dir_->path() / "ks").string(); }
  static std::string other_keystore() { return (dir_->path() / "other-ca").string(); }

  static std::vector<std::string> args(std::vector<std::string> a, const std::string& keystore,
                                       const std::string& enclave) {
    for (const std::string& s : {std::string("--domain"), std::to_string(test::test_domain_id()),
                                 std::string("--dds-config"), test::loopback_config()})
      a.push_back(s);
    if (!keystore.empty()) {
      a.insert(a.end(), {"--keystore", keystore, "--enclave", enclave});
    }
    return a;
  }

  static test::ToolResult run(const std::string& tool, const std::vector<std::string>& a) {
    return test::run_tool(tool, a, hapticd::test::scaled(60s));
  }

  static inline hapticd::test::TempDir* dir_ = nullptr;
  RecordingHandler handler_;
  std::unique_ptr<Participant> participant_;
  std::unique_ptr<Publisher> publisher_;
  std::unique_ptr<CommandServer> server_;
  std::unique_ptr<test::CommandServerThread> server_thread_;
  std::atomic<bool> stop_{false};
  std::thread feeder_;
};

TEST_F(SecureDaemon, ViewerReadsHandState) {
  const auto r = run("hapticd-echo",
                     args({"hand_state", "-n", "1", "-t", "30"}, keystore(), "/hapticd/viewer"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("position_m: {x: 0.25, y: 0.5, z: 0.75}"), std::string::npos) << r.out;
}

TEST_F(SecureDaemon, ViewerCommandIsRefusedAndChangesNothing) {
  const auto r =
      run("hapticd-ctl", args({"enable-forces", "-t", "5"}, keystore(), "/hapticd/viewer"));
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("hapticd/command/request"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(dds_strretcode(DDS_RETCODE_NOT_ALLOWED_BY_SECURITY)), std::string::npos)
      << r.err;
  EXPECT_EQ(handler_.commands.load(), 0);
  EXPECT_FALSE(handler_.forces_enabled.load());
}

TEST_F(SecureDaemon, OperatorEnablesForces) {
  const auto r =
      run("hapticd-ctl", args({"enable-forces", "-t", "30"}, keystore(), "/hapticd/operator"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "forces enabled\n");
  EXPECT_TRUE(handler_.forces_enabled.load());
  EXPECT_GE(handler_.commands.load(), 1);
}

TEST_F(SecureDaemon, UnauthenticatedParticipantSeesNothingAndCannotCommand) {
  const auto echo = run("hapticd-echo", args({"hand_state", "-n", "1", "-t", "4"}, "", ""));
  EXPECT_EQ(echo.exit_code, 1) << echo.out << echo.err;
  EXPECT_EQ(echo.out, "");
  const auto ctl = run("hapticd-ctl", args({"enable-forces", "-t", "4"}, "", ""));
  EXPECT_EQ(ctl.exit_code, 3) << ctl.out << ctl.err;
  EXPECT_EQ(handler_.commands.load(), 0);
  EXPECT_FALSE(handler_.forces_enabled.load());
}

TEST_F(SecureDaemon, ParticipantOfAnotherCaSeesNothingAndCannotCommand) {
  const auto echo = run("hapticd-echo", args({"hand_state", "-n", "1", "-t", "4"}, other_keystore(),
                                             "/hapticd/operator"));
  EXPECT_EQ(echo.exit_code, 1) << echo.out << echo.err;
  EXPECT_EQ(echo.out, "");
  const auto ctl =
      run("hapticd-ctl", args({"enable-forces", "-t", "4"}, other_keystore(), "/hapticd/operator"));
  EXPECT_EQ(ctl.exit_code, 3) << ctl.out << ctl.err;
  EXPECT_EQ(handler_.commands.load(), 0);
  EXPECT_FALSE(handler_.forces_enabled.load());
}

TEST_F(SecureDaemon, TamperedPermissionsAreRefusedAtStart) {
  const auto ctl =
      run("hapticd-ctl", args({"enable-forces", "-t", "4"}, keystore(), "/hapticd/tampered"));
  EXPECT_EQ(ctl.exit_code, 2) << ctl.out << ctl.err;
  EXPECT_NE(ctl.err.find("create participant"), std::string::npos) << ctl.err;
  EXPECT_NE(ctl.err.find("/hapticd/tampered"), std::string::npos) << ctl.err;
  EXPECT_EQ(handler_.commands.load(), 0);
}

TEST_F(SecureDaemon, RosSecurityVariablesSelectTheEnclave) {
  const std::string ks_dir = keystore();
  auto env = [&](const char* name) -> const char* {
    const std::string n = name;
    if (n == "ROS_SECURITY_KEYSTORE") return ks_dir.c_str();
    if (n == "ROS_SECURITY_ENABLE") return "true";
    if (n == "ROS_SECURITY_STRATEGY") return "Enforce";
    if (n == "ROS_SECURITY_ENCLAVE_OVERRIDE") return "/hapticd/viewer";
    return nullptr;
  };
  const SecurityConfig c = security_for_tool("", "", "/hapticd/operator", env);
  EXPECT_EQ(c.mode, SecurityMode::enforce);
  EXPECT_EQ(c.keystore, ks_dir);
  EXPECT_EQ(c.enclave, "/hapticd/viewer");
  // The command-line option wins over the variable.
  EXPECT_EQ(security_for_tool("", "/hapticd/operator", "/x", env).enclave, "/hapticd/operator");
}

}  // namespace
}  // namespace hapticd::daemon::dds
