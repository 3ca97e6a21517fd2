// The command service: validation of hostile requests, correlation of replies, retries answered
// once, and a client that gives up when there is no daemon.
#include "hapticd/daemon/dds/command.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>

#include "command_server_thread.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "test_domain.hpp"

namespace hapticd::daemon::dds {
namespace {

using namespace std::chrono_literals;

class FakeHandler : public CommandHandler {
 public:
  CommandResult status() override {
    ++calls;
    return CommandResult::success(R"({"state":"running"})");
  }
  CommandResult reload_calibration() override {
    ++calls;
    if (throw_on_reload) throw std::runtime_error("glove.cal:3: key 'gain' = 'x': not a number");
    return CommandResult::failure("no calibration file set");
  }
  CommandResult set_calibration_file(const std::string& path, const std::string& hand) override {
    ++calls;
    last_path = path;
    last_hand = hand;
    return CommandResult::success("calibration " + path);
  }
  CommandResult load_scene(const std::string& path) override {
    ++calls;
    last_path = path;
    return CommandResult::success("scene " + path);
  }
  CommandResult set_forces_enabled(bool enabled) override {
    ++calls;
    forces = enabled;
    return CommandResult::success(enabled ? "forces enabled" : "forces disabled");
  }
  CommandResult set_detail(std::uint32_t level, const std::string& object) override {
    ++calls;
    last_path = std::to_string(level) + "/" + object;
    return CommandResult::success("detail");
  }
  CommandResult set_scale(double factor) override {
    ++calls;
    last_scale = factor;
    return CommandResult::success("scale");
  }
  CommandResult guide(const std::string& path, double k, double pull,
                      const std::string& hand) override {
    ++calls;
    last_path = path;
    last_hand = hand;
    last_guide = {k, pull};
    return CommandResult::success("guide");
  }
  std::atomic<int> calls{0};
  std::string last_hand = "unset";
  std::pair<double, double> last_guide{0.0, 0.0};
  double last_scale = 0.0;
  std::string last_path;
  bool forces = false;
  bool throw_on_reload = false;
};

// A readable regular file for the path commands.
std::string temp_file() {
  const auto p = std::filesystem::temp_directory_path() /
                 ("hapticd_cmd_test_" + std::to_string(::getpid()) + ".cal");
  std::ofstream(p) << "x\n";
  return p.string();
}

TEST(ExecuteCommand, KnownCommandsReachTheHandler) {
  FakeHandler h;
  const std::string file = temp_file();
  auto r = execute_command(h, "status", "");
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.code, CommandCode::kOk);
  EXPECT_EQ(r.message, R"({"state":"running"})");
  r = execute_command(h, "set_calibration_file", file);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(h.last_path, file);
  r = execute_command(h, "load_scene", file);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.message, "scene " + file);
  EXPECT_TRUE(execute_command(h, "enable_forces", "").ok);
  EXPECT_TRUE(h.forces);
  EXPECT_TRUE(execute_command(h, "disable_forces", "").ok);
  EXPECT_FALSE(h.forces);
  r = execute_command(h, "reload_calibration", "");  // the handler's own failure
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code, CommandCode::kFailed);
  EXPECT_EQ(r.message, "no calibration file set");
  EXPECT_EQ(h.calls, 6);
  std::filesystem::remove(file);
}

class SimFaultHandler final : public FakeHandler {
 public:
  CommandResult sim_fault(const std::string& device, std::uint32_t ms,
                          const std::string& hand) override {
    ++calls;
    last_path = device + " " + std::to_string(ms);
    last_hand = hand;
    return CommandResult::success("faulted");
  }
};

TEST(ExecuteCommand, SimFaultTakesADeviceAndMilliseconds) {
  SimFaultHandler h;
  auto r = execute_command(h, "sim_fault", "wrist 250");
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(h.last_path, "wrist 250");
  r = execute_command(h, "sim_fault", "fingers 1");
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(h.last_path, "fingers 1");
  for (const char* bad : {"", "wrist", "wrist ", "arm 10", "wrist 0", "wrist 10001", "wrist -5",
                          "wrist 10x", "wrist  10", "fingers 99999999999999"}) {
    r = execute_command(h, "sim_fault", bad);
    EXPECT_FALSE(r.ok) << bad;
    EXPECT_EQ(r.code, CommandCode::kBadArgument) << bad;
  }
  EXPECT_EQ(h.calls.load(), 2);
  // A handler without simulated devices refuses it.
  FakeHandler plain;
  r = execute_command(plain, "sim_fault", "wrist 10");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code, CommandCode::kFailed);
  EXPECT_EQ(r.message, "sim_fault wrist 10: no simulated force device");
}

