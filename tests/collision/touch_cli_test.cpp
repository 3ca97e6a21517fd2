// hapticd-touch from the outside: --describe, a path through the thin shell, bad input, meshes
// through hapticd-mesh-import.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "shell_output.hpp"

namespace fs = std::filesystem;

namespace {

using CliRun = hapticd::test::ShellRun;

CliRun run(const std::string& args, bool with_stderr = false) {
  return hapticd::test::shell_output(std::string(HAPTICD_BIN_DIR) + "/hapticd-touch " + args +
                                     (with_stderr ? " 2>&1" : " 2>/dev/null"));
}

fs::path temp_file(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("hapticd_touch_cli_" + name);
  std::ofstream(p) << text;
  return p;
}

std::vector<double> vec(const nlohmann::json& j) {
  return j.is_array() ? j.get<std::vector<double>>() : std::vector<double>{};
}

const std::string kScene = std::string("--scene ") + HAPTICD_DEMO_SCENE;

}  // namespace

TEST(TouchCli, DescribeListsObjectsWithWorldBounds) {
  const CliRun r = run(kScene + " --describe");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto scene = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_TRUE(scene.is_object()) << r.out;
  std::vector<std::string> names;
  nlohmann::json shell;
  for (const auto& o : scene.at("objects")) {
    names.push_back(o.at("name").get<std::string>());
    if (names.back() == "shell") shell = o;
  }
  EXPECT_EQ(names, (std::vector<std::string>{"sculpture", "shell"})) << r.out;
  // demo.ini places the shell at x = 0.3 m; the sheet is 200 mm wide.
  ASSERT_TRUE(shell.is_object()) << r.out;
  const std::vector<double> mn = vec(shell.at("bounds_m").at("min"));
  const std::vector<double> mx = vec(shell.at("bounds_m").at("max"));
  ASSERT_EQ(mn.size(), 3u);
  ASSERT_EQ(mx.size(), 3u);
  EXPECT_NEAR(mn[0], 0.2, 1e-6);
  EXPECT_NEAR(mx[0], 0.4, 1e-6);
  EXPECT_NEAR(mx[1] - mn[1], 0.15, 1e-6);
}

TEST(TouchCli, FingertipDrivenThroughTheShellStaysOnTop) {
  // Straight down through the shell at 1 m/s (1 kHz samples), from 5 cm above to 5 cm below.
  std::string csv = "t,x,y,z\n";
  for (int i = 0; i <= 100; ++i) {
    csv += std::to_string(i * 0.001) + ",0.33,0.47," + std::to_string(0.1 - 0.001 * i) + "\n";
  }
  const fs::path path = temp_file("down.csv", csv);
  const CliRun r = run(kScene + " --json --path " + path.string());
  ASSERT_EQ(r.status, 0) << r.out;
  std::istringstream lines(r.out);
  std::string line;
  int n = 0, contacts = 0;
  double first_contact_z = 0.0;
  while (std::getline(lines, line)) {
    ++n;
    const auto step = nlohmann::json::parse(line, nullptr, false);
    ASSERT_TRUE(step.is_object()) << line;
    const std::vector<double> proxy = vec(step.at("proxy"));
    const std::vector<double> force = vec(step.at("force"));
    ASSERT_EQ(proxy.size(), 3u) << line;
    ASSERT_EQ(force.size(), 3u) << line;
    if (step.at("contact").is_null()) {
      EXPECT_EQ(force[2], 0.0);
      continue;
    }
    ++contacts;
    ASSERT_EQ(step.at("contact").value("object", ""), "shell") << line;
    const std::vector<double> normal = vec(step.at("contact").at("normal"));
    ASSERT_EQ(normal.size(), 3u);
    EXPECT_GT(normal[2], 0.5) << line;  // the upper side of the sheet
    EXPECT_GT(force[2], 0.0) << line;   // pushes the finger back up
    if (contacts == 1) first_contact_z = proxy[2];
    EXPECT_GT(proxy[2], first_contact_z - 0.02) << line;  // slides, never drops through
  }
  EXPECT_EQ(n, 101);
  EXPECT_GT(contacts, 30);
  std::remove(path.c_str());
}

TEST(TouchCli, TextOutputAndErrors) {
  const fs::path ok = temp_file("ok.csv", "t, x, y, z\r\n0,0,0,1\r\n0.001,0,0,1.001\r\n");
  const CliRun text = run(kScene + " --path " + ok.string());
  ASSERT_EQ(text.status, 0);
  EXPECT_NE(text.out.find("t=0.001000 proxy=(0.000000, 0.000000, 1.001000)"), std::string::npos)
      << text.out;
  EXPECT_NE(text.out.find("contact=none"), std::string::npos);

  const fs::path bad = temp_file("bad.csv", "t,x,y,z\n0,0,0,0\n\n0.1,0,zero,0\n");
  CliRun r = run(kScene + " --path " + bad.string(), true);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find(bad.string() + ":4: field 3 'zero': not a finite number"), std::string::npos)
      << r.out;
  const fs::path few = temp_file("few.csv", "t,x,y,z\n0,0,0\n");
  r = run(kScene + " --path " + few.string(), true);
  EXPECT_NE(r.out.find(few.string() + ":2: expected 4"), std::string::npos) << r.out;
  const fs::path back = temp_file("back.csv", "t,x,y,z\n0.1,0,0,0\n0.1,0,0,0\n");
  r = run(kScene + " --path " + back.string(), true);
  EXPECT_NE(r.out.find(back.string() + ":3: t must increase"), std::string::npos) << r.out;
  const fs::path nan = temp_file("nan.csv", "t,x,y,z\n0,nan,0,0\n");
  r = run(kScene + " --path " + nan.string(), true);
  EXPECT_NE(r.out.find(nan.string() + ":2: field 2 'nan': not a finite number"), std::string::npos)
      << r.out;
  const fs::path header = temp_file("header.csv", "time,x,y,z\n0,0,0,0\n");
  r = run(kScene + " --path " + header.string(), true);
  EXPECT_NE(r.out.find(header.string() + ":1: expected the header"), std::string::npos) << r.out;
  r = run("--scene /nonexistent/scene.ini --describe", true);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("/nonexistent/scene.ini"), std::string::npos) << r.out;
  // Meshes go through hapticd-mesh-import: a missing one is an error naming it and the mesh; the
  // assimp PLY hang (tests/collision/data) is killed at --mesh-import-timeout-s.
  r = run(kScene + " --describe --mesh-importer /nonexistent/importer", true);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(
      r.out.find("demo-sculpture.ply: cannot start the mesh importer '/nonexistent/importer'"),
      std::string::npos)
      << r.out;
  const fs::path hang = temp_file(
      "hang.ini",
      std::string("[scene]\n[object.x]\nmesh = ") + HAPTICD_SOURCE_DIR +
          "/tests/collision/data/assimp-ply-hang.ply\nunits = m\nstiffness_n_per_m = 5\n");
  r = run("--scene " + hang.string() + " --describe --mesh-import-timeout-s 0.5", true);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("assimp-ply-hang.ply: mesh import timed out after 0.5 s"), std::string::npos)
      << r.out;
  for (const auto& p : {ok, bad, few, back, nan, header, hang})
    std::remove(p.c_str());
}
