// hapticd-calibrate adjust: one sensor's gain and offset, tuned by ear (docs/CALIBRATION.md,
// "Adjusting one sensor by ear"). The tool says the joint's angle, rounded to a degree, as the
// user moves it (at most once a second, and only when it changed); the arrow keys step the gain
// (up/down) and the offset (left/right); `s` saves the calibration file atomically (the format
// and write of the guided steps), `q` quits without saving. The terminal is in raw mode (no
// echo, no line buffering) while the tool runs and is restored on every way out: return, error,
// SIGINT, SIGTERM, SIGHUP.
#include "adjust.hpp"

#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "exit_codes.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/hand_model/sensors.hpp"
#include "hapticd/tools/cli.hpp"
#include "prompter.hpp"
#include "sources.hpp"
#include "voice.hpp"

namespace hapticd::calibrate {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
/// One press of up multiplies the gain by this, one press of down divides by it.
constexpr double kGainStep = 1.02;
/// One press of right or left moves the offset by this many 8-bit counts (x16 on 12-bit), so
/// that the angle rises (right) or falls (left) by |gain| x step.
constexpr double kOffsetStepCounts = 1.0;
/// The angle is said at most this often (1 s of the wall clock, what the user hears: a simulated
/// glove that catches up after the process was held up must not say two angles at once).
constexpr std::uint64_t kSayEvery_ns = 1'000'000'000ULL;

// The terminal as it was, for the restorers (the signal handler may only use what it finds here).
struct termios g_saved {};
volatile std::sig_atomic_t g_raw = 0;

void restore_terminal() noexcept {
  if (g_raw != 0) {
    ::tcsetattr(STDIN_FILENO, TCSANOW, &g_saved);
    g_raw = 0;
  }
}

extern "C" void on_signal(int sig) {
  restore_terminal();  // tcsetattr is async-signal-safe
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

/// Raw mode for the lifetime of the object (when stdin is a terminal).
class RawTerminal {
 public:
  RawTerminal() {
    if (::isatty(STDIN_FILENO) == 0 || ::tcgetattr(STDIN_FILENO, &g_saved) != 0) return;
    struct termios raw = g_saved;
    raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);  // keys as pressed, not shown
    raw.c_cc[VMIN] = 0;
    raw.c_cc[VTIME] = 0;
    for (const int sig : {SIGINT, SIGTERM, SIGHUP})
      std::signal(sig, on_signal);
    if (::tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0) g_raw = 1;
  }
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;
  ~RawTerminal() { restore_terminal(); }
};

enum class Key : std::uint8_t { kNone, kUp, kDown, kLeft, kRight, kSave, kQuit };

/// Turns the bytes of stdin into keys: arrows as ESC [ A..D (or ESC O A..D), s and q.
class KeyReader {
 public:
  /// Feeds one byte; the key it completes, or kNone.
  Key feed(unsigned char c) {
    if (state_ == 1) {
      state_ = (c == '[' || c == 'O') ? 2 : 0;
      return Key::kNone;
    }
    if (state_ == 2) {
      state_ = 0;
      switch (c) {
        case 'A':
          return Key::kUp;
        case 'B':
          return Key::kDown;
        case 'C':
          return Key::kRight;
        case 'D':
          return Key::kLeft;
        default:
          return Key::kNone;
      }
    }
    if (c == 0x1b) {
      state_ = 1;
      return Key::kNone;
    }
    if (c == 's' || c == 'S') return Key::kSave;
    if (c == 'q' || c == 'Q') return Key::kQuit;
    return Key::kNone;
  }

