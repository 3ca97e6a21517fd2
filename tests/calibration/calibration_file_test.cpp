#include "hapticd/calibration/calibration_file.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "hapticd/calibration/profiles.hpp"
#include "test_files.hpp"

namespace {

using namespace hapticd::calib;
using hapticd::hand::Sensor;
namespace fs = std::filesystem;
using hapticd::test::read_file;

constexpr double kDeg = std::numbers::pi / 180.0;
const std::string kConfig = HAPTICD_CONFIG_DIR;
const std::string kData = std::string(HAPTICD_SOURCE_DIR) + "/tests/calibration/data";

GloveProfile glove() {
  return load_glove_profile(kConfig + "/calibration/cyberglove.ini");
}

Calibration sample(int count, double bump = 0.0) {
  Calibration c = glove().factory(count, 8);
  for (std::size_t i = 0; i < 22; ++i) {
    c.gain_rad_per_count[i] *= 1.0 + 0.01 * static_cast<double>(i) + bump;
    c.offset_counts[i] += 0.37 * static_cast<double>(i);
    c.residual_rad[i] = 0.001 * static_cast<double>(i);
    c.source[i] = i % 3 == 0 ? SensorSource::kDefault : SensorSource::kFitted;
  }
  c.meta = {"alice", "right", "CG-22-0042", "default-seven", "weighted", "2026-12-14T04:30:00Z"};
  return c;
}

fs::path temp_dir() {
  return hapticd::test::fresh_test_dir("hapticd_calfile");
}

void expect_same(const Calibration& a, const Calibration& b) {
  EXPECT_EQ(a.sensor_count, b.sensor_count);
  EXPECT_EQ(a.bits, b.bits);
  const auto* layout = hapticd::hand::layout_for(a.sensor_count);
  for (int i = 0; i < layout->count; ++i) {
    const auto s = static_cast<std::size_t>(layout->order[static_cast<std::size_t>(i)]);
    EXPECT_EQ(a.gain_rad_per_count[s], b.gain_rad_per_count[s]) << s;
    EXPECT_EQ(a.offset_counts[s], b.offset_counts[s]) << s;
    EXPECT_NEAR(a.residual_rad[s], b.residual_rad[s], 0.001 * kDeg) << s;
    EXPECT_EQ(a.source[s], b.source[s]) << s;
  }
  EXPECT_EQ(a.meta.user, b.meta.user);
  EXPECT_EQ(a.meta.hand, b.meta.hand);
  EXPECT_EQ(a.meta.glove, b.meta.glove);
  EXPECT_EQ(a.meta.profile, b.meta.profile);
  EXPECT_EQ(a.meta.method, b.meta.method);
  EXPECT_EQ(a.meta.created_utc, b.meta.created_utc);
}

TEST(CalibrationFile, RoundTripsExactly22And18) {
  for (int count : {22, 18}) {
    const auto dir = temp_dir();
    const Calibration c = sample(count);
    save_calibration((dir / "alice.ini").string(), c);
    const Calibration back = load_calibration((dir / "alice.ini").string());
    expect_same(c, back);
    // Nothing but the file is left behind.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 1);
  }
}

TEST(CalibrationFile, EveryTruncationIsRejectedWhole) {
  const std::string text = format_calibration(sample(22));
  ASSERT_NO_THROW((void)parse_calibration(text, "c.ini"));
  for (std::size_t n = 0; n < text.size(); ++n) {
    EXPECT_THROW((void)parse_calibration(text.substr(0, n), "c.ini"), std::runtime_error) << n;
  }
}

std::string error_of(const std::string& text) {
  return hapticd::test::error_of([&] { (void)parse_calibration(text, "c.ini"); });
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto p = text.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return text.replace(p, from.size(), to);
}

TEST(CalibrationFile, HostileFilesAreRejectedWithFileLineKey) {
  const std::string good = format_calibration(sample(22));
  const auto line_of = [&](const std::string& needle) {
    const auto p = good.find(needle);
    return std::to_string(1 + std::count(good.begin(), good.begin() + static_cast<long>(p), '\n'));
  };
  // A NaN gain.
  {
    const auto p = good.find("gain_rad_per_count = ");
    const auto e = good.find('\n', p);
    std::string t = good;
    t.replace(p, e - p, "gain_rad_per_count = nan");
    EXPECT_EQ(error_of(t),
              "c.ini:" + line_of("gain_rad_per_count = ") +
                  ": key 'sensor.thumb_rotation.gain_rad_per_count' = 'nan': not a finite number");
  }
  EXPECT_EQ(error_of(replaced(good, "hand = right", "hand = both")),
            "c.ini:" + line_of("hand = right") +
                ": key 'calibration.hand' = 'both': expected right or left");
  EXPECT_EQ(error_of(replaced(good, "sensor_count = 22", "sensor_count = 20")),
            "c.ini:" + line_of("sensor_count = 22") +
                ": key 'calibration.sensor_count' = '20': expected 18 or 22");
  EXPECT_EQ(error_of(replaced(good, "source = fitted", "source = magic")).substr(0, 6), "c.ini:");
  EXPECT_NE(error_of(replaced(good, "[sensor.ring_pip]", "[sensor.ring_pipe]"))
                .find("missing section [sensor.ring_pip]"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(good, "[sensor.ring_pip]", "[sensor.ring_pip]\nextra = 1"))
                .find("unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(good, "format = 1", "format = 2")).find("key 'calibration.format'"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(good, "[end]\n", "[end]\nx = 1\n")).find("no keys allowed"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(good, "offset_counts = ", "offset_counts = 1e9 #")).find("offset"),
            std::string::npos);
  EXPECT_NE(error_of(good + "[more]\n").find("final [end]"), std::string::npos);
  EXPECT_NE(error_of(std::string(2 << 20, 'x')).find("larger than"), std::string::npos);
  EXPECT_EQ(error_of("\x7f\x45\x4c\x46\n").substr(0, 8), "c.ini:1:");
  // An 18-sensor file may not carry DIP sensors, and a 22-sensor one must have them all.
  const std::string g18 = format_calibration(sample(18));
  EXPECT_NE(error_of(replaced(g18, "[end]",
                              "[sensor.index_dip]\ngain_rad_per_count = 0.01\n"
                              "offset_counts = 1\nresidual_deg = 0\nsource = fitted\n[end]"))
                .find("[sensor.index_dip]: unknown section"),
            std::string::npos);
  EXPECT_NE(
      error_of(replaced(good, "sensor_count = 22", "sensor_count = 18")).find("unknown section"),
      std::string::npos);
  EXPECT_NE(
      error_of(replaced(g18, "sensor_count = 18", "sensor_count = 22")).find("missing section"),
      std::string::npos);
}

TEST(CalibrationFile, RefusesToWriteWhatItCouldNotRead) {
  Calibration c = sample(22);
  c.gain_rad_per_count[3] = std::nan("");
  EXPECT_THROW(format_calibration(c), std::invalid_argument);
  c = sample(22);
  c.meta.user = "bad\nname";
  EXPECT_THROW(format_calibration(c), std::invalid_argument);
  c = sample(22);
  c.meta.hand = "";
  EXPECT_THROW(format_calibration(c), std::invalid_argument);
  const auto dir = temp_dir();
  EXPECT_THROW(save_calibration((dir / "missing" / "x.ini").string(), sample(22)),
               std::runtime_error);
}

TEST(CalibrationFile, WriterKilledMidWriteLeavesTheOldFileIntact) {
  const auto dir = temp_dir();
  const std::string path = (dir / "alice.ini").string();
  const Calibration old_cal = sample(22);
  save_calibration(path, old_cal);
  const std::string old_text = read_file(path);

  int pipe_fd[2];
  ASSERT_EQ(::pipe(pipe_fd), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(pipe_fd[0]);
    struct Ctx {
      int fd;
    } ctx{pipe_fd[1]};
    AtomicWriteHooks hooks;
    hooks.ctx = &ctx;
    hooks.after_partial_write = [](void* p) {
      const char b = 'w';
      (void)!::write(static_cast<Ctx*>(p)->fd, &b, 1);
      for (;;)
        ::pause();  // half the new file is written: wait to be killed
    };
    try {
      write_file_atomically(path, format_calibration(sample(22, 0.5)), &hooks);
    } catch (...) {
    }
    ::_exit(3);
  }
  ::close(pipe_fd[1]);
  char b = 0;
  ASSERT_EQ(::read(pipe_fd[0], &b, 1), 1);  // the child is mid-write
  ::close(pipe_fd[0]);
  // The half-written temporary file exists beside the target.
  int temps = 0;
  for (const auto& e : fs::directory_iterator(dir))
    temps += e.path().filename().string().find(".tmp.") != std::string::npos;
  EXPECT_EQ(temps, 1);
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGKILL);

  EXPECT_EQ(read_file(path), old_text);
  expect_same(load_calibration(path), old_cal);
  // A later save replaces it whole.
  const Calibration new_cal = sample(22, 0.5);
  save_calibration(path, new_cal);
  expect_same(load_calibration(path), new_cal);
}

TEST(Import, ShadowFlowFitsALinePerJoint) {
  const Calibration c = import_shadow_yaml(kData + "/shadow-flow.yaml", glove());
  EXPECT_EQ(c.meta.method, "import-shadow");
  const auto tr = static_cast<std::size_t>(Sensor::kThumbRotation);
  // (raw - 1)/254 = 0.2 -> 0 deg, 0.5 -> 30 deg.
  const double r0 = 1.0 + 254.0 * 0.2;
  const double r1 = 1.0 + 254.0 * 0.5;
  EXPECT_NEAR(c.angle(Sensor::kThumbRotation, r0), 0.0, 1e-12);
  EXPECT_NEAR(c.angle(Sensor::kThumbRotation, r1), 30.0 * kDeg, 1e-12);
  EXPECT_EQ(c.source[tr], SensorSource::kFitted);
  EXPECT_NEAR(c.residual_rad[tr], 0.0, 1e-12);
  // Three collinear points: exact; three non-collinear: a residual.
  EXPECT_NEAR(c.angle(Sensor::kIndexMp, 1.0 + 254.0 * 0.75), 90.0 * kDeg, 1e-12);
  EXPECT_GT(c.residual_rad[static_cast<std::size_t>(Sensor::kIndexPip)], 0.5 * kDeg);
  // Decreasing points give a negative gain, kept as the file says.
  EXPECT_LT(c.gain_rad_per_count[static_cast<std::size_t>(Sensor::kLittleRingAbduction)], 0.0);
  // Joints not listed keep the factory defaults.
  EXPECT_EQ(c.source[static_cast<std::size_t>(Sensor::kRingPip)], SensorSource::kDefault);
}

TEST(Import, ShadowBlockForm) {
  const Calibration c = import_shadow_yaml(kData + "/shadow-block.yaml", glove());
  EXPECT_NEAR(c.angle(Sensor::kMiddleMp, 1.0 + 254.0 * 0.8), 90.0 * kDeg, 1e-12);
  EXPECT_NEAR(c.angle(Sensor::kWristYaw, 1.0 + 254.0 * 0.5), 0.0, 1e-12);
  EXPECT_EQ(c.source[static_cast<std::size_t>(Sensor::kIndexMp)], SensorSource::kDefault);
}

std::string import_error(const std::string& text, bool asr = false, int count = 22) {
  const auto dir = temp_dir();
  const auto p = (dir / "in.txt").string();
  std::ofstream(p) << text;
  try {
    if (asr) {
      (void)import_asr_cal(p, glove());
    } else {
      (void)import_shadow_yaml(p, glove(), count);
    }
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    return m.substr(m.find("in.txt") + 6);
  }
  return "loaded";
}

TEST(Import, BadShadowFilesNameTheLine) {
  EXPECT_EQ(import_error("x:\n  - [G_Thumb, [[0.1, 0], [0.2, 9]]]\n"),
            ":2: unknown joint 'G_Thumb'");
  EXPECT_EQ(import_error("  - [G_IndexMPJ, [[0.1, 0]]]\n"),
            ":1: G_IndexMPJ: needs at least two points");
  EXPECT_EQ(import_error("  - [G_IndexMPJ, [[0.1, 0], [0.1, 9]]]\n"),
            ":1: G_IndexMPJ: all points have the same raw value");
  EXPECT_EQ(import_error("  - [G_IndexMPJ, [[0.1, zero], [0.2, 9]]]\n"),
            ":1: 'zero' is not a finite number");
  EXPECT_EQ(import_error(
                "  - [G_IndexMPJ, [[0.1, 0], [0.2, 9]]]\n  - [G_IndexMPJ, [[0.1, 0], [0.2, 9]]]\n"),
            ":2: joint 'G_IndexMPJ' listed twice");
  EXPECT_EQ(import_error("  - [G_IndexDIJ, [[0.1, 0], [0.2, 9]]]\n", false, 18),
            ":1: joint 'G_IndexDIJ' is not on a 18-sensor glove");
  EXPECT_EQ(import_error("  - [G_IndexMPJ, [[0.1, 0], [0.2, 9]]]"),
            ":0: last line has no newline (truncated?)");
  EXPECT_EQ(import_error("\n"), ":1: no joints");
}

TEST(Import, AsrCalTwoPointsPerSensor) {
  const Calibration c = import_asr_cal(kData + "/sample.cal", glove());
  EXPECT_EQ(c.meta.method, "import-asr");
  for (std::size_t i = 0; i < 22; ++i) {
    EXPECT_NEAR(c.angle(static_cast<Sensor>(i), 50.0 + static_cast<double>(i)), 0.0, 1e-12) << i;
    const double hi = i == 19 ? 25.0 * kDeg : 90.0 * kDeg;
    EXPECT_NEAR(c.angle(static_cast<Sensor>(i), 180.0 - static_cast<double>(i)), hi, 1e-12) << i;
    EXPECT_EQ(c.source[i], SensorSource::kFitted);
  }
}

TEST(Import, BadAsrFiles) {
  std::string ok;
  for (int i = 0; i < 22; ++i)
    ok += "0:60 1.5:180\n";
  EXPECT_EQ(import_error(ok, true), "loaded");
  EXPECT_EQ(import_error(ok + "0:60 1.5:180\n", true), ":23: more than 22 sensor lines");
  EXPECT_EQ(import_error(ok.substr(0, ok.size() - 13), true),
            ":21: expected 22 sensor lines, found 21");
  EXPECT_EQ(import_error("0:60 1.5:60\n" + ok.substr(13), true),
            ":1: both points have the same raw value");
  EXPECT_EQ(import_error("0:60\n", true), ":1: expected 'angle_rad:raw angle_rad:raw'");
  EXPECT_EQ(import_error("0;60 1:70\n", true), ":1: expected 'angle_rad:raw'");
  EXPECT_EQ(import_error("0:-5 1:70\n", true), ":1: raw outside 0..4095");
}

}  // namespace
