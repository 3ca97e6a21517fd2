#include "hapticd/daemon/dds/command.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <thread>

#include "hapticd/common/text.hpp"
#include "hapticd/daemon/dds/topics.hpp"

namespace hapticd::daemon::dds {

namespace {

// A quoted, printable, bounded copy of untrusted text for messages.
std::string quoted(std::string_view s) {
  constexpr std::size_t kShown = 120;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kShown; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kShown)
    out += "...' (" + std::to_string(s.size()) + " bytes)";
  else
    out += "'";
  return out;
}

CommandReply reply(CommandCode code, std::string message) {
  return {code == CommandCode::kOk, code, std::move(message)};
}

// Empty when the path names a readable regular file, else why not.
std::string check_path(std::string_view path) {
  if (path.empty()) return "a file path is required";
  if (path.size() > kMaxArgument) return "path too long";
  for (const char c : path) {
    if (static_cast<unsigned char>(c) < 0x20) return "path contains a control character";
  }
  const std::string p(path);
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return "no such file";
  if (!S_ISREG(st.st_mode)) return "not a regular file";
  if (::access(p.c_str(), R_OK) != 0) return "not readable";
  return {};
}

CommandReply from_result(CommandResult r) {
  return reply(r.ok ? CommandCode::kOk : CommandCode::kFailed, std::move(r.message));
}

bool known_command(std::string_view command) {
  return command == kCmdSetCalibrationFile || command == kCmdLoadScene || command == kCmdStatus ||
         command == kCmdReloadCalibration || command == kCmdEnableForces ||
         command == kCmdDisableForces || command == kCmdSimFault || command == kCmdSetDetail ||
         command == kCmdSetScale || command == kCmdGuide;
}

/// set_calibration TEXT: a calibration file's whole text (the one command past kMaxArgument).
CommandReply set_calibration_command(CommandHandler& handler, std::string_view argument,
                                     std::string_view hand) {
  if (argument.empty() || argument.size() > kMaxCalibrationText ||
      argument.find('\0') != std::string_view::npos) {
    return reply(CommandCode::kBadArgument,
                 "set_calibration: the argument is a calibration file's text, 1.." +
                     std::to_string(kMaxCalibrationText) + " bytes without NUL; got " +
                     std::to_string(argument.size()) + " bytes");
  }
  return from_result(handler.set_calibration(std::string(argument), std::string(hand)));
}

/// sim_fault wrist|fingers MS
CommandReply sim_fault_command(CommandHandler& handler, std::string_view argument,
                               std::string_view hand) {
  const auto sp = argument.find(' ');
  const std::string_view device = argument.substr(0, sp);
  const std::string_view ms_text =
      sp == std::string_view::npos ? std::string_view{} : argument.substr(sp + 1);
  std::uint32_t ms = 0;
  const auto [ptr, ec] = std::from_chars(ms_text.data(), ms_text.data() + ms_text.size(), ms);
  if ((device != "wrist" && device != "fingers") || ms_text.empty() || ec != std::errc{} ||
      ptr != ms_text.data() + ms_text.size() || ms < 1 || ms > kMaxSimFaultMs) {
    return reply(CommandCode::kBadArgument, "sim_fault " + quoted(argument) +
                                                ": expected 'wrist MS' or 'fingers MS', MS "
                                                "in 1.." +
                                                std::to_string(kMaxSimFaultMs));
  }
  return from_result(handler.sim_fault(std::string(device), ms, std::string(hand)));
}

/// set_detail LEVEL [OBJECT]
CommandReply set_detail_command(CommandHandler& handler, std::string_view argument) {
  const auto sp = argument.find(' ');
  const std::string_view level_text = argument.substr(0, sp);
  const std::string_view object =
      sp == std::string_view::npos ? std::string_view{} : argument.substr(sp + 1);
  const auto level = common::parse_uint(level_text);
  const bool name_ok = (sp == std::string_view::npos || !object.empty()) && object.size() <= 64 &&
                       std::all_of(object.begin(), object.end(), [](char c) {
                         return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                                (c >= '0' && c <= '9') || c == '_' || c == '-';
                       });
  if (!level || *level > kMaxDetailLevel || !name_ok) {
    return reply(CommandCode::kBadArgument, "set_detail " + quoted(argument) +
                                                ": expected 'LEVEL' or 'LEVEL OBJECT', " +
                                                "LEVEL in 0.." + std::to_string(kMaxDetailLevel) +
                                                ", OBJECT a scene object's name");
  }
  return from_result(handler.set_detail(static_cast<std::uint32_t>(*level), std::string(object)));
}

/// set_scale FACTOR (its range is the handler's to check)
CommandReply set_scale_command(CommandHandler& handler, std::string_view argument) {
  const auto factor = common::parse_double(argument);
  if (!factor || !(*factor > 0.0)) {
    return reply(CommandCode::kBadArgument,
                 "set_scale " + quoted(argument) + ": expected a factor in 0.1..10");
  }
  return from_result(handler.set_scale(*factor));
}

/// guide PATH [--stiffness K] [--pull N] | off
CommandReply guide_command(CommandHandler& handler, std::string_view argument,
                           std::string_view hand) {
  // Options from the end (a path may hold blanks): "--stiffness K", "--pull N".
  std::string_view path = common::trim(argument);
  double values[2] = {-1.0, -1.0};  // stiffness, pull
  bool seen[2] = {false, false};
  while (true) {
    const auto sp = path.rfind(' ');
    if (sp == std::string_view::npos) break;
    const std::string_view value = path.substr(sp + 1);
    const std::string_view rest = common::trim(path.substr(0, sp));
    const auto sp2 = rest.rfind(' ');
    const std::string_view flag = sp2 == std::string_view::npos ? rest : rest.substr(sp2 + 1);
    const int which = flag == "--stiffness" ? 0 : flag == "--pull" ? 1 : -1;
    if (which < 0) break;
    const auto v = common::parse_double(value);
    if (!v || *v < 0.0 || seen[which]) {
      return reply(CommandCode::kBadArgument,
                   "guide " + quoted(argument) + ": " + std::string(flag) +
                       " takes one number >= 0, given once; got " + quoted(value));
    }
    seen[which] = true;
    values[which] = *v;
    path = sp2 == std::string_view::npos ? std::string_view{} : common::trim(rest.substr(0, sp2));
  }
  if (path == "off") {
    if (seen[0] || seen[1]) {
      return reply(CommandCode::kBadArgument, "guide off takes no option");
    }
    return from_result(handler.guide({}, -1.0, -1.0, std::string(hand)));
  }
  const std::string why = path.empty() ? std::string("no path given") : check_path(path);
  if (!why.empty()) {
    return reply(CommandCode::kBadArgument,
                 "guide " + quoted(argument) + ": " + why +
                     " (expected 'PATH.csv [--stiffness K] [--pull N]' or 'off')");
  }
  return from_result(handler.guide(std::string(path), values[0], values[1], std::string(hand)));
}

/// load_scene PATH, set_calibration_file PATH
CommandReply path_command(CommandHandler& handler, std::string_view command,
                          std::string_view argument, std::string_view hand) {
  const std::string why = check_path(argument);
  if (!why.empty()) {
    return reply(CommandCode::kBadArgument,
                 std::string(command) + " " + quoted(argument) + ": " + why);
  }
  const std::string path(argument);
  return from_result(command == kCmdLoadScene
                         ? handler.load_scene(path)
                         : handler.set_calibration_file(path, std::string(hand)));
}

/// Commands that act on one hand and so take the request's hand.
bool takes_hand(std::string_view command) {
  return command == kCmdSimFault || command == kCmdSetCalibrationFile ||
         command == kCmdSetCalibration || command == kCmdGuide;
}

/// execute_command without its catch: the checks every command shares, then its own.
CommandReply dispatch(CommandHandler& handler, std::string_view command, std::string_view argument,
                      std::string_view hand) {
  if (command.size() > kMaxCommandName) {
    return reply(CommandCode::kUnknownCommand, "unknown command " + quoted(command));
  }
  if (!hand.empty() && hand != kHandLeft && hand != kHandRight) {
    return reply(CommandCode::kBadArgument, std::string(command) + ": hand " + quoted(hand) +
                                                ": expected 'left' or 'right' (or none)");
  }
  if (!hand.empty() && known_command(command) && !takes_hand(command)) {
    return reply(CommandCode::kBadArgument, std::string(command) +
                                                " takes no hand (it acts on the daemon or on the "
                                                "scene both hands share), got hand '" +
                                                std::string(hand) + "'");
  }
  if (command == kCmdSetCalibration) return set_calibration_command(handler, argument, hand);
  if (argument.size() > kMaxArgument) {
    return reply(CommandCode::kBadArgument,
                 "argument too long: " + std::to_string(argument.size()) + " bytes (max " +
                     std::to_string(kMaxArgument) + ")");
  }
  if (!known_command(command)) {
    return reply(CommandCode::kUnknownCommand,
                 "unknown command " + quoted(command) +
                     " (status, reload_calibration, set_calibration TEXT, set_calibration_file "
                     "PATH, load_scene PATH, enable_forces, disable_forces, sim_fault "
                     "wrist|fingers MS, set_detail LEVEL [OBJECT], set_scale FACTOR, guide PATH "
                     "[--stiffness K] [--pull N] | "
                     "off)");
  }
  if (command == kCmdSimFault) return sim_fault_command(handler, argument, hand);
  if (command == kCmdSetDetail) return set_detail_command(handler, argument);
  if (command == kCmdSetScale) return set_scale_command(handler, argument);
  if (command == kCmdGuide) return guide_command(handler, argument, hand);
  if (command == kCmdSetCalibrationFile || command == kCmdLoadScene) {
    return path_command(handler, command, argument, hand);
  }
  if (!argument.empty()) {
    return reply(CommandCode::kBadArgument,
                 std::string(command) + " takes no argument, got " + quoted(argument));
  }
  if (command == kCmdStatus) return from_result(handler.status());
  if (command == kCmdReloadCalibration) return from_result(handler.reload_calibration());
  return from_result(handler.set_forces_enabled(command == kCmdEnableForces));
}

}  // namespace

