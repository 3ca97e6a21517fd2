#include "hapticd/hand_model/constraints.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "test_helpers.hpp"

namespace hapticd::hand {
namespace {

using test::kDeg;
using ::testing::HasSubstr;

std::uint32_t bit(int k) {
  return std::uint32_t{1} << (k - 1);
}

TEST(ConstraintSet, ShippedFileHasConstraints1To14) {
  const ConstraintSet set = ConstraintSet::load(test::shipped_constraints_path());
  for (int k = 1; k <= 14; ++k) {
    EXPECT_TRUE(set.has_constraint(k)) << k;
    EXPECT_FALSE(set.description(k).empty()) << k;
  }
  EXPECT_FALSE(set.has_constraint(15));
  EXPECT_DOUBLE_EQ(set.dip_per_pip(), 2.0 / 3.0);
  for (const ConstraintRow& r : set.rows()) {
    EXPECT_NE(r.constraint, 9) << "constraint 9 is a derivation, not a row";
    EXPECT_GT(r.line, 0);
  }
}

TEST(ConstraintSet, StaticRangesAreTheSpecsInRadians) {
  const ConstraintSet set = ConstraintSet::load(test::shipped_constraints_path());
  auto expect_range = [&](Sensor s, double lo_deg, double hi_deg) {
    const auto [lo, hi] = set.sensor_bounds_rad(s);
    EXPECT_NEAR(lo, lo_deg * kDeg, 1e-15) << sensor_name(s);
    EXPECT_NEAR(hi, hi_deg * kDeg, 1e-15) << sensor_name(s);
  };
  expect_range(Sensor::kIndexDip, 0, 90);              // 1
  expect_range(Sensor::kLittlePip, 0, 110);            // 2
  expect_range(Sensor::kRingMp, 0, 90);                // 3
  expect_range(Sensor::kMiddleIndexAbduction, 0, 15);  // 4 with the lower bound of 10
  expect_range(Sensor::kThumbIp, -45, 90);             // 5
  expect_range(Sensor::kThumbMp, 0, 45);               // 6
  expect_range(Sensor::kThumbIndexAbduction, 0, 90);   // 7
  expect_range(Sensor::kThumbRotation, 0, 30);         // 8
  const auto [plo, phi] = set.sensor_bounds_rad(Sensor::kPalmArch);
  EXPECT_TRUE(std::isinf(plo) && plo < 0 && std::isinf(phi) && phi > 0);
  const auto [llo, lhi] = set.joint_range_rad(Joint::kLittleMpAbduction);
  EXPECT_NEAR(llo, 0.0, 1e-15);
  EXPECT_NEAR(lhi, 30 * kDeg, 1e-15);
  const auto [mlo, mhi] = set.joint_range_rad(Joint::kMiddleMpAbduction);
  EXPECT_EQ(mlo, 0.0);
  EXPECT_EQ(mhi, 0.0);
}

TEST(ConstraintSet, Constraint13CarriesTheCorrectedBound) {
  const ConstraintSet set = ConstraintSet::load(test::shipped_constraints_path());
  const Projector proj(set);
  // ring = 60, little = 10: ring <= little + 48 (corrected 13) and little >= ring - 48 (14)
  // fail; everything else holds (the misprint, ring <= middle + 48, would hold too).
  SensorAngles s{};
  test::at(s, Sensor::kIndexMp) = 60 * kDeg;
  test::at(s, Sensor::kMiddleMp) = 60 * kDeg;
  test::at(s, Sensor::kRingMp) = 60 * kDeg;
  test::at(s, Sensor::kLittleMp) = 10 * kDeg;
  SensorAngles out;
  ProjectionReport rep;
  proj.project(s, out, rep);
  EXPECT_EQ(rep.violated_mask, bit(13) | bit(14));
  // The only row of 13 that mentions the little finger with +48 is the corrected one.
  bool found = false;
  for (const ConstraintRow& r : set.rows()) {
    if (r.constraint != 13) continue;
    const double ring = r.a[static_cast<std::size_t>(Sensor::kRingMp)];
    const double little = r.a[static_cast<std::size_t>(Sensor::kLittleMp)];
    const double middle = r.a[static_cast<std::size_t>(Sensor::kMiddleMp)];
    if (ring == 1.0 && little == -1.0 && std::abs(r.b_rad - 48 * kDeg) < 1e-15) found = true;
    EXPECT_FALSE(ring == 1.0 && middle == -1.0 && std::abs(r.b_rad - 48 * kDeg) < 1e-12)
        << "the paper's misprint (middle_mp + 48) is in the file";
  }
  EXPECT_TRUE(found);
}

TEST(ConstraintSet, Constraint10UsesTheFartherFinger) {
  const Projector proj(ConstraintSet::load(test::shipped_constraints_path()));
  SensorAngles s{};
  SensorAngles out;
  ProjectionReport rep;
  // index MP 60: K = 1/3, so the middle-index spread may reach 5 degrees, not 15.
  test::at(s, Sensor::kIndexMp) = 60 * kDeg;
  test::at(s, Sensor::kMiddleMp) = 40 * kDeg;
  test::at(s, Sensor::kRingMp) = 40 * kDeg;
  test::at(s, Sensor::kLittleMp) = 40 * kDeg;
  test::at(s, Sensor::kMiddleIndexAbduction) = 4.9 * kDeg;
  proj.project(s, out, rep);
  EXPECT_EQ(rep.violated_mask, 0u);
  test::at(s, Sensor::kMiddleIndexAbduction) = 5.1 * kDeg;
  proj.project(s, out, rep);
  EXPECT_EQ(rep.violated_mask, bit(10));
  // The middle finger's own MP does not limit the ring-middle spread: the ring's does.
  s = SensorAngles{};
  test::at(s, Sensor::kMiddleMp) = 80 * kDeg;
  test::at(s, Sensor::kIndexMp) = 80 * kDeg;
  test::at(s, Sensor::kRingMp) = 70 * kDeg;
  test::at(s, Sensor::kLittleMp) = 70 * kDeg;
  test::at(s, Sensor::kRingMiddleAbduction) = 3.0 * kDeg;  // 15 * (1 - 70/90) = 3.33
  proj.project(s, out, rep);
  EXPECT_EQ(rep.violated_mask, 0u);
  // a negative spread violates 10's lower bound (with 4 the spread is in [0, 15 K])
  test::at(s, Sensor::kRingMiddleAbduction) = -1.0 * kDeg;
  proj.project(s, out, rep);
  EXPECT_EQ(rep.violated_mask, bit(10));
}

struct BadCase {
  const char* name;
  const char* text;
  int line;
  const char* message;
};

class ConstraintSetErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(ConstraintSetErrors, NameFileLineAndKey) {
  const BadCase& c = GetParam();
  try {
    (void)ConstraintSet::parse(c.text, "bad.ini");
    FAIL() << "accepted: " << c.text;
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_THAT(what, HasSubstr(c.line > 0 ? "bad.ini:" + std::to_string(c.line) + ":"
                                           : std::string("bad.ini:")));
    EXPECT_THAT(what, HasSubstr(c.message));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Malformed, ConstraintSetErrors,
    ::testing::Values(
        BadCase{"no_units", "[constraint 1]\nrow = index_mp >= 0\n", 2, "units"},
        BadCase{"bad_units", "units = grad\n", 1, "key 'units' = 'grad'"},
        BadCase{"unknown_sensor", "units = deg\n[constraint 1]\nrow = 0 <= index_dop <= 90\n", 3,
                "key 'row' = '0 <= index_dop <= 90': unknown sensor 'index_dop'"},
        BadCase{"unknown_key", "units = deg\n[constraint 1]\nrange = 0 90\n", 3,
                "key 'range' = '0 90': unknown key"},
        BadCase{"nonlinear", "units = deg\n[constraint 1]\nrow = index_mp * index_pip <= 9\n", 3,
                "not linear"},
        BadCase{"divide_by_angle", "units = deg\n[constraint 1]\nrow = 1 / index_mp <= 9\n", 3,
                "not linear"},
        BadCase{"max_on_high_side", "units = deg\n[constraint 1]\nrow = index_mp <= max(1, 2)\n", 3,
                "not convex"},
        BadCase{"min_on_low_side", "units = deg\n[constraint 1]\nrow = min(1, 2) <= index_mp\n", 3,
                "not convex"},
        BadCase{"no_relation", "units = deg\n[constraint 1]\nrow = index_mp\n", 3,
                "not an inequality"},
        BadCase{"mixed_chain", "units = deg\n[constraint 1]\nrow = 0 <= index_mp >= 4\n", 3,
                "one direction"},
        BadCase{"trailing_junk", "units = deg\n[constraint 1]\nrow = index_mp <= 9 9\n", 3,
                "expected '<=' or '>='"},
        BadCase{"bad_section", "units = deg\n[limits]\n", 2, "expected [constraint N]"},
        BadCase{"section_number", "units = deg\n[constraint 33]\n", 2, "1..32"},
        BadCase{"duplicate_section",
                "units = deg\n[constraint 1]\nrow = index_mp >= 0\n[constraint 1]\n", 4,
                "duplicate section [constraint 1] (first on line 2)"},
        BadCase{"no_equals", "units = deg\n[constraint 1]\nrow index_mp\n", 3, "key = value"},
        BadCase{"bad_key", "units = deg\n[constraint 1]\nrow index_mp >= 0\n", 3,
                "bad key 'row index_mp >'"},
        BadCase{"false_constant", "units = deg\n[constraint 1]\nrow = 1 <= 0\n", 3, "never holds"},
        BadCase{"bad_ratio", "units = deg\n[constraint 9]\ndip_per_pip = two thirds\n", 3,
                "key 'dip_per_pip' = 'two thirds'"},
        BadCase{"no_rows", "units = deg\n[constraint 1]\ndescription = nothing\n", 0,
                "no constraint rows"},
        BadCase{"empty_box",
                "units = deg\n[constraint 1]\nrow = index_mp >= 10\n[constraint 2]\nrow = "
                "index_mp <= 5\n",
                0, "constraints 1, 2: infeasible"},
        BadCase{"empty_coupled",  // x - y >= 1, y - z >= 1, z - x >= 1 sum to 0 >= 3
                "units = deg\n[constraint 4]\nrow = index_mp - middle_mp >= 1\n"
                "row = middle_mp - ring_mp >= 1\nrow = ring_mp - index_mp >= 1\n"
                "[constraint 3]\nrow = 0 <= index_mp <= 90\n",
                0, "infeasible"},
        BadCase{"block_too_large",
                "units = deg\n[constraint 1]\nrow = thumb_rotation + thumb_mp + thumb_ip + "
                "thumb_index_abduction + index_mp + index_pip + index_dip + middle_mp + "
                "middle_pip <= 1\n",
                0, "at most 8 sensors"}),
    [](const ::testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

TEST(ConstraintSet, MissingFileIsNamed) {
  try {
    (void)ConstraintSet::load("/nonexistent/constraints.ini");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/constraints.ini"));
  }
}

TEST(ConstraintSet, ExpressionsAreParsedExactly) {
  const ConstraintSet set = ConstraintSet::parse(
      "units = deg\n[constraint 10]\n"
      "row = -(index_mp) + 2 * (ring_mp - 3) / 4 >= -5 - 2/4 # trailing comment\n",
      "mem");
  ASSERT_EQ(set.rows().size(), 1u);
  const ConstraintRow& r = set.rows()[0];
  // -index + ring/2 - 1.5 >= -5.5  <=>  index - ring/2 <= 4
  EXPECT_EQ(r.a[static_cast<std::size_t>(Sensor::kIndexMp)], 1.0);
  EXPECT_EQ(r.a[static_cast<std::size_t>(Sensor::kRingMp)], -0.5);
  EXPECT_NEAR(r.b_rad, 4 * kDeg, 1e-15);
  EXPECT_EQ(r.constraint, 10);
  EXPECT_EQ(r.line, 3);
  const ConstraintSet rad =
      ConstraintSet::parse("units = rad\n[constraint 1]\nrow = index_mp <= 1\n", "m");
  EXPECT_EQ(rad.rows()[0].b_rad, 1.0);
}

}  // namespace
}  // namespace hapticd::hand