// CommandRequest.hand: "", "left" or "right" reaches a command that acts on one hand; anything
// else, or a hand given to a command that acts on the daemon, is refused by name before the
// handler runs.
TEST(ExecuteCommand, TheHandIsPassedToSimFaultAndCheckedEverywhere) {
  SimFaultHandler h;
  auto r = execute_command(h, "sim_fault", "wrist 5");
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(h.last_hand, "");
  for (const char* side : {"left", "right"}) {
    r = execute_command(h, "sim_fault", "fingers 7", side);
    EXPECT_TRUE(r.ok) << r.message;
    EXPECT_EQ(h.last_hand, side);
    EXPECT_EQ(h.last_path, "fingers 7");
  }
  EXPECT_EQ(h.calls.load(), 3);
  for (const char* bad : {"Left", "both", " left", "left ", "l", "middle"}) {
    r = execute_command(h, "sim_fault", "wrist 5", bad);
    EXPECT_FALSE(r.ok) << bad;
    EXPECT_EQ(r.code, CommandCode::kBadArgument) << bad;
    EXPECT_NE(r.message.find(std::string("hand '") + bad + "'"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("expected 'left' or 'right'"), std::string::npos) << r.message;
  }
  // The other commands that act on one hand get it too.
  const std::string file =
      (std::filesystem::temp_directory_path() / "hapticd-hand-arg.csv").string();
  std::ofstream(file) << "x\n";
  r = execute_command(h, "set_calibration_file", file, "right");
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(h.last_hand, "right");
  r = execute_command(h, "guide", file + " --pull 1", "left");
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(h.last_hand, "left");
  r = execute_command(h, "guide", "off", "right");
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(h.last_hand, "right");
  EXPECT_EQ(h.calls.load(), 6);
  // Commands that act on the daemon, or on the scene both hands share, take no hand.
  for (const auto& [command, argument] :
       std::vector<std::pair<std::string, std::string>>{{"status", ""},
                                                        {"enable_forces", ""},
                                                        {"disable_forces", ""},
                                                        {"reload_calibration", ""},
                                                        {"load_scene", file},
                                                        {"set_detail", "1"},
                                                        {"set_scale", "2"}}) {
    r = execute_command(h, command, argument, "left");
    EXPECT_FALSE(r.ok) << command;
    EXPECT_EQ(r.code, CommandCode::kBadArgument) << command;
    EXPECT_EQ(r.message, command +
                             " takes no hand (it acts on the daemon or on the scene both hands "
                             "share), got hand 'left'");
  }
  EXPECT_EQ(h.calls.load(), 6);
  std::filesystem::remove(file);
  // An unknown command stays unknown, with or without a hand.
  r = execute_command(h, "no_such", "", "right");
  EXPECT_EQ(r.code, CommandCode::kUnknownCommand);
}

class CalibrationHandler final : public FakeHandler {
 public:
  CommandResult set_calibration(const std::string& text, const std::string& hand) override {
    ++calls;
    last_path = text;
    last_hand = hand;
    return CommandResult::success("taken");
  }
};

// set_calibration carries a calibration file's text (up to 64 KiB, more than other arguments'
// 4 KiB): the handler gets it whole; empty, oversized or NUL-carrying text never reaches it.
TEST(ExecuteCommand, SetCalibrationTakesTheFilesTextAndRefusesWhatCannotBeOne) {
  CalibrationHandler h;
  const std::string text = "[calibration]\nformat = 1\n" + std::string(6000, '#') + "\n";
  auto r = execute_command(h, "set_calibration", text);
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(h.last_path, text);
  EXPECT_EQ(h.last_hand, "");
  r = execute_command(h, "set_calibration", text, "left");
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(h.last_hand, "left");
  r = execute_command(h, "set_calibration", text, "LEFT");
  EXPECT_EQ(r.code, CommandCode::kBadArgument);
  for (const std::string& bad : {std::string(), std::string(kMaxCalibrationText + 1, 'x'),
                                 std::string("[calibration]\0format = 1\n", 24)}) {
    r = execute_command(h, "set_calibration", bad);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.code, CommandCode::kBadArgument);
    EXPECT_NE(r.message.find("set_calibration: the argument is a calibration file's text"),
              std::string::npos)
        << r.message;
  }
  EXPECT_EQ(h.calls.load(), 2);
  // A handler that keeps no calibration refuses it.
  FakeHandler plain;
  r = execute_command(plain, "set_calibration", text);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code, CommandCode::kFailed);
}