CommandReply execute_command(CommandHandler& handler, std::string_view command,
                             std::string_view argument, std::string_view hand) noexcept {
  try {
    return dispatch(handler, command, argument, hand);
  } catch (const std::exception& e) {
    try {
      return reply(CommandCode::kFailed,
                   std::string(command.substr(0, kMaxCommandName)) + " failed: " + e.what());
    } catch (...) {
      return {};
    }
  } catch (...) {
    return {};  // ok = false, kFailed, empty message
  }
}

// ---- server -----------------------------------------------------------------------------------

struct CommandServer::Impl {
  Impl(const Participant& p, CommandHandler& h)
      : handler(h),
        request_topic(make_topic<CommandRequestMsg>(p, kCommandRequestTopic)),
        reply_topic(make_topic<CommandReplyMsg>(p, kCommandReplyTopic)),
        requests(p, request_topic, qos_for_topic(kCommandRequestTopic)),
        replies(p, reply_topic, qos_for_topic(kCommandReplyTopic)) {}

  struct Answered {
    std::string client_id;
    std::uint64_t request_id;
    CommandReply reply;
  };
  static constexpr std::size_t kRemembered = 64;

  CommandHandler& handler;
  Topic request_topic, reply_topic;
  Reader<CommandRequestMsg> requests;
  Writer<CommandReplyMsg> replies;
  std::deque<Answered> answered;  // the last kRemembered replies, for retried requests
};

