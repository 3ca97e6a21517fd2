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
