// hapticd-calibrate: the guided seven-pose calibration, done by ear.
//
// Walks the user through the poses of a profile: says what to do, gives the hold cue, waits the
// reaction allowance (a hand that has moved since the instruction and keeps still may begin its
// stretch within it), then captures once the hand is still (progress shown), confirms each pose
// with the captured cue, repeats a pose with what kept moving when it was never held or when the
// solver finds a sensor that did not move, then writes the calibration file atomically. Every
// wait counts from the end of what the user has heard (voice.hpp) and runs in sample time, so a
// simulated glove runs the whole procedure faster than real time.
//
// Sources: a simulated user (--simulate), a glove device (--device), or the running daemon over
// DDS (--daemon): then the calibration itself goes to the daemon in the command (set_calibration,
// from any host and any user's shell), which writes it under its state folder for this user and
// hand and switches to it; its reply is reported (docs/CALIBRATION.md, "Calibrating through the
// daemon"). The local copy is saved as without --daemon (--out, or the per-user default).
#include <CLI/CLI.hpp>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "adjust.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/calibration/capture.hpp"
#include "hapticd/calibration/opposition.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/calibration/solver.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/dds_security.hpp"
#include "hapticd/tools/utc.hpp"
#include "prompter.hpp"
#include "sources.hpp"
#include "voice.hpp"

namespace {

using namespace hapticd;
using calibrate::Cue;

constexpr int kExitOk = 0;
constexpr int kExitFailed = 1;  // the calibration could not be completed; nothing saved
constexpr int kExitUsage = 2;
constexpr int kExitSource = 3;   // the glove (or the daemon) stopped sending, or was not found
constexpr int kExitHandOff = 4;  // saved, but the daemon did not switch to it (refused, no reply)

struct SourceError {
  std::string message;
};

/// How the run sounds: the settings of what is said and of the wait after the hold cue.
struct Pacing {
  bool brief = false;       ///< pose names only (a returning user)
  double reaction_s = 1.0;  ///< after the hold cue has been heard, before the capture opens
  /// The capture window: no still stretch within it and the pose was not held.
  double give_up_s = 10.0;
};

class Session {
 public:
  Session(calibrate::SampleSource& src, calibrate::Prompter& p, calibrate::Voice& v,
          const calib::CaptureSettings& c, const Pacing& pacing, int max_attempts)
      : src_(src), p_(p), voice_(v), capture_(c), pacing_(pacing), max_attempts_(max_attempts) {}

  std::uint64_t now_ns() const { return now_ns_; }
  double elapsed_s() const {
    return first_ns_ == 0 ? 0.0 : static_cast<double>(now_ns_ - first_ns_) / 1e9;
  }

  /// The timing log (--timing-log): one line per part the user waits through, in sample time
  /// from the first sample: "START\tEND\tKIND\tWHAT" (KIND say, cue, allow or capture).
  void set_timing_log(std::FILE* f) { log_ = f; }
  /// The log's last line, "END\tend\ttotal": the whole run in sample time.
  void log_end() {
    if (log_ != nullptr) std::fprintf(log_, "%.3f\tend\ttotal\n", elapsed_s());
  }

  calibrate::RawSample sample() {
    calibrate::RawSample s;
    std::string err;
    if (!src_.next(s, err)) throw SourceError{err};
    if (first_ns_ == 0) first_ns_ = s.t_ns;
    now_ns_ = std::max(now_ns_, s.t_ns);
    if (watching_) watch(s.raw);
    return s;
  }

  /// From the next sample on, whether the hand leaves where it is now: a watched sensor (all
  /// but the wrist's two, as the capture) moving more than the capture's moved_spread_counts.
  void watch_from_here() {
    lo_.fill(std::numeric_limits<int>::max());
    hi_.fill(std::numeric_limits<int>::min());
    moved_ = false;
    watching_ = true;
  }

  /// Lets `seconds` of sample time pass (the user listens, or moves).
  void wait(double seconds) {
    if (now_ns_ == 0) sample();
    const std::uint64_t until = now_ns_ + static_cast<std::uint64_t>(seconds * 1e9);
    while (now_ns_ < until)
      sample();
  }

  /// Reads the glove until the part the voice started last has been heard.
  void until_heard(const char* kind = nullptr, const std::string& what = {}) {
    const double t0 = elapsed_s();
    while (voice_.busy(now_ns_))
      sample();
    log(t0, kind, what);
    const std::string notice = voice_.take_notice();
    if (!notice.empty()) p_.line(notice);
  }

