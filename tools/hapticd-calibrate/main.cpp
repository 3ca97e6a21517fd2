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
//
// This file is the command line and the set-up (profiles, the source, the voice); the run itself
// is walkthrough.cpp's, one pose at a time session.cpp's, the import and export subcommands
// import_export.cpp's and `adjust` adjust.cpp's.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <iostream>
#include <memory>
#include <string>

#include "adjust.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/calibration/solver.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/dds_security.hpp"
#include "import_export.hpp"
#include "prompter.hpp"
#include "session.hpp"
#include "sources.hpp"
#include "voice.hpp"
#include "walkthrough.hpp"

namespace {

using namespace hapticd;
using namespace hapticd::calibrate;

/// The command line of a calibration run (add_options says what each is).
struct Options {
  std::string user;
  std::string hand = "right";
  std::string profile = "default-seven";
  std::string method = "weighted";
  std::string out_path;
  std::string config_dir = HAPTICD_DEFAULT_CONFIG_DIR;
  std::string device;
  std::string device_profile = "cyberglove2-22";
  std::string simulate;
  bool use_daemon = false;
  std::uint32_t domain = 0;
  std::string dds_config;
  tools::DdsSecurityOptions security{"", "", "/hapticd/operator"};
  bool no_handoff = false;
  double connect_timeout_s = 5.0;
  double no_data_timeout_s = 5.0;
  std::string sim_pose;
  std::uint64_t sim_seed = 1;
  int sim_sensors = 22;
  double sim_reaction_s = 0.3;
  std::string sim_cues = "tones";
  bool opposition = false;
  bool no_opposition = false;
  double hand_length_m = 0.19;
  double hand_breadth_m = 0.085;
  std::string timing_log;
  bool speak = false;
  bool brief = false;
  double reaction_s = 1.0;
  int rate_wpm = 220;
  int max_attempts = 3;
  int max_repeats = 2;
};

/// Where the glove's samples come from: a device, the daemon, or a simulated glove and person.
void add_source_options(CLI::App& app, Options& o) {
  auto* dev = app.add_option("--device", o.device,
                             "glove link: serial:/dev/ttyUSB0, usb:0403:6001, tcp:49500 or "
                             "tcp:ADDRESS:PORT");
  app.add_option("--glove-profile", o.device_profile,
                 "device profile: a name in <config>/devices (cyberglove2-22, cyberglove2-18, "
                 "cyberglove3-22, ...) or a path; with --daemon, the daemon's glove.profile "
                 "(for the record resolution)");
  auto* sim = app.add_option("--simulate", o.simulate,
                             "simulated glove and user: compliant, mover or skipper")
                  ->check(CLI::IsMember({"compliant", "mover", "skipper"}));
  dev->excludes(sim);
  auto* dmn = app.add_flag("--daemon", o.use_daemon,
                           "take the glove's raw records from the running hapticd over DDS and "
                           "hand it the new calibration");
  dmn->excludes(dev)->excludes(sim);
  app.add_option("--domain", o.domain, "hapticd's DDS domain id (--daemon)")
      ->check(CLI::Range(0, 232))
      ->needs(dmn);
  app.add_option("--dds-config", o.dds_config,
                 "Cyclone DDS config file (--daemon; default: $CYCLONEDDS_URI)")
      ->needs(dmn);
  tools::add_dds_security_options(app, o.security);
  app.add_option("--connect-timeout", o.connect_timeout_s,
                 "seconds to wait for the daemon's first glove record (--daemon)")
      ->check(CLI::Range(0.1, 120.0))
      ->needs(dmn);
  app.add_option("--no-data-timeout", o.no_data_timeout_s,
                 "seconds without a glove record from the daemon that stop the calibration "
                 "(--daemon)")
      ->check(CLI::Range(0.5, 120.0))
      ->needs(dmn);
  app.add_flag("--no-handoff", o.no_handoff,
               "with --daemon: only save the file, do not ask the daemon to use it")
      ->needs(dmn);
  app.add_option("--sim-pose", o.sim_pose, "pose the mover moves in / the skipper skips");
  app.add_option("--sim-seed", o.sim_seed, "seed of the simulated glove and person");
  app.add_option("--sim-sensors", o.sim_sensors, "simulated glove sensor count")
      ->check(CLI::IsMember({18, 22}));
  app.add_option("--sim-reaction", o.sim_reaction_s,
                 "seconds the simulated person takes to start moving after hearing a pose")
      ->check(CLI::Range(0.0, 5.0));
  app.add_option("--sim-cues", o.sim_cues,
                 "--speak with --simulate: the cues as tones (a sound card and aplay, as anyone "
                 "who hears espeak-ng has) or in words (no aplay)")
      ->check(CLI::IsMember({"tones", "words"}));
}

/// Whose calibration, by which method, the opposition step, and how the run sounds.
void add_run_options(CLI::App& app, Options& o) {
  app.add_option("--user", o.user, "who is calibrating (letters, digits, _ - .)")->required();
  app.add_option("--hand", o.hand, "right or left")->check(CLI::IsMember({"right", "left"}));
  app.add_option("--profile", o.profile,
                 "pose profile: a name in <config>/poses (default-seven, paper-strict, "
                 "vendor-two-pose) or a path");
  app.add_option("--method", o.method, "weighted, least-squares or two-point")
      ->check(CLI::IsMember({"weighted", "least-squares", "two-point"}));
  app.add_option("--out", o.out_path,
                 "calibration file to write (default: $XDG_CONFIG_HOME or ~/.config, "
                 "hapticd/calibration/<user>-<hand>-<glove>.ini)");
  app.add_option("--config-dir", o.config_dir, "directory of hapticd's data files");
  auto* opp_on = app.add_flag(
      "--opposition", o.opposition,
      "the opposition step even where it is not on by default (an 18-sensor glove, where it "
      "does not beat weighted); needs --method weighted");
  app.add_flag("--no-opposition", o.no_opposition,
               "skip the opposition step (by default on with --method weighted, a 22-sensor "
               "glove and a profile of seven or more poses: after the poses, the thumb tip on "
               "the index, middle and ring fingertips, about 13 s)")
      ->excludes(opp_on);
  app.add_option("--hand-length", o.hand_length_m,
                 "the user's hand, wrist crease to middle fingertip (m; --opposition)")
      ->check(CLI::Range(0.10, 0.30));
  app.add_option("--hand-breadth", o.hand_breadth_m,
                 "the user's hand across the knuckles (m; --opposition)")
      ->check(CLI::Range(0.05, 0.15));
  app.add_option("--timing-log", o.timing_log,
                 "write each part the user waits through (what is said, the cues, the reaction "
                 "allowance, the captures) with its start and end in sample time, and the whole "
                 "run's length, to this file");
  app.add_flag("--speak", o.speak, "speak every prompt through espeak-ng");
  app.add_flag("--brief", o.brief,
               "a returning user's short run: pose names only, no instructions");
  app.add_option("--reaction", o.reaction_s,
                 "seconds after the hold cue has been heard before the capture window opens "
                 "(time to react and get still)")
      ->check(CLI::Range(0.0, 5.0));
  app.add_option("--rate", o.rate_wpm, "speech rate, words per minute")->check(CLI::Range(80, 450));
  app.add_option("--attempts", o.max_attempts, "tries per pose before giving up")
      ->check(CLI::Range(1, 10));
  app.add_option("--repeats", o.max_repeats, "rounds of repeating poses the solver names")
      ->check(CLI::Range(0, 10));
}

/// The profiles a run reads: the glove's sensors, the poses to do, and the two the simulated
/// person knows the angles of.
struct Profiles {
  calib::GloveProfile glove;
  calib::PoseProfile poses;
  calib::PoseProfile dflt;
  calib::PoseProfile vendor;
};

/// `name` as a file under <config>/`folder`, unless it is a path already.
std::string data_file(const std::string& name, const std::string& config_dir,
                      const std::string& folder) {
  const bool is_path = name.find('/') != std::string::npos || name.ends_with(".ini");
  return is_path ? name : config_dir + "/" + folder + "/" + name + ".ini";
}

/// Throws naming the file and what is wrong in it.
Profiles load_profiles(const Options& o) {
  Profiles p;
  p.glove = calib::load_glove_profile(o.config_dir + "/calibration/cyberglove.ini");
  p.poses = calib::load_pose_profile(data_file(o.profile, o.config_dir, "poses"));
  p.dflt = calib::load_pose_profile(o.config_dir + "/poses/default-seven.ini");
  p.vendor = calib::load_pose_profile(o.config_dir + "/poses/vendor-two-pose.ini");
  return p;
}

/// The simulated glove and person of --simulate. Throws when the opposition poser's
/// constraints do not load.
SimSourceOptions sim_options(const Options& o, const Profiles& p,
                             const hand::HandGeometry& geometry) {
  SimSourceOptions so;
  so.seed = o.sim_seed;
  so.script = o.simulate == "mover"     ? Script::kMover
              : o.simulate == "skipper" ? Script::kSkipper
                                        : Script::kCompliant;
  so.script_pose = !o.sim_pose.empty() ? o.sim_pose : (so.script == Script::kSkipper ? "e1" : "b1");
  so.sim.sensor_count = o.sim_sensors;
  so.reaction_s = o.sim_reaction_s;
  so.geometry = geometry;
  if (!o.no_opposition && !o.simulate.empty()) {
    so.poser = std::make_shared<calib_sim::OppositionPoser>(
        hand::ConstraintSet::load(o.config_dir + "/hand/constraints.ini"), p.glove);
  }
  return so;
}

/// The glove device of --device, or the daemon of --daemon (`daemon` then points at it): the
/// device profile loaded for them. Throws on a bad profile or device string; a daemon that
/// cannot be reached throws DaemonUnreachable.
struct DaemonUnreachable {
  std::string why;
};
std::unique_ptr<SampleSource> make_link_source(const Options& o, hand::Side side,
                                               DaemonSource*& daemon) {
  const auto dp = drivers::load_glove_profile(data_file(o.device_profile, o.config_dir, "devices"));
  if (!o.use_daemon) return make_device_source(o.device, dp, side);
  DaemonSourceOptions d;
  d.domain_id = o.domain;
  d.dds_config = o.dds_config;
  d.security = daemon::dds::security_for_tool(o.security.keystore, o.security.enclave,
                                              o.security.default_enclave);
  d.bits = dp.resolution_bits;
  d.connect_timeout_s = o.connect_timeout_s;
  d.no_data_timeout_s = o.no_data_timeout_s;
  d.side = side;
  std::unique_ptr<DaemonSource> ds;
  try {
    ds = make_daemon_source(d);
  } catch (const std::exception& e) {
    throw DaemonUnreachable{e.what()};
  }
  daemon = ds.get();
  return ds;
}

/// The voice: a reader's time in text; with --speak, the rendered length for a simulated glove
/// (sample time runs ahead of the wall clock) and espeak-ng's own exit for a real one. Without
/// espeak-ng, says so and goes on in text.
std::unique_ptr<Voice> make_voice(const Options& o, Prompter& prompter) {
  bool speak = o.speak;
  if (speak && !espeak_runs("espeak-ng")) {
    prompter.line("Speech is not available (espeak-ng could not be run); continuing in text.");
    speak = false;
  }
  if (!speak) return make_reading_voice(o.rate_wpm);
  if (!o.simulate.empty()) return make_rendered_voice(o.rate_wpm, o.sim_cues == "tones");
  return make_playing_voice(o.rate_wpm);
}

/// What the run is of, from the options and the source: the opposition step where it beats
/// weighted (docs/CALIBRATION.md, "The opposition method"): a 22-sensor glove, the weighted
/// method, the seven poses as its prior. On an 18-sensor glove it does not win, so it is off
/// unless asked for.
RunSettings run_settings(const Options& o, const Profiles& p, const SampleSource& source,
                         calib::Method method, const hand::HandGeometry& geometry) {
  RunSettings run;
  run.user = o.user;
  run.hand = o.hand;
  run.out_path = o.out_path.empty() ? default_calibration_file(o.user, o.hand, source) : o.out_path;
  run.method = method;
  run.geometry = geometry;
  run.brief = o.brief;
  const bool seven_weighted = method == calib::Method::kWeighted && p.poses.poses.size() >= 7;
  run.opposition =
      o.opposition || (!o.no_opposition && seven_weighted && source.sensor_count() == 22);
  run.no_touches_18 =
      !run.opposition && !o.no_opposition && source.sensor_count() == 18 && seven_weighted;
  run.hand_off = !o.no_handoff;
  run.max_repeats = o.max_repeats;
  return run;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "adjust") return run_adjust(argc, argv);
  if (argc >= 2 && (std::string(argv[1]) == "import" || std::string(argv[1]) == "export")) {
    return run_import_export(argc, argv);
  }
  CLI::App app{"hapticd-calibrate: guided glove calibration, by ear"};
  Options o;
  add_run_options(app, o);
  add_source_options(app, o);
  if (const auto rc = tools::parse_args(app, argc, argv)) return *rc;

