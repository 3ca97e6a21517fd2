// End-to-end: hapticd-calibrate with the simulated glove played by scripted users.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "calib_sim.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "shell_output.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using namespace hapticd;
constexpr double kDeg = std::numbers::pi / 180.0;

using ToolRun = hapticd::test::ShellRun;
using hapticd::test::count_of;
using hapticd::test::read_file;

ToolRun calibrate(const std::string& args, const std::string& env = "") {
  return hapticd::test::shell_output(env + " " + std::string(HAPTICD_BIN_DIR) +
                                     "/hapticd-calibrate " + args + " </dev/null 2>&1");
}

// A usage error: hapticd-calibrate with `args` exits 2, its message naming `named`.
void expect_usage_error(const std::string& args, const std::string& named) {
  const ToolRun r = calibrate(args);
  EXPECT_EQ(r.status, 2) << args << "\n" << r.out;
  EXPECT_NE(r.out.find(named), std::string::npos) << args << "\n" << r.out;
}

fs::path temp_dir() {
  return hapticd::test::fresh_test_dir("hapticd_calibrate");
}

// hapticd-calibrate with `args`, saving (--out) to a file `name` in a fresh folder of the test's.
struct SavedRun {
  ToolRun run;
  std::string path;  ///< the file it saves to
};
SavedRun calibrate_to(const std::string& name, const std::string& args) {
  const std::string path = (temp_dir() / name).string();
  return {calibrate(args + " --out " + path), path};
}

// A pose asked again: the output says `reason`, then gives the pose's `prompt` again (twice in
// all).
void expect_asked_again(const std::string& out, const std::string& reason,
                        const std::string& prompt) {
  EXPECT_NE(out.find(reason + "\n" + prompt), std::string::npos) << out;
  EXPECT_EQ(count_of(out, prompt), 2);
}

double seconds_taken(const std::string& out) {
  std::smatch m;
  if (!std::regex_search(out, m, std::regex("Calibration done in ([0-9]+) seconds"))) return 1e9;
  return std::stod(m[1]);
}

// RMS error (degrees) of a calibration against the hidden glove of the simulated user, over
// random feasible poses, noise-free, the 20 calibrated sensors.
double rms_error_deg(const calib::Calibration& cal, std::uint64_t seed) {
  const auto glove =
      calib::load_glove_profile(std::string(HAPTICD_CONFIG_DIR) + "/calibration/cyberglove.ini");
  auto model = sim::GloveSensorModel::random_glove(seed, 22, 8);
  model.noise_counts = 0;
  calib_sim::FeasibleSampler sampler(
      hand::ConstraintSet::load(std::string(HAPTICD_CONFIG_DIR) + "/hand/constraints.ini"), glove);
  std::mt19937_64 rng(42);
  double ss = 0.0;
  int n = 0;
  hand::SensorAngles truth{};
  hand::SensorAngles out{};
  hand::RawCounts raw{};
  for (int k = 0; k < 300; ++k) {
    sampler.sample(rng, truth);
    model.sample(truth, rng, raw);
    cal.apply(raw, out);
    for (std::size_t i = 0; i < 20; ++i) {
      const double e = (out[i] - truth[i]) / kDeg;
      ss += e * e;
      ++n;
    }
  }
  return std::sqrt(ss / n);
}