  /// Prints `shown` and says `spoken` (the same line unless given), until it has been heard.
  void say(const std::string& shown, const std::string& spoken = {}) {
    if (now_ns_ == 0) sample();
    p_.line(shown);
    const std::string& words = spoken.empty() ? shown : spoken;
    voice_.say(words, now_ns_);
    until_heard("say", words);
  }

  /// A cue: its earcon when the voice plays them, else its words; the words are printed either
  /// way, for the screen.
  void cue(calibrate::Earcon e, const std::string& words) {
    if (now_ns_ == 0) sample();
    p_.line(words);
    const bool tone = voice_.earcon(e, now_ns_);
    if (!tone) voice_.say(words, now_ns_);
    until_heard("cue",
                tone ? (e == calibrate::Earcon::kHold ? "(hold tone)" : "(captured tone)") : words);
  }

  /// One pose: the instruction, the hold cue, the reaction allowance, then the capture window,
  /// in which the hand's stillness decides: a still stretch that a movement breaks starts again,
  /// until one is held or the window closes; a pose not held is repeated with what moved.
  std::optional<calib::PoseRaw> capture_pose(const calib::Pose& pose, int index, int count,
                                             const std::string& label = "Pose",
                                             const std::string& prompt = {}) {
    for (int attempt = 1; attempt <= max_attempts_; ++attempt) {
      if (!prompt.empty()) {
        say(prompt);  // a short step of its own (the opposition touches)
      } else if (pacing_.brief) {
        say(label + " " + std::to_string(index) + ", " + pose.name + ".");
      } else {
        say(label + " " + std::to_string(index) + " of " + std::to_string(count) + ", " +
            pose.name + (pose.say.empty() ? "." : ". " + pose.say));
      }
      src_.cue(pose.id, Cue::kInstruction);  // heard: a person starts to move now
      watch_from_here();
      cue(calibrate::Earcon::kHold, "Hold still.");
      src_.cue(pose.id, Cue::kHold);
      // The reaction allowance. A hand that has left where it was when the instruction had been
      // heard, and is still over the stillness window after the hold cue, is in its new pose:
      // its stretch may begin within the allowance. A hand that has not moved gets the whole
      // allowance first (it may not have started yet), and the window only counts after it.
      const double allow_t0 = elapsed_s();
      const std::uint64_t allow_end_ns =
          now_ns_ + static_cast<std::uint64_t>(pacing_.reaction_s * 1e9);
      calib::PoseCapture cap(capture_, src_.sensor_count());
      cap.start(now_ns_);
      while (now_ns_ < allow_end_ns) {
        const auto s = sample();
        const auto st = cap.feed(s.t_ns, s.raw);
        if (st == calib::CaptureStatus::kCapturing && moved_) break;
        if (st != calib::CaptureStatus::kSettling) {
          cap = calib::PoseCapture(capture_, src_.sensor_count());
          cap.start(now_ns_);
        }
      }
      const bool early = cap.status() == calib::CaptureStatus::kCapturing;
      watching_ = false;
      log(allow_t0, "allow", pose.id + (early ? " moved, still" : ""));
      if (!moved_) {
        cap = calib::PoseCapture(capture_, src_.sensor_count());
        cap.start(now_ns_);
      }
      const double capture_t0 = elapsed_s();
      const std::uint64_t close_ns =
          allow_end_ns + static_cast<std::uint64_t>(pacing_.give_up_s * 1e9);
      if (early) p_.progress(cap.progress());
      for (;;) {
        const auto s = sample();
        cap.feed(s.t_ns, s.raw);
        const auto st = cap.status();
        if (st == calib::CaptureStatus::kCapturing) p_.progress(cap.progress());
        if (st == calib::CaptureStatus::kDone || now_ns_ >= close_ns ||
            st == calib::CaptureStatus::kNotSettled) {
          break;
        }
        if (st == calib::CaptureStatus::kMoved) {
          // Moved during the stretch: the stillness window starts again from here.
          p_.progress_done();
          cap = calib::PoseCapture(capture_, src_.sensor_count());
          cap.start(now_ns_);
        }
      }
      log(capture_t0, "capture",
          pose.id + (cap.status() == calib::CaptureStatus::kDone ? " held" : " not held"));
      if (cap.status() == calib::CaptureStatus::kDone) {
        p_.progress(1.0);
        p_.bell();
        src_.cue(pose.id, Cue::kDone);
        cue(calibrate::Earcon::kCaptured, "Done.");
        return calib::PoseRaw{pose.id, cap.estimate()};
      }
      const std::string who = glove_->sensor(cap.worst_sensor()).say;
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.0f", pacing_.give_up_s);
      say(std::string("Your hand did not keep still within ") + buf + " seconds: " + who +
          " kept moving. Let's do this pose again.");
    }
    say("Pose " + pose.id + " could not be measured after " + std::to_string(max_attempts_) +
        " tries.");
    return std::nullopt;
  }

