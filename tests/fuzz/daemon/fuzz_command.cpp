// libFuzzer target: the command service's validation (execute_command), fed what a hostile or
// broken client can put in a CommandRequest: any command name, any argument and any hand. The
// input is split at the first NUL byte (command, then argument) and the argument at its last NUL
// byte, if any (then the hand). Checks that it never throws or crashes,
// that the handler is reached only for a known command with an acceptable argument, and that the
// reply's code agrees with ok.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "hapticd/daemon/dds/command.hpp"

namespace {

namespace dds = hapticd::daemon::dds;

class CheckingHandler final : public dds::CommandHandler {
 public:
  int calls = 0;
  std::string_view command;
  dds::CommandResult status() override { return hit(dds::kCmdStatus, "{\"fuzz\":true}"); }
  dds::CommandResult reload_calibration() override { return hit(dds::kCmdReloadCalibration); }
  dds::CommandResult set_calibration_file(const std::string& path,
                                          const std::string& hand) override {
    check_path(path);
    check_hand(hand);
    return hit(dds::kCmdSetCalibrationFile);
  }
  dds::CommandResult load_scene(const std::string& path) override {
    check_path(path);
    // A handler may fail by throwing: the server must turn it into an error reply.
    if (!path.empty() && path.back() == 'x') throw std::runtime_error("scene rejected");
    return hit(dds::kCmdLoadScene);
  }
  dds::CommandResult set_forces_enabled(bool enabled) override {
    return hit(enabled ? dds::kCmdEnableForces : dds::kCmdDisableForces);
  }
  dds::CommandResult sim_fault(const std::string& device, std::uint32_t ms,
                               const std::string& hand) override {
    if ((device != "wrist" && device != "fingers") || ms < 1 || ms > dds::kMaxSimFaultMs) {
      std::abort();  // the server promised a checked device and duration
    }
    check_hand(hand);
    return hit(dds::kCmdSimFault);
  }
  dds::CommandResult set_detail(std::uint32_t level, const std::string& object) override {
    if (level > dds::kMaxDetailLevel || object.size() > 64) std::abort();  // checked, promised
    for (char c : object) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '_' || c == '-';
      if (!ok) std::abort();
    }
    return hit(dds::kCmdSetDetail);
  }
  dds::CommandResult set_scale(double factor) override {
    if (!std::isfinite(factor) || !(factor > 0.0)) std::abort();  // the server promised it
    return hit(dds::kCmdSetScale);
  }
  dds::CommandResult guide(const std::string& path, double stiffness, double pull,
                           const std::string& hand) override {
    if (!path.empty()) check_path(path);  // empty: guide off
    check_hand(hand);
    for (double v : {stiffness, pull}) {
      if (!std::isfinite(v) || (v < 0.0 && v != -1.0)) std::abort();  // >= 0, or -1 (default)
    }
    if (path.empty() && (stiffness != -1.0 || pull != -1.0)) std::abort();  // off takes none
    return hit(dds::kCmdGuide);
  }

 private:
  dds::CommandResult hit(std::string_view expected, std::string msg = "ok") {
    ++calls;
    if (command != expected) std::abort();  // dispatched to the wrong handler
    return dds::CommandResult::success(std::move(msg));
  }
  static void check_hand(const std::string& hand) {
    if (!hand.empty() && hand != dds::kHandLeft && hand != dds::kHandRight) std::abort();
  }
  static void check_path(const std::string& path) {
    if (path.empty() || path.size() > dds::kMaxArgument || path.find('\0') != std::string::npos) {
      std::abort();  // the server promised a checked path
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const auto nul = in.find('\0');
  const std::string_view command = in.substr(0, nul);
  std::string_view argument =
      nul == std::string_view::npos ? std::string_view{} : in.substr(nul + 1);
  std::string_view hand;
  if (const auto last = argument.rfind('\0'); last != std::string_view::npos) {
    hand = argument.substr(last + 1);
    argument = argument.substr(0, last);
  }
  CheckingHandler h;
  h.command = command;
  const dds::CommandReply r = dds::execute_command(h, command, argument, hand);
  if (r.ok != (r.code == dds::CommandCode::kOk)) std::abort();
  if (h.calls > 1) std::abort();
  if (r.ok && h.calls != 1) std::abort();  // success without the handler running
  if (argument.size() > dds::kMaxArgument && h.calls != 0) std::abort();
  return 0;
}
