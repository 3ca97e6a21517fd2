#include "hapticd/calibration/profiles.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <stdexcept>
#include <string>

namespace {

using hapticd::calib::load_glove_profile;
using hapticd::calib::load_pose_profile;
using hapticd::hand::Sensor;

constexpr double kDeg = std::numbers::pi / 180.0;
const std::string kConfig = HAPTICD_CONFIG_DIR;

double target_deg(const hapticd::calib::PoseProfile& p, const char* pose, Sensor s) {
  const auto* ps = p.find(pose);
  if (ps == nullptr) return NAN;
  const auto* t = ps->target(s);
  return t == nullptr ? NAN : t->angle_rad / kDeg;
}

TEST(PoseProfiles, PaperStrictHasThePapersPairs) {
  const auto p = load_pose_profile(kConfig + "/poses/paper-strict.ini");
  ASSERT_EQ(p.poses.size(), 7u);
  EXPECT_EQ(p.poses[0].id, "a1");
  EXPECT_EQ(p.poses[6].id, "g1");
  EXPECT_NEAR(target_deg(p, "b1", Sensor::kIndexPip), 110.0, 1e-9);
  EXPECT_NEAR(target_deg(p, "b1", Sensor::kLittleDip), 73.3, 1e-9);
  EXPECT_NEAR(target_deg(p, "d1", Sensor::kRingMiddleAbduction), 15.0, 1e-9);
  EXPECT_NEAR(target_deg(p, "c1", Sensor::kThumbIp), 90.0, 1e-9);
  EXPECT_NEAR(target_deg(p, "c1", Sensor::kThumbMp), 45.0, 1e-9);
  EXPECT_NEAR(target_deg(p, "e1", Sensor::kThumbRotation), 30.0, 1e-9);
  EXPECT_NEAR(target_deg(p, "f1", Sensor::kThumbIndexAbduction), 90.0, 1e-9);
  // Palm arch paired (b1, g1), fist taken as 0; not in a1.
  EXPECT_NEAR(target_deg(p, "b1", Sensor::kPalmArch), 0.0, 1e-9);
  EXPECT_NEAR(target_deg(p, "g1", Sensor::kPalmArch), 25.0, 1e-9);
  EXPECT_TRUE(std::isnan(target_deg(p, "a1", Sensor::kPalmArch)));
  // Every target is one of the paper's pairs: exactly two poses per calibrated sensor.
  for (std::size_t i = 0; i < 20; ++i) {
    int n = 0;
    for (const auto& pose : p.poses) {
      const auto* t = pose.target(static_cast<Sensor>(i));
      if (t != nullptr) {
        EXPECT_TRUE(t->primary);
        ++n;
      }
    }
    EXPECT_EQ(n, 2) << hapticd::hand::sensor_name(static_cast<Sensor>(i));
  }
  for (const auto& pose : p.poses)
    EXPECT_FALSE(pose.say.empty());
}

TEST(PoseProfiles, DefaultPairsPalmArchFlatAndCupped) {
  const auto p = load_pose_profile(kConfig + "/poses/default-seven.ini");
  ASSERT_EQ(p.poses.size(), 7u);
  EXPECT_NEAR(target_deg(p, "a1", Sensor::kPalmArch), 0.0, 1e-9);
  EXPECT_NEAR(target_deg(p, "g1", Sensor::kPalmArch), 25.0, 1e-9);
  EXPECT_TRUE(std::isnan(target_deg(p, "b1", Sensor::kPalmArch)));
  // Implied targets: the fist holds the spreads at 0 (constraint 10), with their own sd.
  const auto* t = p.find("b1")->target(Sensor::kMiddleIndexAbduction);
  ASSERT_NE(t, nullptr);
  EXPECT_FALSE(t->primary);
  EXPECT_NEAR(t->sd_rad / kDeg, 3.0, 1e-9);
  EXPECT_NEAR(p.find("a1")->target(Sensor::kIndexMp)->sd_rad / kDeg, 5.0, 1e-9);
}

TEST(PoseProfiles, VendorTwoPoseLeavesThumbAbductionWristAlone) {
  const auto p = load_pose_profile(kConfig + "/poses/vendor-two-pose.ini");
  ASSERT_EQ(p.poses.size(), 2u);
  EXPECT_EQ(p.poses[1].id, "ok");
  for (const auto& pose : p.poses) {
    for (Sensor s :
         {Sensor::kThumbRotation, Sensor::kThumbMp, Sensor::kThumbIp, Sensor::kThumbIndexAbduction,
          Sensor::kMiddleIndexAbduction, Sensor::kRingMiddleAbduction, Sensor::kLittleRingAbduction,
          Sensor::kWristPitch, Sensor::kWristYaw}) {
      EXPECT_EQ(pose.target(s), nullptr) << pose.id;
    }
  }
}

TEST(GloveProfile, LoadsDefaultsAndScalesFor12Bit) {
  const auto g = load_glove_profile(kConfig + "/calibration/cyberglove.ini");
  EXPECT_NEAR(g.dip_per_pip, 2.0 / 3.0, 1e-9);
  EXPECT_EQ(g.deadband_half_width_counts, 1);
  const auto& pip = g.sensor(Sensor::kIndexPip);
  EXPECT_GT(pip.gain_rad_per_count, 0.0);
  EXPECT_NEAR(pip.range_hi_rad / kDeg, 110.0, 1e-9);
  EXPECT_FALSE(pip.say.empty());
  const auto c8 = g.factory(22, 8);
  const auto c12 = g.factory(18, 12);
  const auto i = static_cast<std::size_t>(Sensor::kIndexPip);
  EXPECT_NEAR(c12.gain_rad_per_count[i] * 16.0, c8.gain_rad_per_count[i], 1e-15);
  EXPECT_NEAR(c12.offset_counts[i], c8.offset_counts[i] * 16.0, 1e-9);
  EXPECT_THROW((void)g.factory(20, 8), std::invalid_argument);
  EXPECT_THROW((void)g.factory(22, 10), std::invalid_argument);
}

class BadFiles : public ::testing::Test {
 protected:
  std::string write(const std::string& text) {
    const auto dir = std::filesystem::temp_directory_path() / "hapticd_profiles_test";
    std::filesystem::create_directories(dir);
    const auto path =
        (dir /
         (std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".ini"))
            .string();
    std::ofstream(path) << text;
    return path;
  }
  std::string error_of(const std::string& text) {
    const std::string path = write(text);
    try {
      (void)load_pose_profile(path);
    } catch (const std::runtime_error& e) {
      const std::string m = e.what();
      return m.substr(m.find(".ini") + 4);
    }
    return "loaded";
  }
};

const char* kGood =
    "[profile]\nname = t\ntitle = T\ndefault_sd_deg = 5\nposes = a1\n"
    "[pose.a1]\nname = flat\nsay = Flat.\n[pose.a1.targets]\nindex_mp = 0\n";

TEST_F(BadFiles, GoodMinimalProfileLoads) {
  EXPECT_EQ(error_of(kGood), "loaded");
}

TEST_F(BadFiles, ErrorsNameLineAndKey) {
  std::string s = kGood;
  EXPECT_EQ(error_of(s + "index_pip = lots\n"),
            ":11: key 'pose.a1.targets.index_pip' = 'lots': not a finite number");
  EXPECT_EQ(error_of(s + "thumb_nail = 3\n"),
            ":11: key 'pose.a1.targets.thumb_nail' = '3': unknown sensor name");
  EXPECT_EQ(error_of(s + "index_pip = 400\n"),
            ":11: key 'pose.a1.targets.index_pip' = '400': target outside -180 .. 180 degrees");
  EXPECT_EQ(error_of(s + "index_pip = 4 +- 0\n"),
            ":11: key 'pose.a1.targets.index_pip' = '4 +- 0': sd must be in (0, 90] degrees");
  EXPECT_EQ(error_of(s + "[pose.b1]\nname = x\nsay = y\n"), ":11: [pose.b1]: unknown section");
  EXPECT_EQ(error_of(s + "[pose.a1.implied]\nindex_mp = 0 +- 3\n"),
            ":12: key 'pose.a1.implied.index_mp' = '0 +- 3': sensor has a target twice in pose a1");
  std::string no_say = kGood;
  no_say.replace(no_say.find("say = Flat."), 11, "sayy = Flat");
  EXPECT_EQ(error_of(no_say), ":6: [pose.a1]: missing key 'say'");
}

// A glove profile is as strict as a pose profile: a key or a section the loader does not read is
// an error naming it, never ignored.
TEST_F(BadFiles, GloveProfileRefusesWhatItDoesNotRead) {
  std::ifstream in(kConfig + "/calibration/cyberglove.ini");
  const std::string shipped((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(shipped.empty());
  const auto glove_error = [&](const std::string& text) -> std::string {
    const std::string path = write(text);
    try {
      (void)load_glove_profile(path);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "loaded";
  };
  EXPECT_EQ(glove_error(shipped), "loaded");
  const std::string extra_key = glove_error(shipped + "colour = red\n");
  EXPECT_NE(extra_key.find("key 'sensor.wrist_yaw.colour' = 'red': unknown key"), std::string::npos)
      << extra_key;
  const std::string extra_section = glove_error(shipped + "[extra]\n");
  EXPECT_NE(extra_section.find("[extra]: unknown section"), std::string::npos) << extra_section;
}

}  // namespace