  if (!plain_name(o.user)) {
    std::cerr << "hapticd-calibrate: --user '" << o.user << "': use letters, digits, _ - .\n";
    return kExitUsage;
  }
  if (o.device.empty() && o.simulate.empty() && !o.use_daemon) {
    std::cerr << "hapticd-calibrate: say where the glove is: --device PATH, --daemon or "
                 "--simulate USER\n";
    return kExitUsage;
  }
  Profiles profiles;
  try {
    profiles = load_profiles(o);
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calibrate: " << e.what() << "\n";
    return kExitUsage;
  }
  const auto method = *calib::method_from_name(o.method);
  if (o.opposition && method != calib::Method::kWeighted) {
    std::cerr << "hapticd-calibrate: --opposition refines the weighted method: give --method "
                 "weighted (the default)\n";
    return kExitUsage;
  }
  // --hand was checked against the two side names: the side's own hand model (opposition).
  const hand::Side side = hand::side_from_name(o.hand).value_or(hand::Side::kRight);
  const hand::HandGeometry geometry =
      hand::HandGeometry::from_hand_size(o.hand_length_m, o.hand_breadth_m, side);

  const calib_sim::PoseTruth truth({&profiles.dflt, &profiles.vendor});
  std::unique_ptr<SampleSource> source;
  DaemonSource* daemon = nullptr;
  try {
    source = o.simulate.empty()
                 ? make_link_source(o, side, daemon)
                 : make_sim_source(sim_options(o, profiles, geometry), profiles.glove, truth);
  } catch (const DaemonUnreachable& e) {
    const bool ends = !e.why.empty() && (e.why.back() == '?' || e.why.back() == '.');
    std::cerr << "hapticd-calibrate: " << e.why << (ends ? " " : ". ") << "Nothing was saved.\n";
    return kExitSource;
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calibrate: " << e.what() << "\n";
    return kExitUsage;
  }

  const RunSettings run = run_settings(o, profiles, *source, method, geometry);
  Prompter prompter(stdout);
  const std::unique_ptr<Voice> voice = make_voice(o, prompter);
  const calib::CaptureSettings capture = profiles.glove.capture.scaled(source->bits());
  Pacing pacing;
  pacing.brief = o.brief;
  pacing.reaction_s = o.reaction_s;
  pacing.give_up_s = capture.timeout_s;
  Session session(*source, prompter, *voice, profiles.glove, capture, pacing, o.max_attempts);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> timing(nullptr, &std::fclose);
  if (!o.timing_log.empty()) {
    timing.reset(std::fopen(o.timing_log.c_str(), "w"));
    if (!timing) {
      std::cerr << "hapticd-calibrate: --timing-log " << o.timing_log << ": cannot write it\n";
      return kExitUsage;
    }
    session.set_timing_log(timing.get());
  }
  return Walkthrough(run, profiles.poses, profiles.glove, *source, daemon, session, prompter,
                     *voice)
      .run();
}