TEST(ExecuteCommand, DetailAndScaleArgumentsAreCheckedBeforeTheHandler) {
  FakeHandler h;
  EXPECT_TRUE(execute_command(h, "set_detail", "2").ok);
  EXPECT_EQ(h.last_path, "2/");
  EXPECT_TRUE(execute_command(h, "set_detail", "0 sculpture_1-a").ok);
  EXPECT_EQ(h.last_path, "0/sculpture_1-a");
  EXPECT_TRUE(execute_command(h, "set_scale", "2.5").ok);
  EXPECT_DOUBLE_EQ(h.last_scale, 2.5);
  const int calls = h.calls;
  for (const char* bad : {"", "-1", "9", "x", "1 ", "1 a b", "1 a/b", "0x1", "1e0"}) {
    const auto r = execute_command(h, "set_detail", bad);
    EXPECT_EQ(r.code, CommandCode::kBadArgument) << bad;
    EXPECT_NE(r.message.find("set_detail"), std::string::npos) << r.message;
  }
  for (const char* bad : {"", "0", "-2", "nan", "inf", "2x", "0x1p1"}) {
    EXPECT_EQ(execute_command(h, "set_scale", bad).code, CommandCode::kBadArgument) << bad;
  }
  EXPECT_EQ(h.calls, calls);
}

TEST(ExecuteCommand, GuideTakesAPathWithOptionsOrOff) {
  FakeHandler h;
  const std::string file = temp_file();
  EXPECT_TRUE(execute_command(h, "guide", file).ok);
  EXPECT_EQ(h.last_path, file);
  EXPECT_EQ(h.last_guide, std::make_pair(-1.0, -1.0));
  EXPECT_TRUE(execute_command(h, "guide", file + " --stiffness 250 --pull 0.3").ok);
  EXPECT_EQ(h.last_path, file);
  EXPECT_EQ(h.last_guide, std::make_pair(250.0, 0.3));
  EXPECT_TRUE(execute_command(h, "guide", file + " --pull 0.5").ok);
  EXPECT_EQ(h.last_guide, std::make_pair(-1.0, 0.5));
  EXPECT_TRUE(execute_command(h, "guide", "off").ok);
  EXPECT_EQ(h.last_path, "");
  const int calls = h.calls;
  for (const std::string& bad :
       {std::string(), std::string("off --pull 1"), file + " --pull", file + " --pull -1",
        file + " --pull nan", file + " --pull 1 --pull 2", std::string("/nonexistent.csv"),
        std::string("/tmp")}) {
    const auto r = execute_command(h, "guide", bad);
    EXPECT_EQ(r.code, CommandCode::kBadArgument) << bad;
    EXPECT_NE(r.message.find("guide"), std::string::npos) << r.message;
  }
  EXPECT_EQ(h.calls, calls);
}

TEST(ExecuteCommand, HostileRequestsGetErrorRepliesAndNeverReachTheHandler) {
  FakeHandler h;
  const auto code = [&](std::string_view c, std::string_view a) {
    return execute_command(h, c, a).code;
  };
  EXPECT_EQ(code("format_disk", ""), CommandCode::kUnknownCommand);
  EXPECT_EQ(code("", ""), CommandCode::kUnknownCommand);
  EXPECT_EQ(code(std::string(1 << 20, 's'), ""), CommandCode::kUnknownCommand);
  EXPECT_EQ(code(std::string("status\0x", 8), ""), CommandCode::kUnknownCommand);
  EXPECT_EQ(code("status", "extra"), CommandCode::kBadArgument);
  EXPECT_EQ(code("load_scene", ""), CommandCode::kBadArgument);
  EXPECT_EQ(code("load_scene", "/nonexistent/scene.ini"), CommandCode::kBadArgument);
  EXPECT_EQ(code("load_scene", "/"), CommandCode::kBadArgument);  // a directory
  EXPECT_EQ(code("set_calibration_file", "/etc/passwd\n/tmp/x"), CommandCode::kBadArgument);
  EXPECT_EQ(code("set_calibration_file", std::string(1 << 20, '/')), CommandCode::kBadArgument);
  EXPECT_EQ(code("set_calibration_file", std::string(5000, 'a')), CommandCode::kBadArgument);
  EXPECT_EQ(h.calls, 0);
  // The message names the problem and quotes a bounded, printable copy of the input.
  const auto r = execute_command(h, "load_scene", "/nonexistent/\x01scene.ini");
  EXPECT_NE(r.message.find("/nonexistent/?scene.ini"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("control character"), std::string::npos) << r.message;
  const auto missing = execute_command(h, "load_scene", "/nonexistent/scene.ini");
  EXPECT_NE(missing.message.find("'/nonexistent/scene.ini': no such file"), std::string::npos)
      << missing.message;
  const auto big = execute_command(h, std::string(100, 'q'), "");
  EXPECT_LT(big.message.size(), 400U);
}

TEST(ExecuteCommand, HandlerExceptionsBecomeErrorReplies) {
  FakeHandler h;
  h.throw_on_reload = true;
  const auto r = execute_command(h, "reload_calibration", "");
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.code, CommandCode::kFailed);
  EXPECT_NE(r.message.find("glove.cal:3"), std::string::npos) << r.message;
}

