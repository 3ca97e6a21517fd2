// hapticd-ctl COMMAND [ARG]: sends a command to the running daemon over DDS, prints the reply.
//   hapticd-ctl status
//   hapticd-ctl reload-calibration
//   hapticd-ctl set-calibration-file my.cal      (relative paths are made absolute here)
//   hapticd-ctl load-scene config/scenes/demo.ini
//   hapticd-ctl enable-forces | disable-forces
//   hapticd-ctl sim-fault "wrist 200"           (simulated devices: a 200 ms device fault)
//   hapticd-ctl detail 2 [OBJECT]               (set_detail: level 2, every object or one)
//   hapticd-ctl scale 2.5                       (set_scale: the scene 2.5x about the explored
//   point)
//   hapticd-ctl guide config/paths/demo-tour.csv [--stiffness 300] [--pull 0.3]
//   hapticd-ctl guide off                       (guidance toward a path, ramped in / out)
//   hapticd-ctl --hand left sim-fault "wrist 200"   (the hand it acts on: required by a two-hand
//                                                 daemon for set-calibration-file, sim-fault,
//                                                 guide)
// Exit status: 0 the daemon did it, 1 the daemon refused or failed (message on stderr),
// 2 usage or set-up error, 3 no reply within --timeout (is hapticd running?).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/dds_security.hpp"

int main(int argc, char** argv) {
  using namespace hapticd::daemon::dds;
  std::string command;
  std::string argument;
  double timeout_s = 3.0;
  std::uint32_t domain = 0;
  std::string dds_config;
  bool json = false;
  CLI::App app{
      "Sends a command to hapticd and prints the reply.\n"
      "Commands: status, reload-calibration, set-calibration-file PATH, load-scene PATH, "
      "enable-forces, disable-forces, sim-fault \"wrist|fingers MS\", detail LEVEL [OBJECT] "
      "(set-detail), scale FACTOR (set-scale), guide PATH.csv [--stiffness K] [--pull N], guide "
      "off"};
  std::string hand;
  app.add_option("command", command, "the command")->required();
  std::string object;
  app.add_option("argument", argument, "its argument (a file path, a level, a factor), if any");
  app.add_option("object", object, "detail: the object (default: every object)");
  double stiffness = -1.0;
  double pull = -1.0;
  app.add_option("--stiffness", stiffness, "guide: the corridor wall's stiffness, N/m")
      ->check(CLI::Range(0.0, 2000.0));
  app.add_option("--pull", pull, "guide: the pull along the path, N")->check(CLI::Range(0.0, 2.0));
  app.add_option("-t,--timeout", timeout_s, "seconds to wait for the reply")
      ->check(CLI::Range(0.05, 3600.0));
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--dds-config", dds_config, "Cyclone DDS config file (default: $CYCLONEDDS_URI)");
  hapticd::tools::DdsSecurityOptions security{"", "", "/hapticd/operator"};
  hapticd::tools::add_dds_security_options(app, security);
  app.add_option("--hand", hand,
                 "the hand the command acts on (set-calibration-file, sim-fault, guide): "
                 "required with two hands, optional with one")
      ->check(CLI::IsMember({std::string(kHandLeft), std::string(kHandRight)}));
  app.add_flag("--json", json, "print the reply as a JSON object {ok, code, message}");
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  for (char& c : command) {
    if (c == '-') c = '_';
  }
  if (command == "detail") command = kCmdSetDetail;
  if (command == "scale") command = kCmdSetScale;
  if ((stiffness >= 0.0 || pull >= 0.0) && (command != kCmdGuide || argument == "off")) {
    std::fprintf(stderr, "hapticd-ctl: --stiffness and --pull go with 'guide PATH.csv'\n");
    return 2;
  }
  if (!object.empty()) {
    if (command != kCmdSetDetail) {
      std::fprintf(stderr, "hapticd-ctl: '%s' takes one argument at most\n", command.c_str());
      return 2;
    }
    argument += " " + object;
  }
  // The daemon runs elsewhere (another working directory): send absolute paths.
  if ((command == kCmdSetCalibrationFile || command == kCmdLoadScene ||
       (command == kCmdGuide && argument != "off")) &&
      !argument.empty()) {
    std::error_code ec;
    const auto abs = std::filesystem::absolute(argument, ec);
    if (!ec) argument = abs.lexically_normal().string();
  }
  if (command == kCmdGuide) {
    char opt[96];
    if (stiffness >= 0.0) {
      std::snprintf(opt, sizeof opt, " --stiffness %.17g", stiffness);
      argument += opt;
    }
    if (pull >= 0.0) {
      std::snprintf(opt, sizeof opt, " --pull %.17g", pull);
      argument += opt;
    }
  }
  try {
    const Participant participant(
        hapticd::tools::tool_participant(domain, dds_config, "hapticd-ctl", security));
    CommandClient client(participant);
    const auto timeout = std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
    const auto reply = client.call(command, argument, hand, timeout);
    if (!reply) {
      std::fprintf(stderr,
                   "hapticd-ctl: no reply to '%s' within %.2f s on DDS domain %u "
                   "(is hapticd running, on this domain and DDS config?)\n",
                   command.c_str(), timeout_s, domain);
      return 3;
    }
    if (json) {
      const nlohmann::ordered_json out{
          {"ok", reply->ok}, {"code", static_cast<int>(reply->code)}, {"message", reply->message}};
      std::printf("%s\n",
                  out.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
    } else {
      std::fprintf(reply->ok ? stdout : stderr, "%s%s\n",
                   reply->ok ? "" : "hapticd-ctl: ", reply->message.c_str());
    }
    return reply->ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-ctl: %s\n", e.what());
    return 2;
  }
}
