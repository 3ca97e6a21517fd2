// Runs hapticd-calib-eval on a small population and checks the ordering of the methods.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "shell_output.hpp"

namespace {

std::string run(const std::string& args, int* status = nullptr) {
  const auto r = hapticd::test::shell_output(std::string(HAPTICD_BIN_DIR) + "/hapticd-calib-eval " +
                                             args + " 2>&1");
  if (status != nullptr) *status = r.status;
  return r.out;
}

struct Result {
  double rms = -1;
  double p95 = -1;
  std::map<std::string, double> group_rms;
  double tip_rms = -1;
  double tip_p95 = -1;
  std::map<std::string, double> tip_finger_rms;
  double pinch_rms = -1;
  double pinch_p95 = -1;
  std::map<std::string, double> pinch_finger_p95;
};

std::map<std::string, Result> parse(const std::string& json) {
  std::map<std::string, Result> out;
  const auto j = nlohmann::json::parse(json, nullptr, false);
  if (!j.is_object() || !j.contains("methods")) return out;
  for (const auto& [name, m] : j.at("methods").items()) {
    Result r;
    r.rms = m.at("rms_deg").get<double>();
    r.p95 = m.at("p95_deg").get<double>();
    for (const auto& [group, g] : m.at("groups").items())
      r.group_rms[group] = g.at("rms_deg").get<double>();
    r.tip_rms = m.at("fingertip").at("rms_mm").get<double>();
    r.tip_p95 = m.at("fingertip").at("p95_mm").get<double>();
    for (const auto& [finger, f] : m.at("fingertip").at("fingers").items())
      r.tip_finger_rms[finger] = f.at("rms_mm").get<double>();
    r.pinch_rms = m.at("pinch").at("rms_mm").get<double>();
    r.pinch_p95 = m.at("pinch").at("p95_mm").get<double>();
    for (const auto& [finger, f] : m.at("pinch").at("fingers").items())
      r.pinch_finger_p95[finger] = f.at("p95_mm").get<double>();
    out[name] = r;
  }
  return out;
}

TEST(CalibEval, JsonHasEveryMethodAndGroup) {
  int status = -1;
  const auto json = run("--hands 12 --test-poses 20 --seed 3 --json", &status);
  ASSERT_EQ(status, 0) << json;
  const auto r = parse(json);
  for (const char* m : {"factory", "vendor-two-pose", "paper-seven-pose", "seven-pose-default",
                        "least-squares", "weighted", "opposition"}) {
    ASSERT_EQ(r.count(m), 1u) << m << "\n" << json;
    EXPECT_GT(r.at(m).rms, 0.0);
    EXPECT_GE(r.at(m).p95, r.at(m).rms * 0.5);
    EXPECT_EQ(r.at(m).group_rms.size(), 4u) << m;
    // Fingertips: every finger, in mm; the pinch gap for the four fingers the thumb touches.
    EXPECT_GT(r.at(m).tip_rms, 0.5) << m;
    EXPECT_GE(r.at(m).tip_p95, r.at(m).tip_rms * 0.5) << m;
    EXPECT_EQ(r.at(m).tip_finger_rms.size(), 5u) << m;
    EXPECT_GT(r.at(m).pinch_rms, 0.0) << m;
    EXPECT_EQ(r.at(m).pinch_finger_p95.size(), 4u) << m;
  }
}

TEST(CalibEval, MethodsAreOrderedAsExpected) {
  const auto json = run("--hands 16 --test-poses 20 --seed 5 --json");
  const auto r = parse(json);
  ASSERT_EQ(r.size(), 7u) << json;
  // Both baselines are clearly worse than the paper's seven poses.
  EXPECT_GT(r.at("factory").rms, 1.5 * r.at("paper-seven-pose").rms) << json;
  EXPECT_GT(r.at("vendor-two-pose").rms, 1.5 * r.at("paper-seven-pose").rms) << json;
  // The vendor calibration leaves the thumb at factory defaults: no better there.
  EXPECT_NEAR(r.at("vendor-two-pose").group_rms.at("thumb"), r.at("factory").group_rms.at("thumb"),
              1e-9);
  // Using every target beats the two-point solution; the weighted method is the best.
  EXPECT_LT(r.at("least-squares").rms, r.at("seven-pose-default").rms) << json;
  EXPECT_LE(r.at("weighted").rms, r.at("least-squares").rms * 1.02) << json;
  EXPECT_LT(r.at("weighted").rms, r.at("paper-seven-pose").rms) << json;
  // The project's palm-arch pairing (a1, g1) beats the paper's (b1, g1).
  EXPECT_LT(r.at("seven-pose-default").group_rms.at("palm_arch"),
            r.at("paper-seven-pose").group_rms.at("palm_arch"));
}

TEST(CalibEval, FingertipFiguresFollowTheJointFigures) {
  const auto r = parse(run("--hands 16 --test-poses 20 --seed 5 --json"));
  ASSERT_EQ(r.size(), 7u);
  // Tens of millimetres off with factory values, a few with any seven-pose method.
  EXPECT_GT(r.at("factory").tip_rms, 12.0);
  EXPECT_LT(r.at("weighted").tip_rms, 0.5 * r.at("factory").tip_rms);
  EXPECT_LT(r.at("weighted").pinch_p95, 0.5 * r.at("factory").pinch_p95);
  // The vendor calibration fits the index alone: its index tip beats factory, its thumb does not.
  EXPECT_LT(r.at("vendor-two-pose").tip_finger_rms.at("index"),
            r.at("factory").tip_finger_rms.at("index"));
  EXPECT_NEAR(r.at("vendor-two-pose").tip_finger_rms.at("thumb"),
              r.at("factory").tip_finger_rms.at("thumb"), 1e-9);
}

TEST(CalibEval, OppositionBeatsWeightedOnFingertipsAndPinch) {
  for (const char* seed : {"5", "6"}) {
    const auto json = run(std::string("--hands 30 --test-poses 20 --json --seed ") + seed);
    const auto r = parse(json);
    ASSERT_EQ(r.size(), 7u) << json;
    EXPECT_LT(r.at("opposition").tip_rms, r.at("weighted").tip_rms) << "seed " << seed;
    EXPECT_LT(r.at("opposition").pinch_p95, r.at("weighted").pinch_p95) << "seed " << seed;
    EXPECT_LE(r.at("opposition").rms, r.at("weighted").rms) << "seed " << seed;
  }
}

TEST(CalibEval, DeterministicForASeedAndSensitiveToIt) {
  const auto a = run("--hands 4 --test-poses 5 --seed 9 --json");
  const auto b = run("--hands 4 --test-poses 5 --seed 9 --json");
  const auto c = run("--hands 4 --test-poses 5 --seed 10 --json");
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(CalibEval, MoreExecutionErrorMeansMoreError) {
  const auto lo = parse(run("--hands 10 --test-poses 10 --seed 2 --execution-error-deg 2 --json"));
  const auto hi = parse(run("--hands 10 --test-poses 10 --seed 2 --execution-error-deg 12 --json"));
  ASSERT_EQ(lo.size(), 7u);
  ASSERT_EQ(hi.size(), 7u);
  EXPECT_LT(lo.at("weighted").rms, hi.at("weighted").rms);
  EXPECT_LT(lo.at("paper-seven-pose").rms, hi.at("paper-seven-pose").rms);
}

TEST(CalibEval, TableAndBadArguments) {
  int status = -1;
  const auto table = run("--hands 2 --test-poses 2", &status);
  EXPECT_EQ(status, 0);
  EXPECT_NE(table.find("paper-seven-pose"), std::string::npos);
  EXPECT_NE(table.find("flexion rms/p95"), std::string::npos);
  EXPECT_NE(table.find("pinch p95 per finger"), std::string::npos);
  EXPECT_NE(table.find("opposition"), std::string::npos);
  run("--sensors 20", &status);
  EXPECT_NE(status, 0);
  const auto missing = run("--config-dir /nonexistent", &status);
  EXPECT_NE(status, 0);
  EXPECT_NE(missing.find("/nonexistent/calibration/cyberglove.ini"), std::string::npos) << missing;
}

}  // namespace
