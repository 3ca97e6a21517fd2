#include "hapticd/force_control/limits.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "force_fixtures.hpp"

namespace hapticd::force {
namespace {

using testing::test_limits;

std::string message_of(const Limits& l) {
  try {
    validate_limits(l, "config/devices/test.ini");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return {};
}

struct Field {
  const char* name;
  double Limits::*member;
};

const std::vector<Field>& fields() {
  static const std::vector<Field> f = {
      {"loop_rate_hz", &Limits::loop_rate_hz},
      {"wrist_max_force_n", &Limits::wrist_max_force_n},
      {"wrist_continuous_force_n", &Limits::wrist_continuous_force_n},
      {"wrist_thermal_time_constant_s", &Limits::wrist_thermal_time_constant_s},
      {"wrist_max_force_rate_n_per_s", &Limits::wrist_max_force_rate_n_per_s},
      {"finger_max_tension_n", &Limits::finger_max_tension_n},
      {"finger_continuous_tension_n", &Limits::finger_continuous_tension_n},
      {"finger_thermal_time_constant_s", &Limits::finger_thermal_time_constant_s},
      {"finger_max_tension_rate_n_per_s", &Limits::finger_max_tension_rate_n_per_s},
      {"max_stiffness_n_per_m", &Limits::max_stiffness_n_per_m},
      {"max_damping_n_s_per_m", &Limits::max_damping_n_s_per_m},
  };
  return f;
}

TEST(Limits, TestProfileIsValid) {
  EXPECT_NO_THROW(validate_limits(test_limits(), "x"));
}

TEST(Limits, EveryFieldRejectsNonFiniteAndNegative) {
  for (const Field& f : fields()) {
    for (double bad : {std::numeric_limits<double>::quiet_NaN(),
                       std::numeric_limits<double>::infinity(), -1.0}) {
      Limits l = test_limits();
      l.*f.member = bad;
      const std::string msg = message_of(l);
      ASSERT_FALSE(msg.empty()) << f.name << " = " << bad << " accepted";
      EXPECT_NE(msg.find("config/devices/test.ini"), std::string::npos) << msg;
      EXPECT_NE(msg.find(std::string("'") + f.name + "'"), std::string::npos) << msg;
      if (bad == -1.0) {
        EXPECT_NE(msg.find("= -1"), std::string::npos) << msg;
      }
    }
  }
}

TEST(Limits, ZeroIsRejectedExceptForDamping) {
  for (const Field& f : fields()) {
    Limits l = test_limits();
    l.*f.member = 0.0;
    if (std::string(f.name) == "max_damping_n_s_per_m") {
      EXPECT_NO_THROW(validate_limits(l, "x"));
    } else {
      EXPECT_FALSE(message_of(l).empty()) << f.name;
    }
  }
}

TEST(Limits, ContinuousAbovePeakIsInconsistent) {
  Limits l = test_limits();
  l.wrist_continuous_force_n = 9.0;
  EXPECT_NE(message_of(l).find("'wrist_continuous_force_n' = 9: above wrist_max_force_n"),
            std::string::npos)
      << message_of(l);
  l = test_limits();
  l.finger_continuous_tension_n = 12.5;
  EXPECT_NE(message_of(l).find("'finger_continuous_tension_n' = 12.5"), std::string::npos);
}

TEST(Limits, ThermalTimeConstantShorterThanPeriodIsInconsistent) {
  Limits l = test_limits();
  l.wrist_thermal_time_constant_s = 0.0005;  // half a period at 1 kHz
  EXPECT_NE(message_of(l).find("wrist_thermal_time_constant_s"), std::string::npos);
}

TEST(Limits, StiffnessScalesDownWithSlowerLoopOnly) {
  const Limits l = test_limits();
  EXPECT_DOUBLE_EQ(max_stiffness_at(l, 1000.0), 2000.0);
  EXPECT_DOUBLE_EQ(max_stiffness_at(l, 500.0), 1000.0);
  EXPECT_DOUBLE_EQ(max_stiffness_at(l, 4000.0), 2000.0);
  EXPECT_DOUBLE_EQ(max_stiffness_at(l, std::numeric_limits<double>::quiet_NaN()), 0.0);
}

}  // namespace
}  // namespace hapticd::force
