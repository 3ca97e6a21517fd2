// hapticd-calibrate against the drivers' simulated glove on a pty (real time, real protocol).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "shell_output.hpp"

namespace {

using namespace hapticd;
namespace fs = std::filesystem;

std::string run(const std::string& args, int& status, const std::string& env = "") {
  auto r = hapticd::test::shell_output(env + " " + std::string(HAPTICD_BIN_DIR) +
                                       "/hapticd-calibrate " + args + " </dev/null 2>&1");
  status = r.status;
  return std::move(r.out);
}

sim::GloveSimConfig glove_config(std::uint64_t seed, bool right_hand) {
  sim::GloveSimConfig cfg;
  cfg.seed = seed;
  cfg.right_hand = right_hand;
  return cfg;
}

/// A flat hand on a simulated glove (seed `seed`) served on a pty, and a temporary folder named
/// after `tag`; the glove stopped and the folder removed at the end.
struct FlatHandOnAPty {
  FlatHandOnAPty(std::uint64_t seed, const std::string& tag, bool right_hand = true)
      : server(glove_config(seed, right_hand),
               std::make_shared<sim::ConstantMotion>(hand::SensorAngles{})),
        dir(fs::temp_directory_path() /
            ("hapticd_calibrate_" + tag + "_" + std::to_string(::getpid()))) {
    server.serve_pty();
    pty = server.pty_path();
    fs::create_directories(dir);
  }
  ~FlatHandOnAPty() {
    server.stop();
    fs::remove_all(dir);
  }
  FlatHandOnAPty(const FlatHandOnAPty&) = delete;
  FlatHandOnAPty& operator=(const FlatHandOnAPty&) = delete;

  sim::SimGloveServer server;
  fs::path dir;
  std::string pty;
};

TEST(CalibrateDevice, SerialGloveOnAPty) {
  FlatHandOnAPty glove(11, "dev");
  ASSERT_FALSE(glove.pty.empty());
  const std::string out_path = (glove.dir / "d.ini").string();
  int status = -1;
  const std::string out =
      run("--user d --device serial:" + glove.pty + " --glove-profile cyberglove2-22 --profile " +
              std::string(HAPTICD_SOURCE_DIR) + "/tests/calibration/data/one-pose.ini --out " +
              out_path,
          status);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("Pose 1 of 1, flat. Hand flat."), std::string::npos) << out;
  EXPECT_NE(out.find("Done."), std::string::npos);
  glove.server.stop();

  const calib::Calibration cal = calib::load_calibration(out_path);
  EXPECT_EQ(cal.sensor_count, 22);
  EXPECT_EQ(cal.meta.profile, "one-pose-test");
  // The flat hand's offsets: the calibrated flat hand reads 0 within the noise.
  auto model = sim::GloveSensorModel::random_glove(11, 22, 8);
  model.noise_counts = 0;
  std::mt19937_64 rng(1);
  hand::RawCounts raw{};
  model.sample(hand::SensorAngles{}, rng, raw);  // the flat hand the glove serves
  hand::SensorAngles angles{};
  cal.apply(raw, angles);
  for (hand::Sensor s :
       {hand::Sensor::kIndexMp, hand::Sensor::kMiddlePip, hand::Sensor::kLittleMp}) {
    EXPECT_NEAR(angles[static_cast<std::size_t>(s)], 0.0, 1.0 * 3.14159 / 180.0)
        << hand::sensor_name(s);
    EXPECT_EQ(cal.source[static_cast<std::size_t>(s)], calib::SensorSource::kFitted);
  }
}

/// A one-pose spoken calibration on a simulated glove (seed `seed`) with `espeak_script` as the
/// espeak-ng on PATH: its output, `status` its exit status.
std::string run_with_fake_espeak(std::uint64_t seed, const std::string& tag,
                                 const std::string& espeak_script, int& status) {
  const FlatHandOnAPty glove(seed, tag);
  fs::create_directories(glove.dir / "bin");
  const auto script = glove.dir / "bin" / "espeak-ng";
  std::ofstream(script) << espeak_script;
  fs::permissions(script, fs::perms::owner_all);
  return run("--user d --speak --device serial:" + glove.pty +
                 " --glove-profile cyberglove2-22 --profile " + std::string(HAPTICD_SOURCE_DIR) +
                 "/tests/calibration/data/one-pose.ini --out " + (glove.dir / "d.ini").string(),
             status, "PATH=" + (glove.dir / "bin").string() + ":/usr/bin:/bin");
}

