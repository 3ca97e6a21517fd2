// hapticd-calibrate as a blind user hears it, in real time: the simulated glove on a pty behind
// the real serial driver, speech by a stand-in espeak-ng that takes as long as the real voice
// (it renders the line with the real espeak-ng to a WAV file and sleeps for the audio's length,
// counted from its start, since a test machine has no sound card), and a simulated person who
// starts to move into a pose only `reaction` seconds after its instruction has been heard (the
// moment the stand-in finishes the line), taking 0.8 s to get there.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "test_files.hpp"
#include "wall_clock_motion.hpp"

namespace {

using namespace hapticd;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

using ListeningMotion = hapticd::test::WallClockMotion;
using hapticd::test::count_of;
using hapticd::test::read_file;

class CalibrateVoice : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::fresh_test_dir("hapticd_calibrate_voice");
    fs::create_directories(dir_ / "bin");
    heard_ = dir_ / "heard.txt";
    std::ofstream(heard_).close();
    // The stand-in espeak-ng: the real one renders; the line lasts as long as its audio, from
    // when the stand-in started (rendering included, as a real voice's start-up is); then it
    // writes what was heard.
    stand_in("espeak-ng",
             "[ \"$1\" = --version ] && exec /usr/bin/espeak-ng --version\n"
             "t0=$(date +%s.%N)\n"
             "last=''; for a in \"$@\"; do last=\"$a\"; done\n"
             "wav=$(mktemp --suffix=.wav)\n"
             "/usr/bin/espeak-ng -w \"$wav\" \"$@\" || exit 1\n"
             "bytes=$(stat -c %s \"$wav\"); rm -f \"$wav\"\n"
             "left=$(echo \"$t0 $(date +%s.%N) $bytes\" | "
             "awk '{d = ($3 - 44) / 44100 - ($2 - $1); if (d < 0) d = 0; "
             "printf \"%.3f\", d}')\n"
             "sleep \"$left\"\n" +
                 heard_line("said", "\"$last\""));
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// A stand-in aplay: none that works (no sound card: the cues are words), or one that plays a
  /// WAV file for its length and writes that it did.
  void aplay(bool plays) {
    if (!plays) {
      stand_in("aplay", "echo 'aplay: main: no soundcards found...' >&2\nexit 1\n");
      return;
    }
    stand_in("aplay",
             "f=''; for a in \"$@\"; do f=\"$a\"; done\n"
             "bytes=$(stat -c %s \"$f\")\n"
             "sleep $(echo $bytes | awk '{printf \"%.3f\", ($1 - 44) / 44100}')\n" +
                 heard_line("tone", "\"$(basename \"$f\")\""));
  }

  /// Writes the stand-in program `name` (a shell script, `script` after its #! line) into the
  /// folder the tool's PATH starts with.
  void stand_in(const std::string& name, const std::string& script) const {
    const auto p = dir_ / "bin" / name;
    std::ofstream(p) << "#!/bin/sh\n" << script;
    fs::permissions(p, fs::perms::owner_all);
  }
  /// A stand-in's last line: it writes "`what`<tab>`word`" (a shell word) to heard.txt.
  [[nodiscard]] std::string heard_line(const std::string& what, const std::string& word) const {
    return "printf '" + what + "\\t%s\\n' " + word + " >> '" + heard_.string() + "'\n";
  }

  struct Run {
    int status = -1;
    std::string out;
    double wall_s = 0.0;
    std::string heard;
    std::uint64_t glove_gap_ns = 0;  ///< the simulated glove's longest silence while streaming
  };

