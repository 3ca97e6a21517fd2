// Runs the built hapticd-hand binary with inputs and checks its output and exit status.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "hapticd/hand_model/constraints.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "test_files.hpp"

namespace hapticd::hand {
namespace {

using hapticd::test::read_file;
using ::testing::HasSubstr;

struct Result {
  int status = -1;
  std::string out;
  std::string err;
};

Result run(const std::string& args, const std::string& input) {
  const std::string dir = ::testing::TempDir();
  const std::string base = dir + "/hh_" + std::to_string(::getpid());
  {
    std::ofstream f(base + ".in");
    f << input;
  }
  const std::string cmd = std::string(HAPTICD_BIN_DIR) + "/hapticd-hand " + args + " < " + base +
                          ".in > " + base + ".out 2> " + base + ".err";
  const int rc = std::system(cmd.c_str());
  Result r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = read_file(base + ".out");
  r.err = read_file(base + ".err");
  return r;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  std::string l;
  while (std::getline(in, l))
    v.push_back(l);
  return v;
}

std::vector<double> numbers(const std::string& csv_line) {
  std::vector<double> v;
  std::istringstream in(csv_line);
  std::string cell;
  while (std::getline(in, cell, ','))
    v.push_back(cell.empty() ? NAN : std::stod(cell));
  return v;
}

std::string header22() {
  std::string h;
  for (std::size_t i = 0; i < kMaxSensors; ++i)
    h += std::string(i ? "," : "") + std::string(sensor_name(static_cast<Sensor>(i)));
  return h;
}

std::string row(const std::vector<double>& deg) {
  std::string r;
  for (std::size_t i = 0; i < deg.size(); ++i)
    r += (i ? "," : "") + std::to_string(deg[i]);
  return r;
}

TEST(HapticdHandCli, JointsListsTheModelInOrder) {
  const Result r = run("joints", "");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto l = lines(r.out);
  ASSERT_EQ(l.size(), kJointCount);
  for (std::size_t i = 0; i < kJointCount; ++i)
    EXPECT_EQ(l[i].substr(0, l[i].find(' ')), joint_name(static_cast<Joint>(i)));
  EXPECT_EQ(l[2], "thumb_ip_flexion rad [-0.785398163, 1.57079633] = [-45, 90] deg");
  EXPECT_EQ(l[20], "palm_arch rad unbounded");
}

TEST(HapticdHandCli, ProjectWritesProjectedRowsAndDistance) {
  std::vector<double> feasible(22, 0.0);
  feasible[static_cast<std::size_t>(Sensor::kIndexPip)] = 30;
  std::vector<double> bad_mp = feasible;
  bad_mp[static_cast<std::size_t>(Sensor::kThumbMp)] = 50;  // range 0..45
  const Result r = run("project", header22() + "\n" + row(feasible) + "\n" + row(bad_mp) + "\n");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto l = lines(r.out);
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[0], header22() + ",distance_deg,violated");
  const auto a = numbers(l[1]);
  ASSERT_EQ(a.size(), 23u);  // 22 angles, distance; violated is empty
  for (std::size_t i = 0; i < 22; ++i)
    EXPECT_NEAR(a[i], feasible[i], 1e-6);
  EXPECT_EQ(a[22], 0.0);
  const auto b = numbers(l[2]);
  EXPECT_NEAR(b[static_cast<std::size_t>(Sensor::kThumbMp)], 45.0, 1e-6);
  EXPECT_NEAR(b[22], 5.0, 1e-6);
  EXPECT_EQ(b[23], 6.0);  // constraint 6 violated
}

TEST(HapticdHandCli, ProjectAcceptsAnyColumnOrderAndDerivesMissingDips) {
  // reversed column order, 18 sensors (no DIP columns)
  std::vector<std::string> names;
  std::vector<double> vals;
  for (std::size_t i = kMaxSensors; i-- > 0;) {
    const auto s = static_cast<Sensor>(i);
    if (s == Sensor::kIndexDip || s == Sensor::kMiddleDip || s == Sensor::kRingDip ||
        s == Sensor::kLittleDip)
      continue;
    names.emplace_back(sensor_name(s));
    vals.push_back(s == Sensor::kRingPip ? 60.0 : 0.0);
  }
  std::string h;
  for (std::size_t i = 0; i < names.size(); ++i)
    h += (i ? "," : "") + names[i];
  const Result r = run("project", h + "\n" + row(vals) + "\n");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto l = lines(r.out);
  ASSERT_EQ(l.size(), 2u);
  const auto a = numbers(l[1]);
  EXPECT_NEAR(a[static_cast<std::size_t>(Sensor::kRingPip)], 60.0, 1e-6);
  EXPECT_NEAR(a[static_cast<std::size_t>(Sensor::kRingDip)], 40.0, 1e-6);  // 2/3 of 60
}

TEST(HapticdHandCli, BadRowsAreNamedAndSkippedUnlessStrict) {
  const std::vector<double> ok(22, 0.0);
  std::string text = header22() + "\n" + row(ok) + "\n";
  text += "1,2,3\n";                                         // line 3: column count
  text += "x" + row(ok).substr(1) + "\n";                    // line 4: not a number
  text += "nan" + row(ok).substr(row(ok).find(',')) + "\n";  // line 5: NaN
  text += row(ok) + "\n";                                    // line 6: fine
  const Result r = run("project", text);
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(lines(r.out).size(), 3u);  // header + 2 good rows
  EXPECT_THAT(r.err, HasSubstr("stdin:3: expected 22 columns, got 3"));
  EXPECT_THAT(r.err, HasSubstr("stdin:4: column 'thumb_rotation'"));
  EXPECT_THAT(r.err, HasSubstr("stdin:5: column 'thumb_rotation': 'nan' is not a finite number"));
  EXPECT_THAT(r.err, HasSubstr("3 bad row(s)"));

  const Result s = run("project --strict", text);
  EXPECT_EQ(s.status, 1);
  EXPECT_EQ(lines(s.out).size(), 2u);  // header + the row before the bad one
  EXPECT_THAT(s.err, HasSubstr("stdin:3:"));
  EXPECT_THAT(s.err, ::testing::Not(HasSubstr("stdin:4:")));
}

TEST(HapticdHandCli, BadHeaderOrFileIsAUsageError) {
  const Result r = run("project", "index_mp,bogus\n1,2\n");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("stdin:1: header: unknown column 'bogus'"));
  const Result m = run("project", "index_mp\n1\n");
  EXPECT_EQ(m.status, 2);
  EXPECT_THAT(m.err, HasSubstr("missing column"));
  const std::string bad_file = ::testing::TempDir() + "/hh_bad_constraints.ini";
  {
    std::ofstream f(bad_file);
    f << "units = deg\n[constraint 1]\nrow = 0 <= index_dop <= 90\n";
  }
  const Result c = run("joints --constraints " + bad_file, "");
  EXPECT_EQ(c.status, 2);
  EXPECT_THAT(c.err, HasSubstr(bad_file + ":3: key 'row'"));
  const Result h = run("project --help", "");
  EXPECT_EQ(h.status, 0);
  EXPECT_THAT(h.out, HasSubstr("22 glove sensor angles"));
}

