// The one INI reader and writer of common/: syntax, strictness, the error format, typed getters.
#include "hapticd/common/ini.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "test_files.hpp"

using namespace hapticd::common;
using hapticd::test::error_of;

namespace {

std::string parse_error(const std::string& text, const IniOptions& o = {}) {
  return error_of([&] { (void)IniFile::parse(text, "x.ini", o); });
}

constexpr IniOptions kStrictFile{.inline_comments = false, .require_final_newline = true};

}  // namespace

TEST(Ini, ParsesSectionsCommentsAndTypes) {
  const auto ini = IniFile::parse(
      "; c\n# c\n[a]\nx = 1.5 ; note\ny=2\nz = on\nv = 1 2 3\n\n[b.c]\nw = a;b # x\n", "t.ini");
  ASSERT_EQ(ini.sections().size(), 2u);
  EXPECT_EQ(ini.sections()[1].name, "b.c");
  EXPECT_EQ(ini.sections()[1].entries[0].value, "a;b");  // a marker needs a blank before it
  EXPECT_EQ(ini.sections()[1].entries[0].line, 10);
  EXPECT_DOUBLE_EQ(ini.get_double("a", "x", 0, 10), 1.5);
  EXPECT_EQ(ini.get_int("a", "y", 0, 10), 2);
  EXPECT_TRUE(ini.get_bool("a", "z"));
  EXPECT_EQ(ini.get_doubles("a", "v", 3).size(), 3u);
  EXPECT_EQ(ini.get_string("b.c", "w"), "a;b");
  EXPECT_NO_THROW(ini.reject_unused());
}

TEST(Ini, WithoutInlineCommentsTheValueKeepsItsMarkers) {
  const auto f = IniFile::parse("[a]\nuser = Jo ; #2\n", "x.ini", kStrictFile);
  EXPECT_EQ(f.sections()[0].entries[0].value, "Jo ; #2");
}

TEST(Ini, ErrorsNameFileLineKeyAndValue) {
  const auto ini = IniFile::parse("[a]\n\nrate_hz = fast\nn = 7\nspare = 1\n", "config/x.ini");
  EXPECT_EQ(error_of([&] { (void)ini.get_double("a", "rate_hz", 0, 1); }),
            "config/x.ini:3: key 'a.rate_hz' = 'fast': not a finite number");
  EXPECT_EQ(error_of([&] { (void)ini.get_int("a", "n", 0, 5); }),
            "config/x.ini:4: key 'a.n' = '7': out of range [0, 5]");
  EXPECT_EQ(error_of([&] { (void)ini.get_double("a", "missing", 0, 1); }),
            "config/x.ini:1: [a]: missing key 'missing'");
  EXPECT_EQ(error_of([&] { (void)ini.get_double("b", "k", 0, 1); }),
            "config/x.ini: key 'b.k' missing (no [b] section)");
  EXPECT_EQ(error_of([&] { ini.reject_unused(); }),
            "config/x.ini:5: key 'a.spare' = '1': unknown key in [a]");
  const auto nan = IniFile::parse("[a]\nx = nan\ny = inf\nz = 0x1p3\n", "n.ini");
  for (const char* k : {"x", "y", "z"}) {
    EXPECT_THROW((void)nan.get_double("a", k, -1e9, 1e9), std::runtime_error) << k;
  }
}

TEST(Ini, SyntaxErrorsNameFileAndLine) {
  EXPECT_EQ(parse_error("[a]\nk = 1\nk = 2\n"),
            "x.ini:3: key 'a.k' = '2': duplicate key in [a] (first on line 2)");
  EXPECT_EQ(parse_error("[a]\n[a]\n"), "x.ini:2: duplicate section [a] (first on line 1)");
  EXPECT_EQ(parse_error("k = 1\n"), "x.ini:1: key 'k' outside any [section]");
  EXPECT_EQ(parse_error("[a]\nnonsense\n"), "x.ini:2: expected 'key = value', got 'nonsense'");
  EXPECT_EQ(parse_error("[a\n"), "x.ini:1: unterminated section header");
  EXPECT_EQ(parse_error("[a/b]\n"), "x.ini:1: bad section name 'a/b'");
  EXPECT_EQ(parse_error("[a]\nk k = 1\n"), "x.ini:2: bad key 'k k'");
  EXPECT_EQ(parse_error(std::string("[a]\nk = \0\n", 10)), "x.ini:2: control byte 0 in line");
  EXPECT_EQ(parse_error("[a]\nk = 1"), "");
  EXPECT_EQ(parse_error("[a]\nk = 1", kStrictFile),
            "x.ini:2: last line has no newline (truncated file?)");
  EXPECT_EQ(parse_error("[a]\nk = 12345\n", {.max_file_bytes = 8}),
            "x.ini: file larger than 8 bytes");
}

