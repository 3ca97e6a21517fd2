// common/names.hpp: one table per enum, read both ways, and the compile-time completeness check.
#include "hapticd/common/names.hpp"

#include <gtest/gtest.h>

namespace hapticd::common {
namespace {

enum class Colour { kRed, kGreen, kBlue };

constexpr std::array<Named<Colour>, 3> kColours{{
    {Colour::kRed, "red"},
    {Colour::kGreen, "green"},
    {Colour::kBlue, "blue"},
}};
static_assert(names_each(kColours, Colour::kBlue));
static_assert(name_of(kColours, Colour::kGreen) == "green");
static_assert(from_name(kColours, "blue") == Colour::kBlue);

TEST(Names, EachNameReadsBackToItsValue) {
  for (const auto& n : kColours) {
    EXPECT_EQ(name_of(kColours, n.value), n.name);
    EXPECT_EQ(from_name(kColours, n.name), std::optional<Colour>(n.value));
  }
}

TEST(Names, AnUnlistedValueHasTheFallbackAndAnUnknownNameNoValue) {
  EXPECT_EQ(name_of(kColours, static_cast<Colour>(7)), "unknown");
  EXPECT_EQ(name_of(kColours, static_cast<Colour>(7), "?"), "?");
  EXPECT_FALSE(from_name(kColours, "Red").has_value());  // case-sensitive
  EXPECT_FALSE(from_name(kColours, "").has_value());
  EXPECT_FALSE(from_name(kColours, "red ").has_value());
}

TEST(Names, TheCompletenessCheckRefusesAMissingATwiceNamedOrAnOutOfRangeValue) {
  constexpr std::array<Named<Colour>, 2> missing{{{Colour::kRed, "red"}, {Colour::kBlue, "blue"}}};
  static_assert(!names_each(missing, Colour::kBlue));
  constexpr std::array<Named<Colour>, 3> twice{
      {{Colour::kRed, "red"}, {Colour::kRed, "green"}, {Colour::kBlue, "blue"}}};
  static_assert(!names_each(twice, Colour::kBlue));
  constexpr std::array<Named<Colour>, 3> same_name{
      {{Colour::kRed, "red"}, {Colour::kGreen, "red"}, {Colour::kBlue, "blue"}}};
  static_assert(!names_each(same_name, Colour::kBlue));
  // The table is complete, but the last enumerator named is wrong (an enumerator appended).
  static_assert(!names_each(kColours, Colour::kGreen));
  SUCCEED();
}

TEST(Names, ByPositionTablesNameEachIndexAndRefuseThePastTheEnd) {
  constexpr std::array<std::string_view, 3> names{"red", "green", "blue"};
  EXPECT_EQ(name_at(names, Colour::kBlue), "blue");
  EXPECT_EQ(name_at(names, static_cast<Colour>(3)), "unknown");
  EXPECT_EQ(from_name_at<Colour>(names, "green"), std::optional<Colour>(Colour::kGreen));
  EXPECT_FALSE(from_name_at<Colour>(names, "violet").has_value());
}

}  // namespace
}  // namespace hapticd::common
