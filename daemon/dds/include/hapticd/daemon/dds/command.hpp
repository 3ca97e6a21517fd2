// The command service: hapticd/command/request -> CommandHandler -> hapticd/command/reply.
// The daemon implements CommandHandler and calls CommandServer::poll() from its control thread;
// hapticd-ctl (and hapticd-calibrate) use CommandClient. Requests carry (client_id, request_id);
// the reply echoes both. Every request gets a reply: unknown commands, bad or huge arguments,
// missing files and handler exceptions are answered with ok = false and a message.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "hapticd/daemon/dds/entity.hpp"

namespace hapticd::daemon::dds {

/// Commands, by their wire name.
inline constexpr std::string_view kCmdStatus = "status";
inline constexpr std::string_view kCmdReloadCalibration = "reload_calibration";
inline constexpr std::string_view kCmdSetCalibrationFile = "set_calibration_file";  // arg: path
inline constexpr std::string_view kCmdLoadScene = "load_scene";                     // arg: path
/// arg: a calibration file's whole text (not a path: the client may be on another host, and the
/// service's sandbox cannot read a user's files). The daemon validates it, writes it under its
/// glove.calibration_dir as USER-HAND.ini (from the file's user and hand) and switches to it.
inline constexpr std::string_view kCmdSetCalibration = "set_calibration";
inline constexpr std::string_view kCmdEnableForces = "enable_forces";
inline constexpr std::string_view kCmdDisableForces = "disable_forces";
/// Simulated devices only (tests, soak): "wrist MS" or "fingers MS", MS in 1..10000: the device
/// faults (like an e-stop) for MS milliseconds; the daemon sends zero force and recovers after.
inline constexpr std::string_view kCmdSimFault = "sim_fault";
inline constexpr std::uint32_t kMaxSimFaultMs = 10000;
/// "LEVEL" (every object; one with fewer levels takes its coarsest) or "LEVEL OBJECT": the level
/// of detail in force, 0 the full mesh, each higher one coarser (docs/EXPLORATION.md).
inline constexpr std::string_view kCmdSetDetail = "set_detail";
inline constexpr std::uint32_t kMaxDetailLevel = 8;
/// "FACTOR", 0.1..10: the scene's scale, about the point the hand explores (docs/EXPLORATION.md).
inline constexpr std::string_view kCmdSetScale = "set_scale";
/// "PATH [--stiffness K] [--pull N]" (a guide path CSV, config/paths/README.md; K in N/m, N in
/// newtons) or "off": guidance toward the path, ramped in, or ramped out (docs/EXPLORATION.md).
inline constexpr std::string_view kCmdGuide = "guide";

/// The hand a request names (CommandRequest.hand): "" (none named: a one-hand daemon's one hand),
/// "left" or "right"; anything else gets kBadArgument. Named only where the command acts on one
/// hand (set_calibration_file, set_calibration, sim_fault, guide: the handler gets it and checks
/// that hand is configured); a hand given to a command that acts on the daemon or the shared scene
/// gets kBadArgument too.
/// Every `hand` argument below is "", "left" or "right" (already checked).
inline constexpr std::string_view kHandLeft = "left";
inline constexpr std::string_view kHandRight = "right";

/// Longest accepted command name and argument (bytes); longer ones get kBadArgument.
inline constexpr std::size_t kMaxCommandName = 64;
inline constexpr std::size_t kMaxArgument = 4096;
/// Longest calibration text set_calibration takes (a 22-sensor file is about 3 KiB).
inline constexpr std::size_t kMaxCalibrationText = 65536;

enum class CommandCode : std::int32_t {
  kOk = 0,
  kUnknownCommand = 1,  ///< not one of the names above
  kBadArgument = 2,     ///< missing, unexpected, too long, or not a readable regular file
  kFailed = 3,          ///< the daemon tried and failed (message says why)
};

/// What a handler returns: ok + a human-readable message (a JSON object for status).
struct CommandResult {
  bool ok = false;
  std::string message;
  static CommandResult success(std::string msg = "ok") { return {true, std::move(msg)}; }
  static CommandResult failure(std::string msg) { return {false, std::move(msg)}; }
};

/// Implemented by the daemon. Called on the thread that calls CommandServer::poll(). Paths are
/// already checked to name a readable regular file. May throw: the exception's what() becomes
/// the error reply (code kFailed), the server keeps serving.
class CommandHandler {
 public:
  virtual ~CommandHandler() = default;
  virtual CommandResult status() = 0;  ///< message: a JSON object describing the daemon
  virtual CommandResult reload_calibration() = 0;
  virtual CommandResult set_calibration_file(const std::string& path, const std::string& hand) = 0;
  virtual CommandResult load_scene(const std::string& path) = 0;
  virtual CommandResult set_forces_enabled(bool enabled) = 0;
  /// set_calibration: `text` is non-empty, at most kMaxCalibrationText bytes, no NUL (already
  /// checked); the handler parses and validates it. Default: refused (no glove).
  virtual CommandResult set_calibration(const std::string& text, const std::string& hand) {
    return CommandResult::failure("set_calibration (" + std::to_string(text.size()) + " bytes" +
                                  (hand.empty() ? "" : ", " + hand + " hand") +
                                  "): no calibration is kept here");
  }
  /// set_detail: `level` in 0..kMaxDetailLevel; `object` empty (every object) or a name of
  /// 1..64 of [A-Za-z0-9_-] (already checked). Default: refused (no scene).
  virtual CommandResult set_detail(std::uint32_t level, const std::string& object) {
    return CommandResult::failure("set_detail " + std::to_string(level) + " " + object +
                                  ": no scene here");
  }
  /// set_scale: `factor` finite and > 0 (already checked; the handler checks its range).
  /// Default: refused (no scene).
  virtual CommandResult set_scale(double factor) {
    return CommandResult::failure("set_scale " + std::to_string(factor) + ": no scene here");
  }
  /// guide: `path` names a readable regular file, or is empty for "guide off"; `stiffness_n_per_m`
  /// and `pull_n` are finite and >= 0, or negative for the default (already checked). Default:
  /// refused (no force stage).
  virtual CommandResult guide(const std::string& path, double stiffness_n_per_m, double pull_n,
                              const std::string& hand) {
    (void)stiffness_n_per_m;
    (void)pull_n;
    return CommandResult::failure("guide " + path + (hand.empty() ? "" : " (" + hand + " hand)") +
                                  ": no force stage here");
  }
  /// sim_fault: `device` is "wrist" or "fingers", `ms` in 1..kMaxSimFaultMs (already checked).
  /// Default: refused (no simulated devices).
  virtual CommandResult sim_fault(const std::string& device, std::uint32_t ms,
                                  const std::string& hand) {
    return CommandResult::failure("sim_fault " + device + " " + std::to_string(ms) +
                                  (hand.empty() ? "" : " (" + hand + " hand)") +
                                  ": no simulated force device");
  }
};

struct CommandReply {
  bool ok = false;
  CommandCode code = CommandCode::kFailed;
  std::string message;
};

/// Validates a request and runs it on the handler: the reply the server sends (exposed for tests
/// and fuzzing; never throws). `hand`: the request's hand ("" none named).
CommandReply execute_command(CommandHandler& handler, std::string_view command,
                             std::string_view argument, std::string_view hand = {}) noexcept;

class CommandServer {
 public:
  /// Creates the request reader and reply writer (throws DdsError).
  CommandServer(const Participant& participant, CommandHandler& handler);
  ~CommandServer();
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  /// Waits up to `timeout` for requests, answers every pending one, returns how many. A request
  /// seen before (same client_id and request_id: a client's retry) is answered with the same
  /// reply, not run again.
  std::size_t poll(std::chrono::milliseconds timeout);