CommandServer::CommandServer(const Participant& participant, CommandHandler& handler)
    : impl_(std::make_unique<Impl>(participant, handler)) {}
CommandServer::~CommandServer() = default;

std::size_t CommandServer::poll(std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  if (!m.requests.wait(timeout)) return 0;
  std::size_t n = 0;
  for (;;) {
    const int got = m.requests.take(
        [&](const CommandRequestMsg& req, const dds_sample_info_t&) {
          const std::string client = req.client_id;
          const auto seen =
              std::find_if(m.answered.begin(), m.answered.end(), [&](const Impl::Answered& a) {
                return a.request_id == req.request_id && a.client_id == client;
              });
          CommandReply r;
          if (seen != m.answered.end()) {
            r = seen->reply;
          } else {
            r = execute_command(m.handler, req.command ? req.command : "",
                                req.argument ? req.argument : "", req.hand ? req.hand : "");
            m.answered.push_back({client, req.request_id, r});
            if (m.answered.size() > Impl::kRemembered) m.answered.pop_front();
            ++served_;
          }
          CommandReplyMsg out{};
          std::snprintf(out.client_id, sizeof(out.client_id), "%s", client.c_str());
          out.request_id = req.request_id;
          out.ok = r.ok;
          out.code = static_cast<std::int32_t>(r.code);
          out.message = r.message.data();
          m.replies.write(out);
          ++n;
        },
        16);
    if (got <= 0) break;
  }
  return n;
}