// In text, each line takes a reader's time (words x 60 / rate): under 80 s, as a spoken run.
TEST(Calibrate, CompliantUserFinishesUnder80SecondsWithAnAccurateFile) {
  const auto [r, path] = calibrate_to(
      "alice.ini", "--user alice --hand left --simulate compliant --sim-seed 7 --no-opposition");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_LT(seconds_taken(r.out), 77.0) << r.out;  // the closing line, 2.2 s, follows
  EXPECT_EQ(count_of(r.out, "Done."), 7) << r.out;
  EXPECT_EQ(count_of(r.out, "again"), 0) << r.out;
  for (int i = 1; i <= 7; ++i) {
    EXPECT_EQ(count_of(r.out, "Pose " + std::to_string(i) + " of 7, "), 1) << r.out;
  }
  // The words of the profile, the count-in and the progress, as plain lines (not a terminal).
  EXPECT_NE(r.out.find("Pose 2 of 7, fist. Clench your fingers in a fist"), std::string::npos);
  // The spec's words for c1 (calibration spec section 4), then the cue, then the measurement.
  EXPECT_NE(r.out.find("Pose 3 of 7, thumb bent. Hand flat. Bend your thumb as far as it goes, "
                       "tip toward the base of the little finger.\nHold still.\nmeasuring 0%\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(count_of(r.out, "measuring 100%"), 7);
  EXPECT_EQ(r.out.find('\r'), std::string::npos);
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos);
  EXPECT_EQ(r.out.find('\a'), std::string::npos);
  EXPECT_NE(r.out.find("Saved to " + path), std::string::npos);

  const calib::Calibration cal = calib::load_calibration(path);
  EXPECT_EQ(cal.meta.user, "alice");
  EXPECT_EQ(cal.meta.hand, "left");
  EXPECT_EQ(cal.meta.glove, "sim-7");
  EXPECT_EQ(cal.meta.profile, "default-seven");
  EXPECT_EQ(cal.meta.method, "weighted");
  EXPECT_EQ(cal.sensor_count, 22);
  const double err = rms_error_deg(cal, 7);
  EXPECT_LT(err, 5.0);
  // And it is far better than the factory defaults on the same glove.
  const auto glove =
      calib::load_glove_profile(std::string(HAPTICD_CONFIG_DIR) + "/calibration/cyberglove.ini");
  EXPECT_LT(err, 0.5 * rms_error_deg(glove.factory(22, 8), 7));
}

// --opposition: after the seven poses, the thumb tip on three fingertips, each prompted, cued and
// captured like a pose; the file is the opposition method's, under 20 s more than without, and
// its thumb no worse than the weighted one on the same person.
TEST(Calibrate, OppositionStepAddsThreeTouchesUnder20SecondsAndSavesTheOppositionMethod) {
  const auto dir = temp_dir();
  const auto plain = (dir / "w.ini").string();
  const auto opp = (dir / "o.ini").string();
  const ToolRun w =
      calibrate("--user w --simulate compliant --sim-seed 7 --no-opposition --out " + plain);
  const ToolRun o =
      calibrate("--user o --simulate compliant --sim-seed 7 --opposition --out " + opp);
  ASSERT_EQ(w.status, 0) << w.out;
  ASSERT_EQ(o.status, 0) << o.out;
  // A touch's prompt is short: the opening sentence has said what a touch is.
  EXPECT_EQ(count_of(o.out, "7 poses, then 3 touches."), 1) << o.out;
  EXPECT_EQ(count_of(o.out, "Now the touches, pad to pad."), 1) << o.out;
  for (const char* f : {"index", "middle", "ring"}) {
    EXPECT_EQ(count_of(o.out, std::string("\nThumb to ") + f + ".\nHold still.\n"), 1) << o.out;
  }
  EXPECT_EQ(count_of(o.out, "Touch "), 0) << o.out;
  EXPECT_EQ(count_of(o.out, "Done."), 10) << o.out;
  EXPECT_EQ(count_of(o.out, "again"), 0) << o.out;
  EXPECT_LT(seconds_taken(o.out) - seconds_taken(w.out), 20.0) << o.out;
  EXPECT_GT(seconds_taken(o.out) - seconds_taken(w.out), 8.0) << o.out;
  const calib::Calibration cw = calib::load_calibration(plain);
  const calib::Calibration co = calib::load_calibration(opp);
  EXPECT_EQ(co.meta.method, "opposition");
  EXPECT_NE(co.gain_rad_per_count, cw.gain_rad_per_count);
  EXPECT_LT(rms_error_deg(co, 7), 5.0);
  // Only with the weighted method.
  expect_usage_error("--user o --simulate compliant --opposition --method two-point",
                     "--method weighted");
}

// The mover fidgets through the whole capture window of the fist's first try: stillness never
// comes, and the user is told, in words, what kept moving.
TEST(Calibrate, MoverIsAskedToRepeatThePoseWithTheReason) {
  const auto [r, path] =
      calibrate_to("m.ini", "--user m --simulate mover --sim-pose b1 --no-opposition");
  ASSERT_EQ(r.status, 0) << r.out;
  expect_asked_again(r.out,
                     "Your hand did not keep still within 10 seconds: the index finger's "
                     "knuckle kept moving. Let's do this pose again.",
                     "Pose 2 of 7, fist.");
  EXPECT_EQ(count_of(r.out, "Pose 3 of 7, "), 1);
  EXPECT_EQ(count_of(r.out, "Done."), 7);
  EXPECT_NO_THROW((void)calib::load_calibration(path));
}

TEST(Calibrate, SkipperGetsTheSensorThatDidNotMoveAndRepeatsThatPose) {
  const auto [r, path] = calibrate_to(
      "s.ini", "--user s --simulate skipper --sim-pose e1 --sim-seed 3 --no-opposition");
  ASSERT_EQ(r.status, 0) << r.out;
  expect_asked_again(r.out,
                     "The thumb's turn under the palm did not move between d1 and e1: repeat e1.",
                     "Pose 5 of 7, thumb rotated.");
  const calib::Calibration cal = calib::load_calibration(path);
  EXPECT_LT(rms_error_deg(cal, 3), 5.0);
}

TEST(Calibrate, SkipperWithoutRepeatsSavesNothingAndKeepsTheOldFile) {
  const auto dir = temp_dir();
  const auto path = (dir / "s.ini").string();
  std::ofstream(path) << "old\n";
  const ToolRun r =
      calibrate("--user s --simulate skipper --sim-pose c1 --repeats 0 --out " + path);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("from where pose c1 puts it: repeat c1."), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nothing was saved"), std::string::npos);
  EXPECT_EQ(read_file(path), "old\n");
}

TEST(Calibrate, SpeechUnavailableIsSaidOnceAndTextGoesOn) {
  const auto dir = temp_dir();
  const ToolRun r = calibrate(
      "--user b --simulate compliant --speak --no-opposition --out " + (dir / "b.ini").string(),
      "PATH=/nonexistent");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(count_of(r.out, "Speech is not available"), 1) << r.out;
  EXPECT_EQ(r.out.rfind("Speech is not available", 0), 0u);  // the first thing said
  EXPECT_EQ(count_of(r.out, "Done."), 7);
}

// A stand-in espeak-ng on PATH: logs what it is asked to say, then renders it with the real one
// (a simulated glove runs in sample time: each line lasts its rendered length), or writes no
// sound at all.
std::string fake_espeak(const fs::path& dir, bool renders) {
  const auto bin = dir / "bin";
  fs::create_directories(bin);
  const auto script = bin / "espeak-ng";
  std::ofstream(script) << "#!/bin/sh\n"
                           "[ \"$1\" = --version ] && exit 0\n"
                           "printf '%s\\n' \"$*\" >> '" +
                               (dir / "spoken.txt").string() + "'\n" +
                               (renders ? "exec /usr/bin/espeak-ng \"$@\"\n" : "exit 0\n");
  fs::permissions(script, fs::perms::owner_all);
  return "PATH=" + bin.string() + ":/usr/bin:/bin";
}

TEST(Calibrate, SpeakSpeaksEveryPrompt) {
  const auto dir = temp_dir();
  const ToolRun r = calibrate(
      "--user b --simulate compliant --speak --sim-cues words --no-opposition --rate 200 --out " +
          (dir / "b.ini").string(),
      fake_espeak(dir, true));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(count_of(r.out, "Speech"), 0) << r.out;
  const std::string spoken = read_file(dir / "spoken.txt");
  EXPECT_NE(spoken.find("-s 200 -w "), std::string::npos) << spoken;
  EXPECT_NE(spoken.find(".wav -- Pose 2 of 7, fist. Clench your fingers"), std::string::npos)
      << spoken;
  EXPECT_EQ(count_of(spoken, "-- Done."), 7);
  EXPECT_EQ(count_of(spoken, "-- Hold still."), 7);
}

TEST(Calibrate, SpeechThatRendersNothingIsSaidOnce) {
  const auto dir = temp_dir();
  const ToolRun r = calibrate(
      "--user b --simulate compliant --speak --no-opposition --out " + (dir / "b.ini").string(),
      fake_espeak(dir, false));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(count_of(r.out, "Speech failed (espeak-ng rendered no sound); continuing in text."), 1)
      << r.out;
  EXPECT_EQ(count_of(r.out, "Done."), 7);
}

// The reaction-time sweep, where it costs least: the simulated glove in sample time, every line
// as long as the real espeak-ng renders it, a person who starts to move 0.2 to 1.0 s after each
// instruction has been heard. Every pose on the first try, and the whole run (in sample time,
// which is the user's time) under 80 s; --brief under 50 s at the slowest.
TEST(Calibrate, EveryReactionTimeFromAFifthToOneSecondPassesFirstTimeAtTheRealVoiceLength) {
  const auto dir = temp_dir();
  for (const char* reaction : {"0.2", "0.4", "0.6", "0.8", "1.0"}) {
    const ToolRun r =
        calibrate("--user r --simulate compliant --speak --no-opposition --sim-reaction " +
                  std::string(reaction) + " --out " + (dir / "r.ini").string());
    ASSERT_EQ(r.status, 0) << reaction << "\n" << r.out;
    EXPECT_EQ(count_of(r.out, "Speech"), 0) << r.out;  // rendered by espeak-ng, not estimated
    EXPECT_EQ(count_of(r.out, "Done."), 7) << reaction << "\n" << r.out;
    EXPECT_EQ(count_of(r.out, "again"), 0) << reaction << "\n" << r.out;
    // "Calibration done in N seconds, and saved." (2.2 s) follows N: the whole run is N + 2.2.
    EXPECT_LT(seconds_taken(r.out), 77.0) << reaction << "\n" << r.out;
  }
  const ToolRun b = calibrate(
      "--user r --simulate compliant --speak --no-opposition --brief --sim-reaction 1.0 "
      "--out " +
      (dir / "b.ini").string());
  ASSERT_EQ(b.status, 0) << b.out;
  EXPECT_EQ(count_of(b.out, "Done."), 7) << b.out;
  EXPECT_EQ(count_of(b.out, "again"), 0) << b.out;
  EXPECT_EQ(count_of(b.out, "Pose 3, thumb bent.\n"), 1) << b.out;
  EXPECT_EQ(count_of(b.out, "Bend your thumb"), 0) << b.out;
  EXPECT_LT(seconds_taken(b.out), 47.0) << b.out;
}

// One part of the run as the tool's --timing-log gives it (sample time from the first sample).
struct TimedPart {
  double start_s = 0.0;
  double end_s = 0.0;
  std::string kind;  // say, cue, allow, capture
  std::string what;
};

// Reads a --timing-log: the parts, and the last line's whole-run length into total_s.
std::vector<TimedPart> read_timing_log(const fs::path& path, double& total_s) {
  std::vector<TimedPart> parts;
  total_s = -1.0;
  std::istringstream in(read_file(path));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::size_t at = 0;
    for (std::size_t tab = 0; (tab = line.find('\t', at)) != std::string::npos; at = tab + 1)
      f.push_back(line.substr(at, tab - at));
    f.push_back(line.substr(at));
    if (f.size() == 3 && f[1] == "end" && f[2] == "total") {
      total_s = std::stod(f[0]);
    } else if (f.size() == 4) {
      parts.push_back({std::stod(f[0]), std::stod(f[1]), f[2], f[3]});
    } else {
      ADD_FAILURE() << path << ": not a timing line: '" << line << "'";
    }
  }
  return parts;
}