  [[nodiscard]] std::uint64_t requests_served() const noexcept { return served_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::uint64_t served_ = 0;
};

class CommandClient {
 public:
  /// Creates the request writer and reply reader (throws DdsError). client_id: empty = a unique
  /// one from the host, the process id and the time.
  explicit CommandClient(const Participant& participant, std::string client_id = {});
  ~CommandClient();
  CommandClient(const CommandClient&) = delete;
  CommandClient& operator=(const CommandClient&) = delete;

  /// Sends a command and waits for its reply; nullopt when none arrives within `timeout` (no
  /// daemon). The request is re-sent every `retry` until then (the server answers duplicates
  /// from its cache), so a reply lost to discovery timing is not fatal.
  std::optional<CommandReply> call(
      std::string_view command, std::string_view argument, std::chrono::milliseconds timeout,
      std::chrono::milliseconds retry = std::chrono::milliseconds(250)) {
    return call(command, argument, {}, timeout, retry);
  }
  /// The same naming the hand it acts on (CommandRequest.hand: "" none, "left", "right").
  std::optional<CommandReply> call(
      std::string_view command, std::string_view argument, std::string_view hand,
      std::chrono::milliseconds timeout,
      std::chrono::milliseconds retry = std::chrono::milliseconds(250));

  [[nodiscard]] const std::string& client_id() const noexcept { return client_id_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string client_id_;
  std::uint64_t next_request_id_ = 1;
};

}  // namespace hapticd::daemon::dds
