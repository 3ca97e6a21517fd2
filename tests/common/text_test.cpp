// trim and the one number parser of common/.
#include "hapticd/common/text.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <string>

using namespace hapticd::common;

TEST(Text, TrimRemovesBlanksAtBothEndsOnly) {
  EXPECT_EQ(trim(" \t a b \r\n"), "a b");
  EXPECT_EQ(trim(" \t\r\n"), "");
  EXPECT_EQ(trim(""), "");
}

TEST(Text, SplitsOnBlanksAndOnASeparator) {
  const auto w = split_ws("  1 \t 2   3 ");
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[2], "3");
  const auto c = split_trimmed(" a , b,", ',');
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0], "a");
  EXPECT_EQ(c[1], "b");
  EXPECT_EQ(c[2], "");
}

TEST(Text, ParseDoubleTakesWholeFiniteDecimalNumbersOnly) {
  EXPECT_DOUBLE_EQ(*parse_double(" -1.5e3 "), -1500.0);
  EXPECT_DOUBLE_EQ(*parse_double("+2.5"), 2.5);  // strtod took a '+', so does this
  EXPECT_DOUBLE_EQ(*parse_double(".5"), 0.5);
  for (const char* bad : {"", " ", "0x1p3", "0x10", "1.5s", "1,5", "nan", "inf", "-inf", "1e400",
                          "++1", "+-1", "1 2", "e5"}) {
    EXPECT_FALSE(parse_double(bad).has_value()) << bad;
  }
}

TEST(Text, ParseIntTakesWholeDecimalIntegersThatFit) {
  EXPECT_EQ(*parse_int(" -42 "), -42);
  EXPECT_EQ(*parse_int("+7"), 7);
  EXPECT_EQ(*parse_int("9223372036854775807"), std::numeric_limits<long long>::max());
  for (const char* bad : {"", "1.0", "0x10", "12a", "9223372036854775808", "1e3"}) {
    EXPECT_FALSE(parse_int(bad).has_value()) << bad;
  }
  EXPECT_EQ(*parse_uint("18446744073709551615"), std::numeric_limits<unsigned long long>::max());
  EXPECT_FALSE(parse_uint("-1").has_value());
  EXPECT_FALSE(parse_uint("-0").has_value());
}

TEST(Text, UtcTextFormatsAnInstantInUtc) {
  // 2026-12-17 11:35:02 UTC, whatever the machine's time zone.
  const std::time_t t = 1797507302;
  EXPECT_EQ(utc_text(t, UtcStyle::kIso8601), "2026-12-17T11:35:02Z");
  EXPECT_EQ(utc_text(t, UtcStyle::kIso8601NoZone), "2026-12-17T11:35:02");
  EXPECT_EQ(utc_text(t, UtcStyle::kFolderName), "2026-12-17T11-35-02Z");
  EXPECT_EQ(utc_text(0, UtcStyle::kIso8601), "1970-01-01T00:00:00Z");
  // Past the year 9999, and a time gmtime cannot hold: nothing rather than a wrong stamp.
  EXPECT_EQ(utc_text(253402300800, UtcStyle::kIso8601), "");  // 10000-01-01T00:00:00Z
  EXPECT_EQ(utc_text(253402300799, UtcStyle::kIso8601), "9999-12-31T23:59:59Z");
  EXPECT_EQ(utc_text(std::numeric_limits<std::time_t>::max(), UtcStyle::kIso8601), "");
}