  /// The whole run: a glove on a pty, the person listening to the stand-in, the tool.
  Run run(const std::string& extra, double reaction_s) {
    std::vector<hand::SensorAngles> poses;
    for (const auto& k :
         sim::load_pose_keyframes(HAPTICD_CONFIG_DIR "/poses/default-seven.ini", 0.8, 3.0))
      poses.push_back(k.angles_rad);
    auto motion = std::make_shared<ListeningMotion>(0.8);
    // The person starts with a relaxed hand, not in a1: the first pose must be reached too.
    hand::SensorAngles relaxed{};
    for (auto& a : relaxed)
      a = 0.25;
    motion->go_to(relaxed, Clock::now() - std::chrono::seconds(10));
    sim::GloveSimConfig gc;
    gc.seed = 5;
    gc.sensor_count = 22;
    gc.realtime_priority = 60;  // streams like hardware on a loaded machine (best effort)
    sim::SimGloveServer server(gc, motion);
    const std::string link = (dir_ / "glove").string();
    server.serve_pty(link);

    // The person: each "Pose i ..." line, once heard, starts the move to pose i after the
    // reaction time.
    std::atomic<bool> stop{false};
    std::thread listener([&] {
      std::size_t seen = 0;
      const std::regex pose_line("^said\tPose ([0-9]+)[ ,]");
      while (!stop.load()) {
        const std::string all = read_file(heard_);
        std::size_t nl = 0;
        while ((nl = all.find('\n', seen)) != std::string::npos) {
          const std::string line = all.substr(seen, nl - seen);
          seen = nl + 1;
          std::smatch m;
          if (!std::regex_search(line, m, pose_line)) continue;
          const std::size_t i = std::stoul(m[1]);
          if (i >= 1 && i <= poses.size()) {
            motion->go_to(poses[i - 1],
                          Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(reaction_s)));
          }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    });

    out_path_ = (dir_ / "u.ini").string();
    const std::string cmd = "PATH=" + (dir_ / "bin").string() + ":/usr/bin:/bin " +
                            std::string(HAPTICD_BIN_DIR) + "/hapticd-calibrate --user u --device " +
                            "serial:" + link +
                            " --glove-profile cyberglove2-22 --speak --no-opposition --out " +
                            out_path_ + " " + extra + " </dev/null 2>&1";
    Run r;
    const auto t0 = Clock::now();
    FILE* p = ::popen(cmd.c_str(), "r");
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0)
      r.out.append(buf, n);
    const int rc = ::pclose(p);
    r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    stop.store(true);
    listener.join();
    r.glove_gap_ns = server.longest_record_gap_ns();
    server.stop();
    r.heard = read_file(heard_);
    return r;
  }

  void expect_every_pose_first_time(const Run& r) {
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_EQ(count_of(r.out, "Done."), 7) << r.out;
    EXPECT_EQ(count_of(r.out, "again"), 0) << r.out;
    EXPECT_EQ(count_of(r.out, "Speech"), 0) << r.out;  // no "Speech failed"
    // The glove session never mistook the tool for a stalled glove: a stall is allowed only where
    // the simulated glove itself fell silent for the stall window (cyberglove2-22: 5 periods of
    // 10 ms; less one period for where in a period the session looks), as a loaded VM can make
    // its thread (release suite, 2026-12-24: "1 reconnects, 1 stalls" in a run, 0 in reruns).
    constexpr std::uint64_t kStallWindowNs = 40'000'000;
    if (r.glove_gap_ns < kStallWindowNs) {
      EXPECT_NE(r.out.find(" 0 reconnects, 0 stalls."), std::string::npos)
          << "the glove's longest silence was " << r.glove_gap_ns / 1000 << " us\n"
          << r.out;
    } else {
      std::printf("the simulated glove fell silent for %.1f ms: a stall verdict is the glove's\n",
                  static_cast<double>(r.glove_gap_ns) * 1e-6);
    }
    EXPECT_NE(r.out.find("Saved to " + out_path_), std::string::npos) << r.out;
    const calib::Calibration cal = calib::load_calibration(out_path_);
    EXPECT_EQ(cal.sensor_count, 22);
    EXPECT_EQ(cal.meta.profile, "default-seven");
  }

  fs::path dir_;
  fs::path heard_;
  std::string out_path_;
};

// A first-time user who starts to move a whole second after each instruction has been heard:
// every pose on the first try, in under 80 s with every line spoken at its real length.
TEST_F(CalibrateVoice, FirstTimeUserReactingAfterOneSecond) {
  aplay(false);  // no sound card: the cues are said in words
  const Run r = run("", 1.0);
  expect_every_pose_first_time(r);
  EXPECT_LT(r.wall_s, 80.0) << r.out;
  // What was heard, in order, for pose 3: the spec's words, then the cue in words, then "Done.".
  EXPECT_NE(r.heard.find("said\tPose 3 of 7, thumb bent. Hand flat. Bend your thumb as far as "
                         "it goes, tip toward the base of the little finger.\nsaid\tHold still."
                         "\nsaid\tDone.\nsaid\tPose 4 of 7,"),
            std::string::npos)
      << r.heard;
  EXPECT_EQ(count_of(r.heard, "tone\t"), 0);
  std::cout << "first-time run: " << r.wall_s << " s wall\n";
}

// A returning user with --brief: the pose names only, the cues as tones through a working
// player; under 50 s at the slowest reaction.
TEST_F(CalibrateVoice, ReturningUserBriefWithTones) {
  aplay(true);
  const Run r = run("--brief", 1.0);
  expect_every_pose_first_time(r);
  EXPECT_LT(r.wall_s, 50.0) << r.out;
  EXPECT_NE(r.heard.find("said\tPose 2, fist.\ntone\thold.wav\ntone\tcaptured.wav\nsaid\tPose 3, "
                         "thumb bent.\n"),
            std::string::npos)
      << r.heard;
  EXPECT_EQ(count_of(r.heard, "Hand flat"), 0) << r.heard;  // no instructions
  EXPECT_EQ(count_of(r.heard, "said\tHold still."), 0) << r.heard;
  std::cout << "brief run: " << r.wall_s << " s wall\n";
}

}  // namespace