// The bound: the guided tool's whole run, seven poses and the three touches (on by default
// on a 22-sensor glove), under 80 s for the compliant simulated user, every prompt spoken. The
// time is the tool's own, in sample time: each part of its --timing-log (what is said at the
// length espeak-ng renders it, the tones, the reaction allowances, the captures) begins where the
// one before ended, from 0 to the closing line's end, so their sum is the whole run.
TEST(Calibrate, WholeRunWithTheTouchesIsUnder80SecondsAndEveryPromptIsSpoken) {
  const auto dir = temp_dir();
  const auto log = dir / "timing.tsv";
  const ToolRun r = calibrate("--user al --simulate compliant --sim-seed 7 --speak --timing-log " +
                                  log.string() + " --out " + (dir / "al.ini").string(),
                              fake_espeak(dir, true));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(count_of(r.out, "Speech"), 0) << r.out;  // rendered by espeak-ng, not estimated
  EXPECT_EQ(count_of(r.out, "again"), 0) << r.out;
  EXPECT_EQ(count_of(r.out, "repeat"), 0) << r.out;
  EXPECT_EQ(calib::load_calibration(dir / "al.ini").meta.method, "opposition");
  double total_s = -1.0;
  const auto parts = read_timing_log(log, total_s);
  ASSERT_FALSE(parts.empty());
  EXPECT_DOUBLE_EQ(parts.front().start_s, 0.0);
  for (std::size_t i = 1; i < parts.size(); ++i) {
    EXPECT_NEAR(parts[i].start_s, parts[i - 1].end_s, 0.0105) << parts[i].what;  // one sample
    EXPECT_GE(parts[i].end_s, parts[i].start_s) << parts[i].what;
  }
  EXPECT_NEAR(total_s, parts.back().end_s, 1e-9);
  EXPECT_LT(total_s, 80.0) << read_file(log);
  EXPECT_GT(total_s, 60.0) << read_file(log);  // ten captures and their prompts do take time
  // Ten captures held, each after its prompt, its hold tone and its allowance.
  int held = 0;
  int tones = 0;
  const std::string spoken = read_file(dir / "spoken.txt");
  for (const auto& p : parts) {
    if (p.kind == "capture" && p.what.ends_with(" held")) ++held;
    if (p.kind == "cue") {
      EXPECT_TRUE(p.what == "(hold tone)" || p.what == "(captured tone)") << p.what;
      ++tones;
    }
    // Every line of the log that was said went to espeak-ng, word for word.
    if (p.kind == "say") {
      EXPECT_NE(spoken.find("-- " + p.what + "\n"), std::string::npos) << p.what;
    }
  }
  EXPECT_EQ(held, 10);
  EXPECT_EQ(tones, 20);
  // The hand starts flat, in a1: a hand that has not moved gets the whole reaction allowance
  // (1.0 s) before its stillness window counts, as the guided tool always did.
  const auto a1 = std::find_if(parts.begin(), parts.end(),
                               [](const TimedPart& p) { return p.kind == "allow"; });
  ASSERT_NE(a1, parts.end());
  EXPECT_EQ(a1->what, "a1");
  EXPECT_NEAR(a1->end_s - a1->start_s, 1.0, 0.0105);
  EXPECT_GE(std::next(a1)->end_s - std::next(a1)->start_s, 1.5 - 0.0105);  // window + stretch
  for (const char* line :
       {"Pose 1 of 7, flat.", "Pose 7 of 7, cupped.", "Now the touches, pad to pad.",
        "Thumb to index.", "Thumb to middle.", "Thumb to ring.", "Calibration saved."}) {
    EXPECT_NE(spoken.find(std::string("-- ") + line), std::string::npos) << line << "\n" << spoken;
  }
  std::cout << "whole guided run with the touches: " << total_s << " s (sample time)\n";
}