  const calib::GloveProfile* glove_ = nullptr;

 private:
  void log(double t0, const char* kind, const std::string& what) {
    if (log_ == nullptr || kind == nullptr) return;
    std::fprintf(log_, "%.3f\t%.3f\t%s\t%s\n", t0, elapsed_s(), kind, what.c_str());
  }

  void watch(const hand::RawCounts& raw) {
    const hand::SensorLayout* layout = hand::layout_for(src_.sensor_count());
    for (int i = 0; layout != nullptr && i < layout->count; ++i) {
      const hand::Sensor sensor = layout->order[static_cast<std::size_t>(i)];
      if (sensor == hand::Sensor::kWristPitch || sensor == hand::Sensor::kWristYaw) continue;
      const auto k = static_cast<std::size_t>(i);
      lo_[k] = std::min<int>(lo_[k], raw[k]);
      hi_[k] = std::max<int>(hi_[k], raw[k]);
      if (hi_[k] - lo_[k] > capture_.moved_spread_counts) moved_ = true;
    }
  }

  std::FILE* log_ = nullptr;
  bool watching_ = false;
  bool moved_ = false;
  std::array<int, hand::kMaxSensors> lo_{};
  std::array<int, hand::kMaxSensors> hi_{};
  calibrate::SampleSource& src_;
  calibrate::Prompter& p_;
  calibrate::Voice& voice_;
  calib::CaptureSettings capture_;
  Pacing pacing_;
  int max_attempts_;
  std::uint64_t now_ns_ = 0;
  std::uint64_t first_ns_ = 0;
};

using hapticd::tools::utc_now;

// "the thumb did not move" -> "The thumb did not move."
std::string sentence(std::string s) {
  if (!s.empty() && s[0] >= 'a' && s[0] <= 'z') s[0] = static_cast<char>(s[0] - 'a' + 'A');
  return s + ".";
}

bool plain_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return s != "." && s != "..";
}

