// hapticd-soak's report text (tools/hapticd-soak/report_text.hpp, report.cpp): printf_text has no
// length cap, and a report line with a long fault note stays whole, its newline included.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "report_text.hpp"
#include "soak.hpp"

namespace hapticd::soak {
namespace {

TEST(SoakReportText, PrintfTextFormatsWhateverTheLength) {
  EXPECT_EQ(printf_text("%s %llu %.2f", "seed", ull(UINT64_MAX), 3.14159),
            "seed 18446744073709551615 3.14");
  EXPECT_EQ(printf_text("nothing to format"), "nothing to format");
  EXPECT_EQ(printf_text("%s", ""), "");
  const std::string long_text(5000, 'x');
  EXPECT_EQ(printf_text("[%s]", long_text.c_str()), "[" + long_text + "]");
}

TEST(SoakReportText, ALongFaultNoteKeepsItsLineWhole) {
  SoakReport r;
  r.started_utc = "2026-12-24T15:00:00Z";
  FaultRecord f;
  f.kind = "glove_silence";
  f.at_s = 12.5;
  f.recovery_s = 0.25;
  f.note = std::string(700, 'n');
  r.faults.push_back(f);
  const std::string text = format_text(r);
  const std::string line =
      "    12.50 s  glove_silence               ok   recovery   250.0 ms  stale no  " + f.note +
      "\n";
  EXPECT_NE(text.find("faults:\n" + line + "recovery: 1 faults,"), std::string::npos) << text;
}

}  // namespace
}  // namespace hapticd::soak