// Speech on a real-time source is played by espeak-ng as its own process; one that complains
// like ALSA without a sound card is reported once and the run goes on in text (reading time).
TEST(CalibrateDevice, SpeechWithoutSoundIsSaidOnce) {
  int status = -1;
  const std::string out =
      run_with_fake_espeak(12, "devspeak",
                           "#!/bin/sh\n[ \"$1\" = --version ] && exit 0\n"
                           "echo 'ALSA lib pcm.c: Unknown PCM default' >&2\nexit 0\n",
                           status);
  EXPECT_EQ(status, 0) << out;
  const std::string notice = "Speech failed (espeak-ng could not play sound); continuing in text.";
  EXPECT_EQ(out.find(notice), out.rfind(notice)) << out;
  EXPECT_NE(out.find(notice), std::string::npos) << out;
  EXPECT_NE(out.find("Done."), std::string::npos) << out;
}

// A voice that never finishes does not hang the calibration: the line is given up after twice
// a reader's time and 3 s, said once, and the run goes on in text.
TEST(CalibrateDevice, SpeechThatHangsIsGivenUp) {
  int status = -1;
  const std::string out = run_with_fake_espeak(
      13, "devhang", "#!/bin/sh\n[ \"$1\" = --version ] && exit 0\nexec sleep 600\n", status);
  EXPECT_EQ(status, 0) << out;
  const std::string notice = "Speech failed (espeak-ng did not finish); continuing in text.";
  EXPECT_NE(out.find(notice), std::string::npos) << out;
  EXPECT_EQ(out.find(notice), out.rfind(notice)) << out;
  EXPECT_NE(out.find("Done."), std::string::npos) << out;
}

// --hand binds the glove: a left glove (its ?R answers left) calibrated with the default --hand
// right is refused at connect, the message naming what the glove said and --hand, and nothing is
// saved; with --hand left the file is a left hand's, under the per-user, per-side name.
TEST(CalibrateDevice, AGloveOfTheOtherHandIsRefusedAndALeftOneCalibratesAsLeft) {
  const FlatHandOnAPty glove(13, "side", false);
  ASSERT_FALSE(glove.pty.empty());
  const fs::path& dir = glove.dir;
  const std::string args = "--device serial:" + glove.pty +
                           " --glove-profile cyberglove2-22 --profile " +
                           std::string(HAPTICD_SOURCE_DIR) + "/tests/calibration/data/one-pose.ini";
  const std::string env = "XDG_CONFIG_HOME=" + dir.string();
  int status = -1;
  std::string out = run("--user d " + args, status, env);
  EXPECT_EQ(status, 3) << out;
  EXPECT_NE(out.find("glove ?R = 2: a left glove, bound as right (--hand right)"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("Nothing was saved"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "hapticd" / "calibration")) << out;

  out = run("--user d --hand left " + args, status, env);
  ASSERT_EQ(status, 0) << out;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir / "hapticd" / "calibration"))
    files.push_back(e.path());
  ASSERT_EQ(files.size(), 1u);
  EXPECT_TRUE(files[0].filename().string().starts_with("d-left-")) << files[0];
  EXPECT_EQ(calib::load_calibration(files[0].string()).meta.hand, "left");
}

TEST(CalibrateDevice, BadDeviceStringIsAUsageError) {
  int status = -1;
  const std::string out = run("--user d --device bogus:thing", status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("bogus:thing"), std::string::npos) << out;
}

TEST(CalibrateDevice, NoGloveIsReportedNotHung) {
  int status = -1;
  const std::string out = run("--user d --device serial:/nonexistent/tty", status);
  EXPECT_EQ(status, 3) << out;
  EXPECT_NE(out.find("The glove stopped sending data"), std::string::npos) << out;
  EXPECT_NE(out.find("Nothing was saved"), std::string::npos);
}

}  // namespace
