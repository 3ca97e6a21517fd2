// The daemon given an imported calibration: `hapticd-calibrate import` turns a Shadow Robot YAML or
// an asr .cal into hapticd's calibration file, and the daemon's own loader (build_sensor_stage:
// at start, on SIGHUP, reload_calibration and set_calibration_file) takes that file as it is and
// applies exactly the imported lines. A foreign file named directly is refused with the file and
// the command that converts it (docs/CALIBRATION.md, "Imports and exports").
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "modules.hpp"
#include "shell_output.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using namespace hapticd;

const std::string kData = std::string(HAPTICD_SOURCE_DIR) + "/tests/calibration/data";

struct ImportedFile : ::testing::Test {
  void SetUp() override { dir_ = test::fresh_test_dir("hapticd_daemon_import"); }
  void TearDown() override { fs::remove_all(dir_); }

  /// hapticd-calibrate import FILE --out DIR/NAME; the path written.
  std::string import(const std::string& file, const std::string& name) {
    const std::string out = (dir_ / name).string();
    const auto r = test::shell_output(std::string(HAPTICD_BIN_DIR) + "/hapticd-calibrate import " +
                                      file + " --out " + out + " 2>&1");
    EXPECT_EQ(r.status, 0) << r.out;
    return out;
  }

  /// The daemon's sensor stage on `file` against a library import of `source`: the same angles
  /// over the whole raw range of every sensor.
  static void expect_daemon_applies(const std::string& file, const calib::Calibration& expected) {
    daemon::GloveConfig g;
    g.calibration_file = file;
    g.deadband = false;  // compare the calibration itself, record by record
    const auto stage = daemon::build_sensor_stage(g, expected.sensor_count);
    ASSERT_NE(stage, nullptr);
    daemon::GloveInput in;
    in.sensor_count = static_cast<std::uint8_t>(expected.sensor_count);
    int differing = 0;
    for (int count = 0; count <= 255; count += 5) {
      for (int i = 0; i < expected.sensor_count; ++i)
        in.raw[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>((count + 37 * i) % 256);
      hand::SensorAngles got{};
      hand::SensorAngles want{};
      ASSERT_TRUE(stage->apply(in, got));
      expected.apply(in.raw, want);
      for (std::size_t k = 0; k < hand::kMaxSensors; ++k)
        differing += std::abs(got[k] - want[k]) > 1e-6 ? 1 : 0;
    }
    EXPECT_EQ(differing, 0);
  }

  fs::path dir_;
};

TEST_F(ImportedFile, ShadowYamlAndAsrCalImportedAreTakenByTheDaemonsLoaderAsTheyAre) {
  const auto glove =
      calib::load_glove_profile(std::string(HAPTICD_CONFIG_DIR) + "/calibration/cyberglove.ini");
  const std::string yaml = import(kData + "/shadow-flow.yaml", "alice.ini");
  expect_daemon_applies(yaml, calib::import_shadow_yaml(kData + "/shadow-flow.yaml", glove, 22));
  const std::string cal = import(kData + "/sample.cal", "bob.ini");
  expect_daemon_applies(cal, calib::import_asr_cal(kData + "/sample.cal", glove));
  // A calibration of another glove size is refused with both counts.
  daemon::GloveConfig g;
  g.calibration_file = yaml;
  try {
    (void)daemon::build_sensor_stage(g, 18);
    ADD_FAILURE() << "an 18-sensor glove took a 22-sensor calibration";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("calibration for 22 sensors, the glove has 18"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(ImportedFile, AForeignFileNamedDirectlyIsRefusedWithTheImportCommand) {
  for (const std::string name : {"shadow-flow.yaml", "sample.cal"}) {
    daemon::GloveConfig g;
    g.calibration_file = kData + "/" + name;
    try {
      (void)daemon::build_sensor_stage(g, 22);
      ADD_FAILURE() << name << " was taken as a hapticd calibration file";
    } catch (const std::exception& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("hapticd-calibrate import " + g.calibration_file + " --out USER.ini"),
                std::string::npos)
          << what;
      EXPECT_NE(what.find(name.ends_with(".yaml") ? "Shadow Robot YAML" : "asr .cal"),
                std::string::npos)
          << what;
    }
  }
}

}  // namespace
