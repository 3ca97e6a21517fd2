// hapticd-calibrate import / export, run as a process: Shadow Robot YAML and asr .cal into a
// hapticd calibration file, a calibration out as Shadow YAML, and back.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "shell_output.hpp"
#include "test_files.hpp"

namespace {

using namespace hapticd;
namespace fs = std::filesystem;

const std::string kData = std::string(HAPTICD_SOURCE_DIR) + "/tests/calibration/data";

std::string run(const std::string& args, int* status) {
  const auto r =
      test::shell_output(std::string(HAPTICD_BIN_DIR) + "/hapticd-calibrate " + args + " 2>&1");
  *status = r.status;
  return r.out;
}

struct CalibrateImport : ::testing::Test {
  fs::path dir;
  calib::GloveProfile glove =
      calib::load_glove_profile(std::string(HAPTICD_CONFIG_DIR) + "/calibration/cyberglove.ini");
  void SetUp() override { dir = test::fresh_test_dir("calib_import"); }
  void TearDown() override { fs::remove_all(dir); }
  std::string p(const std::string& name) const { return (dir / name).string(); }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(dir / name) << text;
  }
};

void expect_same_lines(const calib::Calibration& a, const calib::Calibration& b) {
  ASSERT_EQ(a.sensor_count, b.sensor_count);
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    EXPECT_NEAR(a.gain_rad_per_count[i], b.gain_rad_per_count[i],
                1e-7 * std::abs(a.gain_rad_per_count[i]))
        << i;
    EXPECT_NEAR(a.offset_counts[i], b.offset_counts[i], 1e-5) << i;
    EXPECT_EQ(a.source[i], b.source[i]) << i;
  }
}

TEST_F(CalibrateImport, ShadowYamlIntoAUsersFileAndBackOutTheSame) {
  int st = -1;
  const auto out = run(kData + "/shadow-flow.yaml --out " + p("alice.ini"), &st);
  // Not a subcommand before the file: the guided tool's usage error.
  EXPECT_NE(st, 0) << out;
  const auto imp = run("import " + kData + "/shadow-flow.yaml --out " + p("alice.ini"), &st);
  ASSERT_EQ(st, 0) << imp;
  EXPECT_NE(imp.find("sensors fitted"), std::string::npos) << imp;
  const calib::Calibration c = calib::load_calibration(p("alice.ini"));
  EXPECT_EQ(c.meta.user, "alice");  // from the --out name
  EXPECT_EQ(c.meta.method, "import-shadow");
  expect_same_lines(c, calib::import_shadow_yaml(kData + "/shadow-flow.yaml", glove));

  // Export to a file and to stdout, import again: the same lines, the same sources.
  const auto exp =
      run("export " + p("alice.ini") + " --format shadow-yaml --out " + p("a.yaml"), &st);
  ASSERT_EQ(st, 0) << exp;
  const auto text = run("export " + p("alice.ini") + " --format shadow-yaml", &st);
  ASSERT_EQ(st, 0);
  EXPECT_NE(text.find("cyberglove_calibration:"), std::string::npos) << text;
  const auto again =
      run("import " + p("a.yaml") + " --user alice --hand left --out " + p("alice2.ini"), &st);
  ASSERT_EQ(st, 0) << again;
  const calib::Calibration c2 = calib::load_calibration(p("alice2.ini"));
  EXPECT_EQ(c2.meta.hand, "left");
  expect_same_lines(c, c2);
}

TEST_F(CalibrateImport, ASolvedCalibrationRoundTripsThroughShadowYaml) {
  // Every sensor fitted, gains and offsets off the factory values.
  calib::Calibration cal = glove.factory(22, 8);
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    cal.gain_rad_per_count[i] *= 0.8 + 0.02 * static_cast<double>(i);
    cal.offset_counts[i] += static_cast<double>(i) - 9.5;
    cal.source[i] = calib::SensorSource::kFitted;
  }
  cal.meta = {"bob", "right", "cg-1234", "default-seven", "weighted", "2026-12-20T10:00:00Z"};
  calib::save_calibration(p("bob.ini"), cal);
  int st = -1;
  ASSERT_EQ((run("export " + p("bob.ini") + " --format shadow-yaml --out " + p("b.yaml"), &st), st),
            0);
  const auto imp = run("import " + p("b.yaml") + " --out " + p("bob2.ini"), &st);
  ASSERT_EQ(st, 0) << imp;
  EXPECT_NE(imp.find("22 of 22 sensors fitted"), std::string::npos) << imp;
  expect_same_lines(cal, calib::load_calibration(p("bob2.ini")));
  // 12-bit calibrations do not fit the format: refused with the reason, nothing written.
  calib::Calibration c12 = glove.factory(22, 12);
  c12.source[0] = calib::SensorSource::kFitted;
  c12.meta = cal.meta;
  calib::save_calibration(p("c12.ini"), c12);
  const auto refused = run("export " + p("c12.ini") + " --out " + p("c12.yaml"), &st);
  EXPECT_EQ(st, 1) << refused;
  EXPECT_NE(refused.find("8-bit"), std::string::npos) << refused;
  EXPECT_FALSE(fs::exists(p("c12.yaml")));
}

TEST_F(CalibrateImport, AsrCalAndMalformedFilesNamedWithTheirLine) {
  int st = -1;
  const auto imp = run("import " + kData + "/sample.cal --user carol --out " + p("c.ini"), &st);
  ASSERT_EQ(st, 0) << imp;
  expect_same_lines(calib::load_calibration(p("c.ini")),
                    calib::import_asr_cal(kData + "/sample.cal", glove));

  write("bad.yaml",
        "cyberglove_calibration:\n  - name: G_IndexMPJ\n    calibration:\n      - [0.3, 0.0]\n"
        "      - [0.3x, 90.0]\n");
  const auto bad = run("import " + p("bad.yaml") + " --out " + p("bad.ini"), &st);
  EXPECT_EQ(st, 1) << bad;
  EXPECT_NE(bad.find(p("bad.yaml") + ":5:"), std::string::npos) << bad;
  EXPECT_NE(bad.find("0.3x"), std::string::npos) << bad;
  EXPECT_FALSE(fs::exists(p("bad.ini")));

  write("short.cal", "0:50 1.5707963267948966:180\n0:51 1.57:x\n");
  const auto bad_cal = run("import " + p("short.cal") + " --out " + p("s.ini"), &st);
  EXPECT_EQ(st, 1) << bad_cal;
  EXPECT_NE(bad_cal.find(p("short.cal") + ":2:"), std::string::npos) << bad_cal;
  EXPECT_FALSE(fs::exists(p("s.ini")));

  // Usage errors: no format from the name, a user name that cannot be a file name.
  write("x.txt", "0:50 1:60\n");
  const auto noext = run("import " + p("x.txt") + " --out " + p("x.ini"), &st);
  EXPECT_EQ(st, 2) << noext;
  EXPECT_NE(noext.find("--format"), std::string::npos) << noext;
  run("import " + kData + "/sample.cal --user 'a b' --out " + p("y.ini"), &st);
  EXPECT_EQ(st, 2);
  run("import --out " + p("z.ini"), &st);
  EXPECT_EQ(st, 2);
}

}  // namespace