TEST(Ini, UnusedSectionsAndKeysAreReported) {
  const auto f = IniFile::parse("[a]\nk = 1\n[b]\n", "x.ini");
  (void)f.require_section("a").find("k");
  EXPECT_EQ(error_of([&] { f.reject_unused(); }), "x.ini:3: [b]: unknown section");
}

// libinih cut values at about 200 bytes and the daemon rejected lines of 1000 or more: a value
// of any length is read whole.
TEST(Ini, AFiveThousandByteLineIsReadWhole) {
  const std::string value(5000 - 4, 'v');  // "k = " + value: a 5000-byte line
  const std::string line = "k = " + value;
  ASSERT_EQ(line.size(), 5000u);
  for (const auto& o : {IniOptions{}, kStrictFile}) {
    const auto f = IniFile::parse("[a]\n" + line + "\nnext = 1\n", "x.ini", o);
    EXPECT_EQ(f.get_string("a", "k"), value);
    EXPECT_EQ(f.require("a", "next").line, 3);
  }
}

TEST(Ini, LoadNamesAFileItCannotRead) {
  EXPECT_NE(error_of([] {
              (void)IniFile::load("/nonexistent/x.ini");
            }).find("/nonexistent/x.ini: cannot open"),
            std::string::npos);
  const auto p = hapticd::test::write_tmp("hapticd_common_ini_test", "ok.ini", "[s]\nk = v\n");
  EXPECT_EQ(IniFile::load(p).get_string("s", "k"), "v");
}

TEST(IniWriter, SetAndFormatReadBackTheSame) {
  auto f = IniFile::parse("# c\n[a]\nx = 1 ; why\ny = two\n\n[b]\nz = /p\n", "x.ini");
  f.set("a", "x", "42");
  f.set("b", "z", "/abs/path with blanks");
  EXPECT_EQ(f.format(), "[a]\nx = 42\ny = two\n\n[b]\nz = /abs/path with blanks\n");
  const auto back = IniFile::parse(f.format(), "y.ini");
  EXPECT_EQ(back.get_int("a", "x", 0, 100), 42);
  EXPECT_EQ(back.get_string("b", "z"), "/abs/path with blanks");
  EXPECT_EQ(error_of([&] { f.set("a", "nope", "1"); }), "x.ini: has no key 'a.nope' to set");
}

TEST(IniWriter, RefusesAValueThatWouldNotReadBack) {
  for (const char* bad : {"a ; b", "a # b", "#a", "; a", " a", "a ", "a\nb"}) {
    auto f = IniFile::parse("[a]\nx = 1\n", "x.ini");
    f.set("a", "x", bad);
    EXPECT_NE(error_of([&] { (void)f.format(); }).find("would not read back"), std::string::npos)
        << bad;
  }
  auto raw = IniFile::parse("[a]\nx = 1\n", "x.ini", kStrictFile);
  raw.set("a", "x", "a ; b");  // no inline comments in this syntax: fine
  EXPECT_EQ(raw.format(), "[a]\nx = a ; b\n");
}

TEST(Ini, OptionsAllowKeysBeforeSectionsAndRepeatedKeys) {
  const IniOptions o{.keys_before_sections = true, .repeated_keys = true};
  const auto f = IniFile::parse("units = deg\n[constraint 1]\nrow = a\nrow = b\n", "x.ini", o);
  ASSERT_EQ(f.sections().size(), 2u);
  EXPECT_EQ(f.sections()[0].name, "");
  EXPECT_EQ(f.sections()[0].entries[0].value, "deg");
  EXPECT_EQ(f.sections()[1].name, "constraint 1");
  ASSERT_EQ(f.sections()[1].entries.size(), 2u);
  EXPECT_EQ(f.sections()[1].entries[1].line, 4);
  EXPECT_EQ(parse_error("units = deg\n"), "x.ini:1: key 'units' outside any [section]");
  EXPECT_EQ(parse_error("[c]\nrow = a\nrow = b\n"),
            "x.ini:3: key 'c.row' = 'b': duplicate key in [c] (first on line 2)");
}
