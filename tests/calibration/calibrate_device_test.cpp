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

TEST(CalibrateDevice, SerialGloveOnAPty) {
  hand::SensorAngles pose{};  // a flat hand
  sim::GloveSimConfig cfg;
  cfg.seed = 11;
  sim::SimGloveServer server(cfg, std::make_shared<sim::ConstantMotion>(pose));
  server.serve_pty();
  const std::string pty = server.pty_path();
  ASSERT_FALSE(pty.empty());

  const auto dir =
      fs::temp_directory_path() / ("hapticd_calibrate_dev_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string out_path = (dir / "d.ini").string();
  int status = -1;
  const std::string out =
      run("--user d --device serial:" + pty + " --glove-profile cyberglove2-22 --profile " +
              std::string(HAPTICD_SOURCE_DIR) + "/tests/calibration/data/one-pose.ini --out " +
              out_path,
          status);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("Pose 1 of 1, flat. Hand flat."), std::string::npos) << out;
  EXPECT_NE(out.find("Done."), std::string::npos);
  server.stop();

  const calib::Calibration cal = calib::load_calibration(out_path);
  EXPECT_EQ(cal.sensor_count, 22);
  EXPECT_EQ(cal.meta.profile, "one-pose-test");
  // The flat hand's offsets: the calibrated flat hand reads 0 within the noise.
  auto model = sim::GloveSensorModel::random_glove(11, 22, 8);
  model.noise_counts = 0;
  std::mt19937_64 rng(1);
  hand::RawCounts raw{};
  model.sample(pose, rng, raw);
  hand::SensorAngles angles{};
  cal.apply(raw, angles);
  for (hand::Sensor s :
       {hand::Sensor::kIndexMp, hand::Sensor::kMiddlePip, hand::Sensor::kLittleMp}) {
    EXPECT_NEAR(angles[static_cast<std::size_t>(s)], 0.0, 1.0 * 3.14159 / 180.0)
        << hand::sensor_name(s);
    EXPECT_EQ(cal.source[static_cast<std::size_t>(s)], calib::SensorSource::kFitted);
  }
  fs::remove_all(dir);
}

/// A one-pose spoken calibration on a simulated glove (seed `seed`) with `espeak_script` as the
/// espeak-ng on PATH: its output, `status` its exit status.
std::string run_with_fake_espeak(std::uint64_t seed, const std::string& tag,
                                 const std::string& espeak_script, int& status) {
  hand::SensorAngles pose{};
  sim::GloveSimConfig cfg;
  cfg.seed = seed;
  sim::SimGloveServer server(cfg, std::make_shared<sim::ConstantMotion>(pose));
  server.serve_pty();
  const auto dir =
      fs::temp_directory_path() / ("hapticd_calibrate_" + tag + "_" + std::to_string(::getpid()));
  fs::create_directories(dir / "bin");
  const auto script = dir / "bin" / "espeak-ng";
  std::ofstream(script) << espeak_script;
  fs::permissions(script, fs::perms::owner_all);
  std::string out =
      run("--user d --speak --device serial:" + server.pty_path() +
              " --glove-profile cyberglove2-22 --profile " + std::string(HAPTICD_SOURCE_DIR) +
              "/tests/calibration/data/one-pose.ini --out " + (dir / "d.ini").string(),
          status, "PATH=" + (dir / "bin").string() + ":/usr/bin:/bin");
  server.stop();
  fs::remove_all(dir);
  return out;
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
  hand::SensorAngles pose{};  // a flat hand
  sim::GloveSimConfig cfg;
  cfg.seed = 13;
  cfg.right_hand = false;
  sim::SimGloveServer server(cfg, std::make_shared<sim::ConstantMotion>(pose));
  server.serve_pty();
  const std::string pty = server.pty_path();
  ASSERT_FALSE(pty.empty());
  const auto dir =
      fs::temp_directory_path() / ("hapticd_calibrate_side_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string args = "--device serial:" + pty + " --glove-profile cyberglove2-22 --profile " +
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
  server.stop();
  fs::remove_all(dir);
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