class CommandDdsTest : public ::testing::Test {
 protected:
  CommandDdsTest() : participant_({test::test_domain_id(), test::loopback_config(), "cmd-test"}) {}
  void serve() { server_thread_.start(); }
  Participant participant_;
  FakeHandler handler_;
  CommandServer server_{participant_, handler_};
  test::CommandServerThread server_thread_{server_};
};

TEST_F(CommandDdsTest, RequestsAreAnsweredAndCorrelated) {
  serve();
  CommandClient a(participant_, "client-a");
  CommandClient b(participant_, "client-b");
  std::optional<CommandReply> ra, rb;
  std::thread ta([&] { ra = a.call("enable_forces", "", 5s); });
  std::thread tb([&] { rb = b.call("status", "", 5s); });
  ta.join();
  tb.join();
  ASSERT_TRUE(ra && rb);
  EXPECT_TRUE(ra->ok);
  EXPECT_EQ(ra->message, "forces enabled");
  EXPECT_EQ(rb->message, R"({"state":"running"})");
  const auto rc = a.call("no_such_command", "", 5s);
  ASSERT_TRUE(rc);
  EXPECT_FALSE(rc->ok);
  EXPECT_EQ(rc->code, CommandCode::kUnknownCommand);
  const auto huge = a.call("load_scene", std::string(2 << 20, 'x'), 10s);  // 2 MiB argument
  ASSERT_TRUE(huge);
  EXPECT_EQ(huge->code, CommandCode::kBadArgument);
  const auto after = b.call("disable_forces", "", 5s);  // still serving
  ASSERT_TRUE(after);
  EXPECT_TRUE(after->ok);
  EXPECT_FALSE(handler_.forces);
}

TEST_F(CommandDdsTest, TheRequestsHandTravelsToTheHandler) {
  serve();
  CommandClient c(participant_, "client-hand");
  // FakeHandler has no simulated devices: the default sim_fault refusal names the hand it got.
  const auto named = c.call("sim_fault", "wrist 5", "left", 5s);
  ASSERT_TRUE(named);
  EXPECT_EQ(named->code, CommandCode::kFailed);
  EXPECT_EQ(named->message, "sim_fault wrist 5 (left hand): no simulated force device");
  const auto unnamed = c.call("sim_fault", "wrist 5", 5s);
  ASSERT_TRUE(unnamed);
  EXPECT_EQ(unnamed->message, "sim_fault wrist 5: no simulated force device");
  const auto bad = c.call("status", "", "up", 5s);
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->code, CommandCode::kBadArgument);
  EXPECT_NE(bad->message.find("hand 'up'"), std::string::npos) << bad->message;
}

TEST_F(CommandDdsTest, RetriedRequestIsRunOnceAndAnsweredEachTime) {
  const Topic req_t = make_topic<CommandRequestMsg>(participant_, kCommandRequestTopic);
  const Topic rep_t = make_topic<CommandReplyMsg>(participant_, kCommandReplyTopic);
  Writer<CommandRequestMsg> w(participant_, req_t, qos_for_topic(kCommandRequestTopic));
  Reader<CommandReplyMsg> r(participant_, rep_t, qos_for_topic(kCommandReplyTopic));
  CommandRequestMsg req{};
  std::snprintf(req.client_id, sizeof(req.client_id), "raw");
  req.request_id = 9;
  req.command = const_cast<char*>("enable_forces");
  req.argument = const_cast<char*>("");
  ASSERT_EQ(w.write(req), DDS_RETCODE_OK);
  ASSERT_EQ(w.write(req), DDS_RETCODE_OK);
  for (int i = 0; i < 10 && server_.requests_served() == 0; ++i)
    server_.poll(100ms);
  server_.poll(100ms);
  int replies = 0;
  const auto end = std::chrono::steady_clock::now() + 3s;
  while (replies < 2 && std::chrono::steady_clock::now() < end) {
    if (r.wait(50ms)) {
      r.take([&](const CommandReplyMsg& m, const dds_sample_info_t&) {
        EXPECT_STREQ(m.client_id, "raw");
        EXPECT_EQ(m.request_id, 9U);
        EXPECT_TRUE(m.ok);
        ++replies;
      });
    }
  }
  EXPECT_EQ(replies, 2);
  EXPECT_EQ(handler_.calls, 1);
  EXPECT_EQ(server_.requests_served(), 1U);
}

TEST(CommandClientAlone, TimesOutWhenThereIsNoDaemon) {
  const Participant p({test::test_domain_id(), test::loopback_config(), "lonely"});
  CommandClient c(p);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(c.call("status", "", 300ms));
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(took, 290ms);
  EXPECT_LT(took, 3s);
}

}  // namespace
}  // namespace hapticd::daemon::dds