// Opposition on where it beats weighted: by default on a 22-sensor glove with the weighted method
// and the seven poses; off on an 18-sensor glove (said on screen), with another method, or with
// --no-opposition; --opposition still asks for it where it is off.
TEST(Calibrate, OppositionIsOnByDefaultOnTwentyTwoSensorsAndOffOnEighteen) {
  const auto dir = temp_dir();
  auto run = [&](const std::string& extra, const std::string& name) {
    const ToolRun r = calibrate("--user d --simulate compliant --sim-seed 2 " + extra + " --out " +
                                (dir / name).string());
    EXPECT_EQ(r.status, 0) << extra << "\n" << r.out;
    return std::pair{r, r.status == 0 ? calib::load_calibration(dir / name) : calib::Calibration{}};
  };
  const auto [d22, c22] = run("", "d22.ini");
  EXPECT_EQ(c22.meta.method, "opposition");
  EXPECT_EQ(count_of(d22.out, "7 poses, then 3 touches."), 1) << d22.out;
  EXPECT_EQ(count_of(d22.out, "\nThumb to ring.\n"), 1) << d22.out;
  EXPECT_EQ(count_of(d22.out, "Done."), 10) << d22.out;

  const auto [n22, cn22] = run("--no-opposition", "n22.ini");
  EXPECT_EQ(cn22.meta.method, "weighted");
  EXPECT_EQ(count_of(n22.out, "touches"), 0) << n22.out;
  EXPECT_EQ(count_of(n22.out, "Thumb to"), 0) << n22.out;
  EXPECT_EQ(count_of(n22.out, "Done."), 7) << n22.out;

  const auto [d18, c18] = run("--sim-sensors 18", "d18.ini");
  EXPECT_EQ(c18.meta.method, "weighted");
  EXPECT_EQ(c18.sensor_count, 18);
  EXPECT_EQ(count_of(d18.out,
                     "No thumb-to-fingertip touches: on an 18-sensor glove they do not "
                     "improve the calibration (--opposition does them anyway)."),
            1)
      << d18.out;
  EXPECT_EQ(count_of(d18.out, "Thumb to"), 0) << d18.out;

  const auto [o18, co18] = run("--sim-sensors 18 --opposition", "o18.ini");
  EXPECT_EQ(co18.meta.method, "opposition");
  EXPECT_EQ(count_of(o18.out, "\nThumb to index.\n"), 1) << o18.out;
  EXPECT_EQ(count_of(o18.out, "No thumb-to-fingertip"), 0) << o18.out;

  const auto [ls, cls] = run("--method least-squares", "ls.ini");
  EXPECT_EQ(cls.meta.method, "least-squares");
  EXPECT_EQ(count_of(ls.out, "Thumb to"), 0) << ls.out;

  expect_usage_error("--user d --simulate compliant --opposition --no-opposition",
                     "--no-opposition");
}

TEST(Calibrate, EighteenSensorGloveAndOtherProfiles) {
  const auto dir = temp_dir();
  const auto p18 = (dir / "e.ini").string();
  ToolRun r =
      calibrate("--user e --simulate compliant --sim-sensors 18 --method two-point --out " + p18);
  ASSERT_EQ(r.status, 0) << r.out;
  const auto c18 = calib::load_calibration(p18);
  EXPECT_EQ(c18.sensor_count, 18);
  EXPECT_EQ(c18.meta.method, "two-point");
  const auto pv = (dir / "v.ini").string();
  r = calibrate("--user v --simulate compliant --profile vendor-two-pose --out " + pv);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(count_of(r.out, "Done."), 2);
  EXPECT_EQ(calib::load_calibration(pv).meta.profile, "vendor-two-pose");
}

TEST(Calibrate, BadArguments) {
  EXPECT_NE(calibrate("--simulate compliant").status, 0);  // no --user
  EXPECT_EQ(calibrate("--user 'a b' --simulate compliant").status, 2);
  EXPECT_EQ(calibrate("--user a").status, 2);  // no source
  expect_usage_error("--user a --simulate compliant --profile /nonexistent.ini",
                     "/nonexistent.ini");
}

}  // namespace