// ---- client -----------------------------------------------------------------------------------

struct CommandClient::Impl {
  explicit Impl(const Participant& p)
      : request_topic(make_topic<CommandRequestMsg>(p, kCommandRequestTopic)),
        reply_topic(make_topic<CommandReplyMsg>(p, kCommandReplyTopic)),
        requests(p, request_topic, qos_for_topic(kCommandRequestTopic)),
        replies(p, reply_topic, qos_for_topic(kCommandReplyTopic)) {}
  Topic request_topic, reply_topic;
  Writer<CommandRequestMsg> requests;
  Reader<CommandReplyMsg> replies;
};

namespace {
std::string default_client_id() {
  char host[32] = {};
  ::gethostname(host, sizeof(host) - 1);
  const auto t = std::chrono::steady_clock::now().time_since_epoch().count();
  std::string id = std::string(host) + "-" + std::to_string(::getpid()) + "-" +
                   std::to_string(static_cast<std::uint64_t>(t) % 1'000'000'007ULL);
  return id.substr(0, 63);
}
}  // namespace

CommandClient::CommandClient(const Participant& participant, std::string client_id)
    : impl_(std::make_unique<Impl>(participant)),
      client_id_(client_id.empty() ? default_client_id() : std::move(client_id)) {
  if (client_id_.size() > 63) {
    throw DdsError("dds command client: client_id " + quoted(client_id_) +
                   ": longer than 63 characters");
  }
}
CommandClient::~CommandClient() = default;

std::optional<CommandReply> CommandClient::call(std::string_view command, std::string_view argument,
                                                std::string_view hand,
                                                std::chrono::milliseconds timeout,
                                                std::chrono::milliseconds retry) {
  Impl& m = *impl_;
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + timeout;
  const std::uint64_t id = next_request_id_++;
  const std::string cmd(command);
  const std::string arg(argument);
  const std::string side(hand);
  CommandRequestMsg req{};
  std::snprintf(req.client_id, sizeof(req.client_id), "%s", client_id_.c_str());
  req.request_id = id;
  req.command = const_cast<char*>(cmd.c_str());
  req.argument = const_cast<char*>(arg.c_str());
  req.hand = const_cast<char*>(side.c_str());

  // Send once both directions are matched, and again every `retry` until a reply comes.
  auto next_send = Clock::now();
  std::optional<CommandReply> result;
  while (!result && Clock::now() < deadline) {
    if (Clock::now() >= next_send && m.requests.matched() > 0 && m.replies.matched() > 0) {
      m.requests.write(req);
      next_send = Clock::now() + retry;
    }
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - Clock::now());
    const auto wait = std::min<std::chrono::nanoseconds>(left, std::chrono::milliseconds(20));
    if (wait.count() > 0 && m.replies.wait(wait)) {
      m.replies.take(
          [&](const CommandReplyMsg& r, const dds_sample_info_t&) {
            if (!result && r.request_id == id && client_id_ == r.client_id) {
              result =
                  CommandReply{r.ok, static_cast<CommandCode>(r.code), r.message ? r.message : ""};
            }
          },
          32);
    }
  }
  return result;
}

}  // namespace hapticd::daemon::dds
