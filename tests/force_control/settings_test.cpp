#include "hapticd/force_control/settings.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "force_fixtures.hpp"
#include "hapticd/force_control/controller.hpp"
#include "test_files.hpp"

namespace hapticd::force {
namespace {

using hapticd::test::read_file;

const std::filesystem::path kShipped =
    std::filesystem::path(HAPTICD_CONFIG_DIR) / "force_control.ini";

class SettingsFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("force_settings_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  /// The shipped file with `from` replaced by `to` (which must occur), written to a temp file.
  std::filesystem::path variant(const std::string& from, const std::string& to) {
    std::string text = read_file(kShipped);
    const auto pos = text.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    if (pos != std::string::npos) text.replace(pos, from.size(), to);
    const auto p = dir_ / "force_control.ini";
    std::ofstream(p) << text;
    return p;
  }

  /// Line number (1-based) of the first line of the shipped file containing `s`.
  static int line_of(const std::string& s) {
    std::ifstream f(kShipped);
    std::string line;
    for (int n = 1; std::getline(f, line); ++n) {
      if (line.find(s) != std::string::npos) return n;
    }
    return -1;
  }

  static std::string error_of(const std::filesystem::path& p) {
    try {
      (void)load_settings(p);
    } catch (const std::runtime_error& e) {
      return e.what();
    } catch (const std::invalid_argument& e) {
      return std::string("invalid_argument: ") + e.what();
    }
    return {};
  }

  std::filesystem::path dir_;
};

TEST_F(SettingsFile, ShippedFileLoadsAndBuildsAController) {
  const Settings s = load_settings(kShipped);
  EXPECT_NO_THROW(validate_settings(s, "shipped"));
  ForceController ctl(testing::test_limits(), s, 1000.0);
  EXPECT_EQ(ctl.fault_ramp_ticks(), static_cast<std::uint32_t>(std::lround(s.fault_ramp_s * 1000)));
  // The goal is zero force within 10 ms of a fault. The servo's hard stop comes one period after
  // the ramp, and a late tick adds up to another; the shipped ramp leaves that margin and more.
  EXPECT_LE(s.fault_ramp_s + 2 * 0.001, 0.010 - 0.003);
  EXPECT_TRUE(s.passivity.enabled);
}

TEST_F(SettingsFile, ValuesComeFromTheFile) {
  const Settings s = load_settings(variant("ramp_in_s = 0.5", "ramp_in_s = 1.25"));
  EXPECT_DOUBLE_EQ(s.ramp_in_s, 1.25);
  const Settings t = load_settings(variant("enabled = true", "enabled = false"));
  EXPECT_FALSE(t.passivity.enabled);
  const Settings u = load_settings(variant("near_zero_ticks = 10", "near_zero_ticks = 25"));
  EXPECT_EQ(u.near_zero_ticks, 25U);
}

TEST_F(SettingsFile, ErrorsNameFileLineKeyAndValue) {
  struct Case {
    std::string from, to, key, value, why;
  };
  const std::vector<Case> cases = {
      {"ramp_in_s = 0.5", "ramp_in_s = fast", "enable.ramp_in_s", "fast", "not a number"},
      {"ramp_in_s = 0.5", "ramp_in_s = 0.5s", "enable.ramp_in_s", "0.5s", "not a number"},
      {"ramp_in_s = 0.5", "ramp_in_s = nan", "enable.ramp_in_s", "nan", "not a number"},
      {"ramp_in_s = 0.5", "ramp_in_s = inf", "enable.ramp_in_s", "inf", "not a number"},
      {"ramp_in_s = 0.5", "ramp_in_s = 0", "enable.ramp_in_s", "0", "must be > 0"},
      {"fault_ramp_s = 0.005", "fault_ramp_s = -0.01", "fault.fault_ramp_s", "-0.01",
       "must be >= 0"},
      {"fault_ramp_s = 0.005", "fault_ramp_s = 1e400", "fault.fault_ramp_s", "1e400",
       "not a number"},
      {"near_zero_ticks = 10", "near_zero_ticks = 2.5", "enable.near_zero_ticks", "2.5",
       "not a whole number"},
      {"near_zero_ticks = 10", "near_zero_ticks = -3", "enable.near_zero_ticks", "-3",
       "not a whole number"},
      {"near_zero_ticks = 10", "near_zero_ticks = 0", "enable.near_zero_ticks", "0",
       "must be >= 1"},
      {"near_zero_ticks = 10", "near_zero_ticks = 99999999999", "enable.near_zero_ticks",
       "99999999999", "too large"},
      {"enabled = true", "enabled = yes", "passivity.enabled", "yes", "not a boolean"},
      {"thermal_foldback_start = 0.8", "thermal_foldback_start = 1.0",
       "adaptation.thermal_foldback_start", "1.0", "must be <= 0.99"},
      {"max_speed_m_s = 5.0", "max_speed_m_s = ", "input.max_speed_m_s", "", "empty value"},
      {"max_speed_m_s = 5.0", "max_sped_m_s = 5.0", "input.max_sped_m_s", "5.0",
       "unknown key in section [input]"},
  };
  for (const Case& c : cases) {
    const int line = line_of(c.from);
    ASSERT_GT(line, 0) << c.from;
    const std::string msg = error_of(variant(c.from, c.to));
    const std::string want_prefix = (dir_ / "force_control.ini").string() + ":" +
                                    std::to_string(line) + ": key '" + c.key + "' = '" + c.value +
                                    "': ";
    EXPECT_EQ(msg.rfind(want_prefix, 0), 0U) << "got: " << msg << "\nwant prefix: " << want_prefix;
    EXPECT_NE(msg.find(c.why), std::string::npos) << msg << " want " << c.why;
  }
}

TEST_F(SettingsFile, DuplicateKeyNamesBothLines) {
  const int first = line_of("ramp_in_s = 0.5");
  const auto p = variant("ramp_in_s = 0.5", "ramp_in_s = 0.5\nramp_in_s = 0.7");
  const std::string msg = error_of(p);
  EXPECT_NE(msg.find(":" + std::to_string(first + 1) +
                     ": key 'enable.ramp_in_s' = '0.7': duplicate key in [enable] (first on line " +
                     std::to_string(first) + ")"),
            std::string::npos)
      << msg;
}

TEST_F(SettingsFile, UnknownSectionMissingKeyBadLineMissingFile) {
  std::string msg = error_of(variant("[passivity]", "[pasivity]"));
  EXPECT_NE(msg.find("unknown section [pasivity]"), std::string::npos) << msg;
  msg = error_of(variant("energy_cap_j = 0.05\n", "\n"));
  EXPECT_NE(msg.find(": key 'passivity.energy_cap_j' missing from section [passivity]"),
            std::string::npos)
      << msg;
  const int line = line_of("max_position_m = 5.0");
  msg = error_of(variant("max_position_m = 5.0", "max_position_m 5.0"));
  EXPECT_NE(
      msg.find(":" + std::to_string(line) + ": expected 'key = value', got 'max_position_m 5.0'"),
      std::string::npos)
      << msg;
  msg = error_of(dir_ / "nope.ini");
  EXPECT_NE(msg.find("nope.ini: cannot open"), std::string::npos) << msg;
}

TEST(Settings, ValidateNamesTheKey) {
  Settings s;
  s.passivity.energy_cap_j = -1.0;
  try {
    validate_settings(s, "here");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("here: key 'passivity.energy_cap_j' = -1: must be > 0"),
              std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(validate_settings(Settings{}, "defaults"));
}

}  // namespace
}  // namespace hapticd::force