TEST(HapticdHandCli, FkWritesFingertipsOfTheFlatHand) {
  const Result r = run("fk --hand-length 0.2 --hand-breadth 0.09",
                       header22() + "\n" + row(std::vector<double>(22, 0.0)) + "\n");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto l = lines(r.out);
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0].substr(0, 30), "thumb_x_m,thumb_y_m,thumb_z_m,");
  const auto v = numbers(l[1]);
  ASSERT_EQ(v.size(), 15u);
  const HandGeometry g = HandGeometry::from_hand_size(0.2, 0.09);
  for (std::size_t f = 0; f < kFingerCount; ++f) {
    const double len = g.length_m[f][0] + g.length_m[f][1] + g.length_m[f][2];
    EXPECT_NEAR(v[3 * f], g.base_m[f].x(), 1e-8);
    EXPECT_NEAR(v[3 * f + 1], g.base_m[f].y() + len, 1e-8);
    EXPECT_NEAR(v[3 * f + 2], 0.0, 1e-8);
  }
  // projection first: a thumb IP of 200 deg is posed at 90 unless --no-project
  std::vector<double> bent(22, 0.0);
  bent[static_cast<std::size_t>(Sensor::kThumbIp)] = 200;
  const Result p = run("fk", header22() + "\n" + row(bent) + "\n");
  const Result q = run("fk --no-project", header22() + "\n" + row(bent) + "\n");
  ASSERT_EQ(p.status, 0);
  ASSERT_EQ(q.status, 0);
  EXPECT_NE(lines(p.out)[1], lines(q.out)[1]);
}

// --side left: the left hand's model (not a mirrored pose) gives, for the same angles, each
// fingertip the mirror image of the right's across the sagittal plane (x negated), row by row.
TEST(HapticdHandCli, FkSideLeftMirrorsTheRightHandForTheSameAngles) {
  std::string input = header22() + "\n";
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-30.0, 120.0);
  for (int n = 0; n < 20; ++n) {
    std::vector<double> deg(22);
    for (double& v : deg)
      v = n == 0 ? 0.0 : u(rng);
    input += row(deg) + "\n";
  }
  for (const std::string extra : {"", " --no-project"}) {
    const Result right = run("fk --side right" + extra, input);
    const Result dflt = run("fk" + extra, input);
    const Result left = run("fk --side left" + extra, input);
    const Result old_flag = run("fk --left" + extra, input);
    ASSERT_EQ(right.status, 0) << right.err;
    ASSERT_EQ(left.status, 0) << left.err;
    EXPECT_EQ(right.out, dflt.out);     // right is the default
    EXPECT_EQ(left.out, old_flag.out);  // --left is --side left
    const auto rl = lines(right.out);
    const auto ll = lines(left.out);
    ASSERT_EQ(rl.size(), 21u);
    ASSERT_EQ(ll.size(), rl.size());
    EXPECT_EQ(ll[0], rl[0]);
    for (std::size_t i = 1; i < rl.size(); ++i) {
      const auto r = numbers(rl[i]);
      const auto l = numbers(ll[i]);
      ASSERT_EQ(r.size(), 15u);
      ASSERT_EQ(l.size(), 15u);
      bool any_x = false;
      for (std::size_t k = 0; k < 15; ++k) {
        // x: negated; y, z: equal (to the 9 significant digits written)
        const double want = k % 3 == 0 ? -r[k] : r[k];
        EXPECT_NEAR(l[k], want, 1e-9) << "row " << i << " column " << k;
        any_x = any_x || (k % 3 == 0 && std::abs(r[k]) > 1e-3);
      }
      EXPECT_TRUE(any_x);  // the rows do test the mirror
    }
  }
  const Result bad = run("fk --side both", input);
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("expected right or left"));
  const Result both = run("fk --side right --left", input);
  EXPECT_EQ(both.status, 2);
}

}  // namespace
}  // namespace hapticd::hand