 private:
  int state_ = 0;
};

/// The sensor named by --sensor, or by --finger and --joint; an error message otherwise.
std::optional<hand::Sensor> pick_sensor(const std::string& name, const std::string& finger,
                                        const std::string& joint, std::string& error) {
  std::string list;
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    list += (i == 0 ? "" : ", ") + std::string(hand::sensor_name(static_cast<hand::Sensor>(i)));
  }
  if (!name.empty()) {
    if (const auto s = hand::sensor_from_name(name)) return s;
    error = "--sensor " + name + ": no such sensor (one of " + list + ")";
    return std::nullopt;
  }
  if (const auto s = hand::sensor_from_name(finger + "_" + joint)) return s;
  if (joint == "abduction") {
    // The abduction sensor between this finger and the next one toward the thumb.
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
      const std::string n(hand::sensor_name(static_cast<hand::Sensor>(i)));
      if (n.starts_with(finger + "_") && n.ends_with("_abduction"))
        return static_cast<hand::Sensor>(i);
    }
  }
  error = "--finger " + finger + " --joint " + joint + ": no such sensor (one of " + list + ")";
  return std::nullopt;
}

}  // namespace

int run_adjust(int argc, char** argv) {
  std::vector<char*> args(argv + 1, argv + argc);  // "adjust" stands for the tool
  CLI::App app{"hapticd-calibrate adjust: one sensor's gain and offset, tuned by ear"};
  app.name("hapticd-calibrate adjust");
  std::string user;
  std::string hand = "right";
  std::string file;
  std::string sensor_arg;
  std::string finger;
  std::string joint;
  std::string config_dir = HAPTICD_DEFAULT_CONFIG_DIR;
  std::string device;
  std::string device_profile = "cyberglove2-22";
  std::string simulate;
  std::string sim_pose = "a1";
  std::uint64_t sim_seed = 1;
  int sim_sensors = 22;
  bool speak = false;
  int rate_wpm = 220;
  app.add_option("--user", user, "whose calibration (letters, digits, _ - .)")->required();
  app.add_option("--hand", hand, "right or left")->check(CLI::IsMember({"right", "left"}));
  app.add_option("--file", file,
                 "the calibration file (default: the guided tool's per-user file, "
                 "hapticd/calibration/<user>-<hand>-<glove>.ini under $XDG_CONFIG_HOME or "
                 "~/.config)");
  auto* sn = app.add_option("--sensor", sensor_arg, "the sensor to adjust, e.g. index_pip");
  auto* fg = app.add_option("--finger", finger, "thumb, index, middle, ring, little (with --joint)")
                 ->excludes(sn);
  auto* jt =
      app.add_option("--joint", joint, "mp, pip, dip, ip, rotation, abduction (with --finger)")
          ->excludes(sn);
  fg->needs(jt);
  jt->needs(fg);
  app.add_option("--config-dir", config_dir, "directory of hapticd's data files");
  auto* dev = app.add_option("--device", device,
                             "glove link: serial:/dev/ttyUSB0, usb:0403:6001, tcp:49500 or "
                             "tcp:ADDRESS:PORT");
  app.add_option("--glove-profile", device_profile,
                 "device profile: a name in <config>/devices or a path");
  auto* sim = app.add_option("--simulate", simulate, "a simulated glove and user: compliant")
                  ->check(CLI::IsMember({"compliant"}));
  dev->excludes(sim);
  app.add_option("--sim-pose", sim_pose, "the pose the simulated user holds (default a1)");
  app.add_option("--sim-seed", sim_seed, "seed of the simulated glove and person");
  app.add_option("--sim-sensors", sim_sensors, "simulated glove sensor count")
      ->check(CLI::IsMember({18, 22}));
  app.add_flag("--speak", speak, "say the angle through espeak-ng");
  app.add_option("--rate", rate_wpm, "speech rate, words per minute")->check(CLI::Range(80, 450));
  if (const auto rc = hapticd::tools::parse_args(app, static_cast<int>(args.size()), args.data()))
    return *rc;
  if (sensor_arg.empty() && finger.empty()) {
    std::cerr << "hapticd-calibrate adjust: say which sensor: --sensor NAME or --finger F "
                 "--joint J\n";
    return kExitUsage;
  }
  std::string err;
  const auto sensor = pick_sensor(sensor_arg, finger, joint, err);
  if (!sensor) {
    std::cerr << "hapticd-calibrate adjust: " << err << "\n";
    return kExitUsage;
  }
  if (device.empty() && simulate.empty()) {
    std::cerr << "hapticd-calibrate adjust: say where the glove is: --device PATH or --simulate "
                 "compliant\n";
    return kExitUsage;
  }
  if (!plain_name(user)) {
    std::cerr << "hapticd-calibrate adjust: --user '" << user << "': use letters, digits, _ - .\n";
    return kExitUsage;
  }

  std::unique_ptr<SampleSource> source;
  calib::GloveProfile glove;
  calib::Calibration cal;
  // What the simulated glove's hand refers to while it runs.
  calib::PoseProfile dflt;
  calib::PoseProfile vendor;
  std::unique_ptr<calib_sim::PoseTruth> truth;
  try {
    glove = calib::load_glove_profile(config_dir + "/calibration/cyberglove.ini");
    if (!device.empty()) {
      const bool is_path =
          device_profile.find('/') != std::string::npos || device_profile.ends_with(".ini");
      const auto dp = drivers::load_glove_profile(
          is_path ? device_profile : config_dir + "/devices/" + device_profile + ".ini");
      source =
          make_device_source(device, dp, hand::side_from_name(hand).value_or(hand::Side::kRight));
    } else {
      dflt = calib::load_pose_profile(config_dir + "/poses/default-seven.ini");
      vendor = calib::load_pose_profile(config_dir + "/poses/vendor-two-pose.ini");
      if (dflt.find(sim_pose) == nullptr) {
        std::cerr << "hapticd-calibrate adjust: --sim-pose " << sim_pose
                  << ": not a pose of default-seven\n";
        return kExitUsage;
      }
      SimSourceOptions so;
      so.seed = sim_seed;
      so.sim.sensor_count = sim_sensors;
      truth = std::make_unique<calib_sim::PoseTruth>(
          std::vector<const calib::PoseProfile*>{&dflt, &vendor});
      source = make_sim_source(so, glove, *truth);
    }
    if (file.empty()) file = default_calibration_file(user, hand, *source);
    cal = calib::load_calibration(file);
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calibrate adjust: " << e.what() << "\n";
    return kExitUsage;
  }
  const std::string name(hand::sensor_name(*sensor));
  if (cal.sensor_count != source->sensor_count() || cal.bits != source->bits()) {
    std::cerr << "hapticd-calibrate adjust: " << file << ": a calibration of a " << cal.sensor_count
              << "-sensor " << cal.bits << "-bit glove, but the glove has "
              << source->sensor_count() << " sensors, " << source->bits() << " bits\n";
    return kExitUsage;
  }
  const hand::SensorLayout* layout = hand::layout_for(cal.sensor_count);
  const int record_index = layout != nullptr ? layout->index_of(*sensor) : -1;
  if (record_index < 0) {
    std::cerr << "hapticd-calibrate adjust: --sensor " << name << ": an " << cal.sensor_count
              << "-sensor glove does not measure it\n";
    return kExitUsage;
  }

  Prompter prompter(stdout);
  std::unique_ptr<Voice> voice;
  if (speak && !espeak_runs("espeak-ng")) {
    prompter.line("Speech is not available (espeak-ng could not be run); continuing in text.");
    speak = false;
  }
  // The sample time of either source runs with the wall clock here (the simulated glove is paced
  // to it), so a spoken line is heard when espeak-ng exits.
  voice = speak ? make_playing_voice(rate_wpm) : make_reading_voice(rate_wpm);

  const auto i = static_cast<std::size_t>(*sensor);
  const double gain0 = cal.gain_rad_per_count[i];
  const double offset0 = cal.offset_counts[i];
  const double offset_step =
      kOffsetStepCounts * calib::GloveProfile::counts_scale(cal.bits) * (gain0 < 0 ? -1.0 : 1.0);
  int gain_steps = 0;    // ups minus downs
  int offset_steps = 0;  // rights minus lefts
  auto status = [&] {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s: gain %+d step%s (x%.4f), offset %+d step%s (%.2f counts)",
                  name.c_str(), gain_steps, std::abs(gain_steps) == 1 ? "" : "s",
                  cal.gain_rad_per_count[i] / gain0, offset_steps,
                  std::abs(offset_steps) == 1 ? "" : "s", cal.offset_counts[i]);
    return std::string(buf);
  };

  RawTerminal raw_mode;
  prompter.line("Adjusting " + name + " (" + glove.sensors[i].say + ") of " + file + ".");
  prompter.line(
      "Up/down: gain x or / 1.02; right/left: the angle up/down by one count; s: save; q: quit "
      "without saving.");
  KeyReader keys;
  bool changed = false;
  long said = std::numeric_limits<long>::min();
  std::uint64_t said_ns = 0;
  const bool paced = !simulate.empty();
  const auto wall0 = std::chrono::steady_clock::now();
  std::uint64_t t0_ns = 0;
  auto wall_now_ns = [&] {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::steady_clock::now() - wall0)
                                          .count()) +
           1;  // never 0, which means "not said yet"
  };
  try {
    RawSample s;
    std::string why;
    for (;;) {
      // Keys: waiting for them is the simulated glove's pacing (10 ms a sample, wall time).
      int timeout_ms = 0;
      if (paced && t0_ns != 0) {
        const auto wall_ns =
            static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                           std::chrono::steady_clock::now() - wall0)
                                           .count());
        const std::uint64_t due = s.t_ns + 10'000'000 - t0_ns;
        timeout_ms = due > wall_ns ? static_cast<int>((due - wall_ns) / 1'000'000) : 0;
      }
      struct pollfd pfd {
        STDIN_FILENO, POLLIN, 0
      };
      const int pr = ::poll(&pfd, 1, timeout_ms);
      if (pr > 0 && (pfd.revents & (POLLIN | POLLHUP)) != 0) {
        unsigned char buf[64];
        const ssize_t n = ::read(STDIN_FILENO, buf, sizeof buf);
        if (n == 0 && (pfd.revents & POLLIN) != 0) {
          prompter.line("Input closed; quit without saving.");
          voice->finish();
          return kExitFailed;
        }
        for (ssize_t k = 0; k < n; ++k) {
          const Key key = keys.feed(buf[k]);
          if (key == Key::kNone) continue;
          if (key == Key::kQuit) {
            prompter.line(changed ? "Quit; the changes were not saved." : "Quit; nothing changed.");
            voice->finish();
            return 0;
          }
          if (key == Key::kSave) {
            calib::Calibration out = cal;
            if (changed) out.source[i] = calib::SensorSource::kFitted;
            calib::save_calibration(file, out);
            prompter.line("Saved " + status() + " to " + file + ".");
            voice->say("Saved.", s.t_ns);
            continue;
          }
          if (key == Key::kUp) ++gain_steps;
          if (key == Key::kDown) --gain_steps;
          if (key == Key::kRight) ++offset_steps;
          if (key == Key::kLeft) --offset_steps;
          cal.gain_rad_per_count[i] = gain0 * std::pow(kGainStep, gain_steps);
          cal.offset_counts[i] = offset0 - offset_step * offset_steps;
          changed = true;
          prompter.line(status());
        }
      }
      if (!source->next(s, why)) {
        prompter.line("The glove stopped sending data (" + why + "). Nothing was saved.");
        return kExitSource;
      }
      if (t0_ns == 0) t0_ns = s.t_ns;
      const double deg =
          cal.angle(*sensor, static_cast<double>(s.raw[static_cast<std::size_t>(record_index)])) /
          kDeg;
      const long rounded = std::lround(deg);
      if (rounded != said && (said_ns == 0 || wall_now_ns() >= said_ns + kSayEvery_ns) &&
          !voice->busy(s.t_ns)) {
        const std::string words = std::to_string(rounded) + " degrees.";
        prompter.line(name + ": " + words);
        voice->say(words, s.t_ns);
        said = rounded;
        said_ns = wall_now_ns();
      }
      const std::string notice = voice->take_notice();
      if (!notice.empty()) prompter.line(notice);
      if (paced && s.t_ns == t0_ns && sim_pose != "a1") source->cue(sim_pose, Cue::kInstruction);
    }
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calibrate adjust: " << e.what() << "\n";
    return kExitFailed;
  }
}

}  // namespace hapticd::calibrate