// `hapticd-calibrate import FILE --out USER.ini` and `export FILE --format shadow-yaml`: the
// calibration files of other CyberGlove software to and from hapticd's (docs/CALIBRATION.md,
// "Imports and exports"). argv[1] is the subcommand.
int run_import_export(int argc, char** argv) {
  const std::string cmd = argv[1];
  std::vector<char*> args(argv + 1, argv + argc);  // "import" or "export" stands for the tool
  CLI::App app{cmd == "import"
                   ? "hapticd-calibrate import: a Shadow Robot YAML or asr .cal calibration into "
                     "a hapticd calibration file"
                   : "hapticd-calibrate export: a hapticd calibration file as Shadow Robot YAML"};
  app.name("hapticd-calibrate " + cmd);
  std::string in_path;
  std::string out_path;
  std::string format;
  std::string user;
  std::string hand = "right";
  std::string glove_id = "imported";
  int sensors = 22;
  std::string config_dir = HAPTICD_DEFAULT_CONFIG_DIR;
  app.add_option("FILE", in_path, "the file to read")->required();
  app.add_option("--config-dir", config_dir, "directory of hapticd's data files");
  if (cmd == "import") {
    app.add_option("--out", out_path, "the hapticd calibration file to write (atomically)")
        ->required();
    app.add_option("--format", format,
                   "shadow-yaml or asr-cal (default: from the name, .yaml/.yml or .cal)")
        ->check(CLI::IsMember({"shadow-yaml", "asr-cal"}));
    app.add_option("--user", user, "whose calibration (default: the --out file's name)");
    app.add_option("--hand", hand, "right or left")->check(CLI::IsMember({"right", "left"}));
    app.add_option("--glove", glove_id, "the glove's identity to record");
    app.add_option("--sensors", sensors, "glove sensor count of a Shadow YAML file")
        ->check(CLI::IsMember({18, 22}));
  } else {
    format = "shadow-yaml";
    app.add_option("--format", format, "shadow-yaml")->check(CLI::IsMember({"shadow-yaml"}));
    app.add_option("--out", out_path, "where to write it (atomically; default: stdout)");
  }
  if (const auto rc = hapticd::tools::parse_args(app, static_cast<int>(args.size()), args.data()))
    return *rc;
  try {
    const calib::GloveProfile glove =
        calib::load_glove_profile(config_dir + "/calibration/cyberglove.ini");
    if (cmd == "export") {
      const calib::Calibration cal = calib::load_calibration(in_path);
      const std::string text = calib::format_shadow_yaml(cal, glove);
      if (out_path.empty()) {
        std::fputs(text.c_str(), stdout);
      } else {
        calib::write_file_atomically(out_path, text);
        std::printf("Wrote %s (shadow-yaml) from %s.\n", out_path.c_str(), in_path.c_str());
      }
      return kExitOk;
    }
    if (format.empty()) {
      const std::string ext = std::filesystem::path(in_path).extension().string();
      if (ext == ".yaml" || ext == ".yml") {
        format = "shadow-yaml";
      } else if (ext == ".cal") {
        format = "asr-cal";
      } else {
        std::cerr << "hapticd-calibrate import: " << in_path
                  << ": cannot tell the format from the name: give --format shadow-yaml or "
                     "--format asr-cal\n";
        return kExitUsage;
      }
    }
    if (user.empty()) user = std::filesystem::path(out_path).stem().string();
    if (!plain_name(user)) {
      std::cerr << "hapticd-calibrate import: user '" << user
                << "': letters, digits, _ - . only (give --user)\n";
      return kExitUsage;
    }
    calib::Calibration cal = format == "shadow-yaml"
                                 ? calib::import_shadow_yaml(in_path, glove, sensors)
                                 : calib::import_asr_cal(in_path, glove);
    cal.meta.user = user;
    cal.meta.hand = hand;
    cal.meta.glove = glove_id;
    cal.meta.created_utc = utc_now();
    calib::save_calibration(out_path, cal);
    int fitted = 0;
    for (const auto src : cal.source)
      fitted += src == calib::SensorSource::kFitted ? 1 : 0;
    std::printf(
        "Imported %s (%s): %d of %d sensors fitted, the rest at factory defaults; saved "
        "%s.\n",
        in_path.c_str(), format.c_str(), fitted, cal.sensor_count, out_path.c_str());
    return kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calibrate " << cmd << ": " << e.what() << "\n";
    return kExitFailed;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "adjust") return calibrate::run_adjust(argc, argv);
  if (argc >= 2 && (std::string(argv[1]) == "import" || std::string(argv[1]) == "export")) {
    return run_import_export(argc, argv);
  }
  CLI::App app{"hapticd-calibrate: guided glove calibration, by ear"};
  std::string user;
  std::string hand = "right";
  std::string profile_arg = "default-seven";
  std::string method_arg = "weighted";
  std::string out_path;
  std::string config_dir = HAPTICD_DEFAULT_CONFIG_DIR;
  std::string device;
  std::string simulate;
  bool use_daemon = false;
  std::uint32_t domain = 0;
  std::string dds_config;
  bool no_handoff = false;
  double connect_timeout_s = 5.0;
  double no_data_timeout_s = 5.0;
  std::string sim_pose;
  std::uint64_t sim_seed = 1;
  int sim_sensors = 22;
  bool speak = false;
  bool brief = false;
  double reaction_s = 1.0;
  double sim_reaction_s = 0.3;
  int rate_wpm = 220;
  int max_attempts = 3;
  int max_repeats = 2;
  app.add_option("--user", user, "who is calibrating (letters, digits, _ - .)")->required();
  app.add_option("--hand", hand, "right or left")->check(CLI::IsMember({"right", "left"}));
  app.add_option("--profile", profile_arg,
                 "pose profile: a name in <config>/poses (default-seven, paper-strict, "
                 "vendor-two-pose) or a path");
  app.add_option("--method", method_arg, "weighted, least-squares or two-point")
      ->check(CLI::IsMember({"weighted", "least-squares", "two-point"}));
  app.add_option("--out", out_path,
                 "calibration file to write (default: $XDG_CONFIG_HOME or ~/.config, "
                 "hapticd/calibration/<user>-<hand>-<glove>.ini)");
  app.add_option("--config-dir", config_dir, "directory of hapticd's data files");
  auto* dev = app.add_option("--device", device,
                             "glove link: serial:/dev/ttyUSB0, usb:0403:6001, tcp:49500 or "
                             "tcp:ADDRESS:PORT");
  std::string device_profile = "cyberglove2-22";
  app.add_option("--glove-profile", device_profile,
                 "device profile: a name in <config>/devices (cyberglove2-22, cyberglove2-18, "
                 "cyberglove3-22, ...) or a path; with --daemon, the daemon's glove.profile "
                 "(for the record resolution)");
  auto* sim = app.add_option("--simulate", simulate,
                             "simulated glove and user: compliant, mover or skipper")
                  ->check(CLI::IsMember({"compliant", "mover", "skipper"}));
  dev->excludes(sim);
  auto* dmn = app.add_flag("--daemon", use_daemon,
                           "take the glove's raw records from the running hapticd over DDS and "
                           "hand it the new calibration");
  dmn->excludes(dev)->excludes(sim);
  app.add_option("--domain", domain, "hapticd's DDS domain id (--daemon)")
      ->check(CLI::Range(0, 232))
      ->needs(dmn);
  app.add_option("--dds-config", dds_config,
                 "Cyclone DDS config file (--daemon; default: $CYCLONEDDS_URI)")
      ->needs(dmn);
  hapticd::tools::DdsSecurityOptions security{"", "", "/hapticd/operator"};
  hapticd::tools::add_dds_security_options(app, security);
  app.add_option("--connect-timeout", connect_timeout_s,
                 "seconds to wait for the daemon's first glove record (--daemon)")
      ->check(CLI::Range(0.1, 120.0))
      ->needs(dmn);
  app.add_option("--no-data-timeout", no_data_timeout_s,
                 "seconds without a glove record from the daemon that stop the calibration "
                 "(--daemon)")
      ->check(CLI::Range(0.5, 120.0))
      ->needs(dmn);
  app.add_flag("--no-handoff", no_handoff,
               "with --daemon: only save the file, do not ask the daemon to use it")
      ->needs(dmn);
  app.add_option("--sim-pose", sim_pose, "pose the mover moves in / the skipper skips");
  app.add_option("--sim-seed", sim_seed, "seed of the simulated glove and person");
  app.add_option("--sim-sensors", sim_sensors, "simulated glove sensor count")
      ->check(CLI::IsMember({18, 22}));
  app.add_option("--sim-reaction", sim_reaction_s,
                 "seconds the simulated person takes to start moving after hearing a pose")
      ->check(CLI::Range(0.0, 5.0));
  bool opposition_flag = false;
  bool no_opposition = false;
  double hand_length_m = 0.19;
  double hand_breadth_m = 0.085;
  auto* opp_on = app.add_flag(
      "--opposition", opposition_flag,
      "the opposition step even where it is not on by default (an 18-sensor glove, where it "
      "does not beat weighted); needs --method weighted");
  app.add_flag("--no-opposition", no_opposition,
               "skip the opposition step (by default on with --method weighted, a 22-sensor "
               "glove and a profile of seven or more poses: after the poses, the thumb tip on "
               "the index, middle and ring fingertips, about 13 s)")
      ->excludes(opp_on);
  app.add_option("--hand-length", hand_length_m,
                 "the user's hand, wrist crease to middle fingertip (m; --opposition)")
      ->check(CLI::Range(0.10, 0.30));
  app.add_option("--hand-breadth", hand_breadth_m,
                 "the user's hand across the knuckles (m; --opposition)")
      ->check(CLI::Range(0.05, 0.15));
  std::string sim_cues = "tones";
  app.add_option("--sim-cues", sim_cues,
                 "--speak with --simulate: the cues as tones (a sound card and aplay, as anyone "
                 "who hears espeak-ng has) or in words (no aplay)")
      ->check(CLI::IsMember({"tones", "words"}));
  std::string timing_log;
  app.add_option("--timing-log", timing_log,
                 "write each part the user waits through (what is said, the cues, the reaction "
                 "allowance, the captures) with its start and end in sample time, and the whole "
                 "run's length, to this file");
  app.add_flag("--speak", speak, "speak every prompt through espeak-ng");
  app.add_flag("--brief", brief, "a returning user's short run: pose names only, no instructions");
  app.add_option("--reaction", reaction_s,
                 "seconds after the hold cue has been heard before the capture window opens "
                 "(time to react and get still)")
      ->check(CLI::Range(0.0, 5.0));
  app.add_option("--rate", rate_wpm, "speech rate, words per minute")->check(CLI::Range(80, 450));
  app.add_option("--attempts", max_attempts, "tries per pose before giving up")
      ->check(CLI::Range(1, 10));
  app.add_option("--repeats", max_repeats, "rounds of repeating poses the solver names")
      ->check(CLI::Range(0, 10));
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;

  if (!plain_name(user)) {
    std::cerr << "hapticd-calibrate: --user '" << user << "': use letters, digits, _ - .\n";
    return kExitUsage;
  }
  if (device.empty() && simulate.empty() && !use_daemon) {
    std::cerr << "hapticd-calibrate: say where the glove is: --device PATH, --daemon or "
                 "--simulate USER\n";
    return kExitUsage;
  }

  calib::GloveProfile glove;
  calib::PoseProfile profile;
  calib::PoseProfile dflt;
  calib::PoseProfile vendor;
  try {
    glove = calib::load_glove_profile(config_dir + "/calibration/cyberglove.ini");
    const bool is_path =
        profile_arg.find('/') != std::string::npos || profile_arg.ends_with(".ini");
    profile = calib::load_pose_profile(is_path ? profile_arg
                                               : config_dir + "/poses/" + profile_arg + ".ini");
    dflt = calib::load_pose_profile(config_dir + "/poses/default-seven.ini");
    vendor = calib::load_pose_profile(config_dir + "/poses/vendor-two-pose.ini");
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calibrate: " << e.what() << "\n";
    return kExitUsage;
  }
  const auto method = *calib::method_from_name(method_arg);
  if (opposition_flag && method != calib::Method::kWeighted) {
    std::cerr << "hapticd-calibrate: --opposition refines the weighted method: give --method "
                 "weighted (the default)\n";
    return kExitUsage;
  }
  // --hand was checked against the two side names: the side's own hand model (opposition).
  const hand::Side side = hand::side_from_name(hand).value_or(hand::Side::kRight);
  const hand::HandGeometry geometry =
      hand::HandGeometry::from_hand_size(hand_length_m, hand_breadth_m, side);

  const calib_sim::PoseTruth truth({&dflt, &vendor});
  calibrate::SimSourceOptions so;
  so.seed = sim_seed;
  so.script = simulate == "mover"     ? calibrate::Script::kMover
              : simulate == "skipper" ? calibrate::Script::kSkipper
                                      : calibrate::Script::kCompliant;
  so.script_pose =
      !sim_pose.empty() ? sim_pose : (so.script == calibrate::Script::kSkipper ? "e1" : "b1");
  so.sim.sensor_count = sim_sensors;
  so.reaction_s = sim_reaction_s;
  so.geometry = geometry;
  if (!no_opposition && !simulate.empty()) {
    try {
      so.poser = std::make_shared<calib_sim::OppositionPoser>(
          hand::ConstraintSet::load(config_dir + "/hand/constraints.ini"), glove);
    } catch (const std::exception& e) {
      std::cerr << "hapticd-calibrate: " << e.what() << "\n";
      return kExitUsage;
    }
  }
  std::unique_ptr<calibrate::SampleSource> source;
  calibrate::DaemonSource* daemon = nullptr;
  try {
    if (!device.empty() || use_daemon) {
      const bool is_path =
          device_profile.find('/') != std::string::npos || device_profile.ends_with(".ini");
      const auto dp = drivers::load_glove_profile(
          is_path ? device_profile : config_dir + "/devices/" + device_profile + ".ini");
      if (use_daemon) {
        calibrate::DaemonSourceOptions d;
        d.domain_id = domain;
        d.dds_config = dds_config;
        d.security = daemon::dds::security_for_tool(security.keystore, security.enclave,
                                                    security.default_enclave);
        d.bits = dp.resolution_bits;
        d.connect_timeout_s = connect_timeout_s;
        d.no_data_timeout_s = no_data_timeout_s;
        d.side = side;
        std::unique_ptr<calibrate::DaemonSource> ds;
        try {
          ds = calibrate::make_daemon_source(d);
        } catch (const std::exception& e) {
          const std::string why = e.what();
          const bool ends = !why.empty() && (why.back() == '?' || why.back() == '.');
          std::cerr << "hapticd-calibrate: " << why << (ends ? " " : ". ")
                    << "Nothing was saved.\n";
          return kExitSource;
        }
        daemon = ds.get();
        source = std::move(ds);
      } else {
        source = calibrate::make_device_source(device, dp, side);
      }
    } else {
      source = calibrate::make_sim_source(so, glove, truth);
    }
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calibrate: " << e.what() << "\n";
    return kExitUsage;
  }

  if (out_path.empty()) out_path = calibrate::default_calibration_file(user, hand, *source);
  // The opposition step where it beats weighted (docs/CALIBRATION.md, "The opposition method"):
  // a 22-sensor glove, the weighted method, the seven poses as its prior. On an 18-sensor glove
  // it does not win, so it is off unless asked for.
  const bool opposition =
      opposition_flag || (!no_opposition && method == calib::Method::kWeighted &&
                          source->sensor_count() == 22 && profile.poses.size() >= 7);
  const bool no_touches_18 = !opposition && !no_opposition && source->sensor_count() == 18 &&
                             method == calib::Method::kWeighted && profile.poses.size() >= 7;

  calibrate::Prompter prompter(stdout);
  // The voice: a reader's time in text; with --speak, the rendered length for a simulated glove
  // (sample time runs ahead of the wall clock) and espeak-ng's own exit for a real one.
  std::unique_ptr<calibrate::Voice> voice;
  if (speak && !calibrate::espeak_runs("espeak-ng")) {
    prompter.line("Speech is not available (espeak-ng could not be run); continuing in text.");
    speak = false;
  }
  if (!speak) {
    voice = calibrate::make_reading_voice(rate_wpm);
  } else if (!simulate.empty()) {
    voice = calibrate::make_rendered_voice(rate_wpm, sim_cues == "tones");
  } else {
    voice = calibrate::make_playing_voice(rate_wpm);
  }
  const calib::CaptureSettings capture = glove.capture.scaled(source->bits());
  Pacing pacing;
  pacing.brief = brief;
  pacing.reaction_s = reaction_s;
  pacing.give_up_s = capture.timeout_s;
  Session session(*source, prompter, *voice, capture, pacing, max_attempts);
  session.glove_ = &glove;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> timing(nullptr, &std::fclose);
  if (!timing_log.empty()) {
    timing.reset(std::fopen(timing_log.c_str(), "w"));
    if (!timing) {
      std::cerr << "hapticd-calibrate: --timing-log " << timing_log << ": cannot write it\n";
      return kExitUsage;
    }
    session.set_timing_log(timing.get());
  }
  const int n = static_cast<int>(profile.poses.size());
  // A line after the glove reading is over (the hand-off, an error): printed, said, waited for.
  auto tell = [&](const std::string& line) {
    prompter.line(line);
    voice->say(line, session.now_ns());
    voice->finish();
  };
  try {
    const std::string hold_words =
        voice->plays_earcons() ? "at the rising tone" : "at \"hold still\"";
    const std::string done_words = voice->plays_earcons() ? "the bell" : "\"done\"";
    const std::string what =
        std::to_string(n) + " poses" + (opposition ? ", then 3 touches" : "") + ".";
    if (brief) {
      session.say("Calibrating " + user + "'s " + hand + " hand: " + what);
    } else {
      session.say("Calibrating " + user + "'s " + hand + " hand: " + what +
                  " Get into each pose as described; " + hold_words + ", keep still until " +
                  done_words + ".");
    }
    if (no_touches_18) {
      prompter.line(
          "No thumb-to-fingertip touches: on an 18-sensor glove they do not improve the "
          "calibration (--opposition does them anyway).");
    }
    std::vector<calib::PoseRaw> caps;
    auto do_pose = [&](const calib::Pose& pose, int index) {
      auto got = session.capture_pose(pose, index, n);
      if (!got) return false;
      std::erase_if(caps, [&](const calib::PoseRaw& c) { return c.pose == pose.id; });
      caps.push_back(*got);
      return true;
    };
    for (int i = 0; i < n; ++i) {
      if (!do_pose(profile.poses[static_cast<std::size_t>(i)], i + 1)) {
        session.say("Calibration stopped; nothing was saved.");
        return kExitFailed;
      }
    }
    auto res = calib::solve(profile, glove, caps, method, source->sensor_count(), source->bits());
    for (int round = 0; round < max_repeats && !res.ok(); ++round) {
      std::vector<std::string> again;
      for (const auto& is : res.issues) {
        if (std::find(again.begin(), again.end(), is.repeat_pose) == again.end()) {
          again.push_back(is.repeat_pose);
        }
      }
      // One sentence per pose to repeat: the first reason, and how many other sensors agree.
      for (const auto& id : again) {
        const calib::SolveIssue* first = nullptr;
        int n_pose = 0;
        for (const auto& is : res.issues) {
          if (is.repeat_pose != id) continue;
          if (first == nullptr) first = &is;
          ++n_pose;
        }
        std::string msg = first->message;
        if (n_pose > 1) {
          const std::string tail = ": repeat " + id;
          if (msg.ends_with(tail)) msg.resize(msg.size() - tail.size());
          msg += ", and " + std::to_string(n_pose - 1) + " other sensor" + (n_pose > 2 ? "s" : "") +
                 tail;
        }
        session.say(sentence(msg));
      }
      for (const auto& id : again) {
        const calib::Pose* pose = profile.find(id);
        int index = 1;
        for (int i = 0; i < n; ++i) {
          if (profile.poses[static_cast<std::size_t>(i)].id == id) index = i + 1;
        }
        if (pose == nullptr || !do_pose(*pose, index)) {
          session.say("Calibration stopped; nothing was saved.");
          return kExitFailed;
        }
      }
      res = calib::solve(profile, glove, caps, method, source->sensor_count(), source->bits());
    }
    if (!res.ok()) {
      for (const auto& is : res.issues)
        session.say(sentence(is.message));
      session.say("Calibration could not be completed; nothing was saved.");
      return kExitFailed;
    }
    if (opposition) {
      // The opposition step: contacts the poses do not give (docs/CALIBRATION.md). Not the
      // little finger: the hand model mostly cannot reach it, so that contact would mislead.
      // The opening sentence has given their count.
      session.say(brief ? "Now the touches." : "Now the touches, pad to pad.");
      const std::array<std::pair<const char*, hand::Finger>, 3> touches = {{
          {"index", hand::Finger::kIndex},
          {"middle", hand::Finger::kMiddle},
          {"ring", hand::Finger::kRing},
      }};
      std::vector<calib::OppositionRaw> contacts;
      for (std::size_t k = 0; k < touches.size(); ++k) {
        calib::Pose touch;
        touch.id = std::string("thumb-") + touches[k].first;
        touch.name = std::string(touches[k].first) + " fingertip";
        const auto got =
            session.capture_pose(touch, static_cast<int>(k) + 1, static_cast<int>(touches.size()),
                                 "Touch", std::string("Thumb to ") + touches[k].first + ".");
        if (!got) {
          session.say("Calibration stopped; nothing was saved.");
          return kExitFailed;
        }
        contacts.push_back({touches[k].second, got->raw});
      }
      auto refined = calib::solve_opposition(profile, glove, caps, contacts, geometry,
                                             source->sensor_count(), source->bits());
      if (refined.ok()) res = std::move(refined);
    }
    calib::Calibration& cal = res.calibration;
    cal.meta.user = user;
    cal.meta.hand = hand;
    cal.meta.glove = source->glove_id();
    cal.meta.created_utc = utc_now();
    std::filesystem::create_directories(std::filesystem::path(out_path).parent_path().empty()
                                            ? std::filesystem::path(".")
                                            : std::filesystem::path(out_path).parent_path());
    calib::save_calibration(out_path, cal);
    double worst = 0.0;
    std::size_t worst_i = 0;
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
      if (cal.residual_rad[i] > worst) {
        worst = cal.residual_rad[i];
        worst_i = i;
      }
    }
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "Calibration done in %.0f seconds. Largest fit residual %.1f degrees, %s.",
                  session.elapsed_s(), worst * 180.0 / 3.14159265358979323846,
                  glove.sensors[worst_i].say.c_str());
    // The residual, the time and the path are for the screen; the ear gets the fact that
    // matters to it, that the calibration is done and kept.
    session.say(buf, "Calibration saved.");
    session.log_end();
    prompter.line("Saved to " + out_path);
    const std::string link = source->link_report();
    if (!link.empty()) prompter.line(link);
    if (daemon == nullptr || no_handoff) return kExitOk;
    const auto h = daemon->hand_off(calib::format_calibration(cal), 5.0);
    if (!h.replied) {
      tell("hapticd did not answer " + h.command +
           " within 5 seconds; the file is saved: " + out_path);
      return kExitHandOff;
    }
    if (!h.ok) {
      tell("hapticd refused the new calibration: " + h.message);
      return kExitHandOff;
    }
    tell("hapticd switched to the new calibration: " + h.message);
    return kExitOk;
  } catch (const SourceError& e) {
    tell(std::string(daemon != nullptr ? "hapticd stopped sending glove data ("
                                       : "The glove stopped sending data (") +
         e.message + "). Nothing was saved.");
    return kExitSource;
  } catch (const std::exception& e) {
    tell(std::string("Calibration failed: ") + e.what() + ". Nothing was saved.");
    return kExitFailed;
  }
}
