// The projection against the definition: KKT conditions, an independent textbook solver
// (Dykstra's alternating projections), order independence, allocation-free, bad input.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "hapticd/hand_model/constraints.hpp"
#include "test_files.hpp"
#include "test_helpers.hpp"

namespace hapticd::hand {
namespace {

using test::kDeg;

struct Dense {
  Eigen::MatrixXd a;  // rows x 22
  Eigen::VectorXd b;
};

Dense dense_rows(const ConstraintSet& set) {
  Dense d;
  d.a.resize(static_cast<Eigen::Index>(set.rows().size()), kMaxSensors);
  d.b.resize(static_cast<Eigen::Index>(set.rows().size()));
  for (std::size_t i = 0; i < set.rows().size(); ++i) {
    const ConstraintRow& r = set.rows()[i];
    for (std::size_t j = 0; j < kMaxSensors; ++j)
      d.a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = r.a[j];
    d.b[static_cast<Eigen::Index>(i)] = r.b_rad;
  }
  return d;
}

Eigen::VectorXd vec(const SensorAngles& s) {
  return Eigen::Map<const Eigen::VectorXd>(s.data(), kMaxSensors);
}

/// Lawson & Hanson (1974) non-negative least squares: min |C l - d| s.t. l >= 0.
Eigen::VectorXd nnls(const Eigen::MatrixXd& c, const Eigen::VectorXd& d) {
  const Eigen::Index n = c.cols();
  Eigen::VectorXd l = Eigen::VectorXd::Zero(n);
  std::vector<bool> passive(static_cast<std::size_t>(n), false);
  for (int outer = 0; outer < 10 * static_cast<int>(n) + 10; ++outer) {
    const Eigen::VectorXd w = c.transpose() * (d - c * l);
    Eigen::Index best = -1;
    double wmax = 1e-13;
    for (Eigen::Index j = 0; j < n; ++j)
      if (!passive[static_cast<std::size_t>(j)] && w[j] > wmax) wmax = w[j], best = j;
    if (best < 0) break;
    passive[static_cast<std::size_t>(best)] = true;
    while (true) {
      std::vector<Eigen::Index> p;
      for (Eigen::Index j = 0; j < n; ++j)
        if (passive[static_cast<std::size_t>(j)]) p.push_back(j);
      Eigen::MatrixXd cp(c.rows(), static_cast<Eigen::Index>(p.size()));
      for (std::size_t k = 0; k < p.size(); ++k)
        cp.col(static_cast<Eigen::Index>(k)) = c.col(p[k]);
      const Eigen::VectorXd zp = cp.completeOrthogonalDecomposition().solve(d);
      Eigen::VectorXd z = Eigen::VectorXd::Zero(n);
      for (std::size_t k = 0; k < p.size(); ++k)
        z[p[k]] = zp[static_cast<Eigen::Index>(k)];
      bool all_pos = true;
      for (Eigen::Index j : p)
        all_pos = all_pos && z[j] > 0;
      if (all_pos) {
        l = z;
        break;
      }
      double alpha = 1.0;
      for (Eigen::Index j : p)
        if (z[j] <= 0) alpha = std::min(alpha, l[j] / (l[j] - z[j]));
      l += alpha * (z - l);
      for (Eigen::Index j : p)
        if (l[j] <= 1e-15) passive[static_cast<std::size_t>(j)] = false, l[j] = 0;
    }
  }
  return l;
}

/// Dykstra's alternating projection onto the intersection of the half-spaces (textbook,
/// Boyle & Dykstra 1986), run until the iterate stops moving.
Eigen::VectorXd dykstra(const Dense& d, const Eigen::VectorXd& x0, bool& converged) {
  converged = false;
  const Eigen::Index m = d.a.rows();
  Eigen::VectorXd x = x0;
  Eigen::MatrixXd inc = Eigen::MatrixXd::Zero(kMaxSensors, m);
  for (int sweep = 0; sweep < 200000; ++sweep) {
    const Eigen::VectorXd before = x;
    const Eigen::MatrixXd inc_before = inc;
    for (Eigen::Index i = 0; i < m; ++i) {
      const Eigen::VectorXd y = x + inc.col(i);
      const auto ai = d.a.row(i).transpose();
      const double v = ai.dot(y) - d.b[i];
      const Eigen::VectorXd py = v > 0 ? Eigen::VectorXd(y - v / ai.squaredNorm() * ai) : y;
      inc.col(i) = y - py;
      x = py;
    }
    // converged when the whole state (iterate and increments) is a fixed point
    if ((x - before).norm() + (inc - inc_before).norm() < 1e-15) {
      converged = true;
      break;
    }
  }
  return x;
}

class ProjectorTest : public ::testing::Test {
 protected:
  ConstraintSet set_ = ConstraintSet::load(test::shipped_constraints_path());
  Projector proj_{set_};
  Dense rows_ = dense_rows(set_);
};

TEST(ProjectionStatus, EveryStatusHasItsName) {
  const std::string names[] = {"ok", "non-finite input", "input out of range", "solver failed",
                               "unknown"};
  for (std::uint8_t i = 0; i < std::size(names); ++i)
    EXPECT_EQ(to_string(static_cast<ProjectionStatus>(i)), names[i]) << int{i};
}

TEST_F(ProjectorTest, BlocksAreDetectedFromTheFile) {
  // The four MP flexions and three spreads (constraints 3, 4, 10-14) form one coupled block.
  EXPECT_EQ(proj_.coupled_block_count(), 1);
  for (double v : proj_.rest_pose())
    EXPECT_EQ(v, 0.0);  // the flat hand is feasible
}

TEST_F(ProjectorTest, KktConditionsHoldOnRandomInputs) {
  std::mt19937_64 rng(20240601);
  int moved = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    const auto [in, out, rep] = test::project_random(proj_, rng);
    ASSERT_EQ(rep.status, ProjectionStatus::kOk);
    const Eigen::VectorXd x = vec(in);
    const Eigen::VectorXd y = vec(out);
    // primal feasibility, to 1e-9 rad
    const Eigen::VectorXd slack = rows_.a * y - rows_.b;
    ASSERT_LE(slack.maxCoeff(), 1e-9) << "trial " << trial;
    // stationarity with non-negative multipliers on the tight rows (complementary slackness)
    std::vector<Eigen::Index> tight;
    for (Eigen::Index i = 0; i < slack.size(); ++i)
      if (slack[i] > -1e-9) tight.push_back(i);
    Eigen::MatrixXd c(kMaxSensors, static_cast<Eigen::Index>(tight.size()));
    for (std::size_t k = 0; k < tight.size(); ++k)
      c.col(static_cast<Eigen::Index>(k)) = rows_.a.row(tight[k]).transpose();
    const Eigen::VectorXd g = x - y;  // = sum lambda_i a_i, lambda >= 0
    if (tight.empty()) {
      ASSERT_LE(g.norm(), 1e-12);
    } else {
      const Eigen::VectorXd lambda = nnls(c, g);
      ASSERT_LE((c * lambda - g).norm(), 1e-9 * (1.0 + g.norm())) << "trial " << trial;
    }
    ASSERT_NEAR(rep.distance_rad, g.norm(), 1e-12);
    // masks: active = rows tight at the output, violated = rows the input broke
    std::uint32_t active = 0;
    std::uint32_t violated = 0;
    const Eigen::VectorXd in_slack = rows_.a * x - rows_.b;
    for (Eigen::Index i = 0; i < slack.size(); ++i) {
      const std::uint32_t b = 1u << (set_.rows()[static_cast<std::size_t>(i)].constraint - 1);
      if (std::abs(slack[i]) <= 1e-9) active |= b;
      if (in_slack[i] > 1e-12) violated |= b;
    }
    ASSERT_EQ(rep.active_mask, active);
    ASSERT_EQ(rep.violated_mask, violated);
    moved += rep.distance_rad > 0 ? 1 : 0;
  }
  EXPECT_GT(moved, 4000);  // the inputs really exercised the constraints
}

TEST_F(ProjectorTest, AgreesWithDykstraAndIsNearest) {
  std::mt19937_64 rng(99);
  int compared = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const auto [in, out, rep] = test::project_random(proj_, rng);
    bool converged = false;
    const Eigen::VectorXd ref = dykstra(rows_, vec(in), converged);
    if (!converged) continue;  // Dykstra converges slowly near degenerate vertices
    ++compared;
    ASSERT_LE((rows_.a * ref - rows_.b).maxCoeff(), 1e-9);
    ASSERT_LE((vec(out) - ref).norm(), 1e-7) << "trial " << trial;
    // never farther than the reference (up to its own infeasibility)
    ASSERT_LE(rep.distance_rad, (ref - vec(in)).norm() + 1e-9);
  }
  EXPECT_GE(compared, 80);
}

TEST_F(ProjectorTest, NotFartherThanAnyFeasiblePoint) {
  std::mt19937_64 rng(5);
  std::vector<SensorAngles> feasible;
  while (feasible.size() < 200) {
    feasible.push_back(test::project_random(proj_, rng).out);
  }
  for (int trial = 0; trial < 500; ++trial) {
    const auto [in, out, rep] = test::project_random(proj_, rng);
    for (const SensorAngles& f : feasible)
      ASSERT_LE(rep.distance_rad, (vec(f) - vec(in)).norm() + 1e-12);
  }
}

TEST_F(ProjectorTest, FeasibleInputIsUnchanged) {
  std::mt19937_64 rng(11);
  int n = 0;
  for (int trial = 0; trial < 20000 && n < 500; ++trial) {
    SensorAngles in = test::random_input(rng);
    if (proj_.max_violation_rad(in) > 0.0) {
      // pull an infeasible sample strictly inside: halfway to the projection of a blend
      SensorAngles p;
      ProjectionReport r;
      proj_.project(in, p, r);
      for (std::size_t i = 0; i < kMaxSensors; ++i)
        in[i] = 0.5 * p[i] + 0.5 * proj_.rest_pose()[i];
    }
    if (proj_.max_violation_rad(in) > 0.0) continue;
    ++n;
    SensorAngles out;
    ProjectionReport rep;
    proj_.project(in, out, rep);
    ASSERT_EQ(out, in);  // bit for bit
    ASSERT_EQ(rep.distance_rad, 0.0);
    ASSERT_EQ(rep.violated_mask, 0u);
    ASSERT_EQ(rep.status, ProjectionStatus::kOk);
  }
  EXPECT_EQ(n, 500);
}

/// The shipped file with its sections and the rows inside each section shuffled, and every
/// chain written the other way round ("a <= x <= b" as "b >= x >= a").
std::string shuffled_file(const std::string& text, std::mt19937_64& rng) {
  std::istringstream in(text);
  std::string line;
  std::string head;
  std::vector<std::pair<std::string, std::vector<std::string>>> sections;
  while (std::getline(in, line)) {
    if (line.rfind("[constraint", 0) == 0) {
      sections.push_back({line, {}});
    } else if (sections.empty()) {
      head += line + "\n";
    } else if (line.rfind("row =", 0) == 0) {
      std::string expr = line.substr(5);
      // reverse a "<=" chain by swapping its outer parts
      std::vector<std::string> parts;
      std::size_t pos = 0;
      while (true) {
        const auto le = expr.find("<=", pos);
        parts.push_back(expr.substr(pos, le == std::string::npos ? std::string::npos : le - pos));
        if (le == std::string::npos) break;
        pos = le + 2;
      }
      std::string rev;
      for (std::size_t i = parts.size(); i-- > 0;)
        rev += parts[i] + (i > 0 ? " >= " : "");
      sections.back().second.push_back("row = " + rev);
    } else {
      sections.back().second.push_back(line);
    }
  }
  std::shuffle(sections.begin(), sections.end(), rng);
  std::string out = head;
  for (auto& [hdr, lines] : sections) {
    std::shuffle(lines.begin(), lines.end(), rng);
    out += hdr + "\n";
    for (const auto& l : lines)
      out += l + "\n";
  }
  return out;
}

TEST_F(ProjectorTest, ResultDoesNotDependOnConstraintOrder) {
  const std::string text = hapticd::test::read_file(test::shipped_constraints_path());
  std::mt19937_64 rng(3);
  for (int variant = 0; variant < 5; ++variant) {
    const std::string shuffled = shuffled_file(text, rng);
    const ConstraintSet other_set = ConstraintSet::parse(shuffled, "shuffled");
    ASSERT_EQ(other_set.rows().size(), set_.rows().size());
    const Projector other(other_set);
    for (int trial = 0; trial < 1000; ++trial) {
      const SensorAngles in = test::random_input(rng);
      SensorAngles a;
      SensorAngles b;
      ProjectionReport ra;
      ProjectionReport rb;
      proj_.project(in, a, ra);
      other.project(in, b, rb);
      for (std::size_t i = 0; i < kMaxSensors; ++i)
        ASSERT_NEAR(a[i], b[i], 1e-12);
      ASSERT_EQ(ra.active_mask, rb.active_mask);
      ASSERT_EQ(ra.violated_mask, rb.violated_mask);
    }
  }
}

TEST_F(ProjectorTest, AllocatesNothingPerCall) {
  std::mt19937_64 rng(17);
  std::vector<SensorAngles> inputs(2000);
  for (auto& s : inputs)
    s = test::random_input(rng);
  inputs[0][3] = std::nan("");
  SensorAngles out;
  ProjectionReport rep;
  double sum = 0.0;
  const hapticd::test::ThreadAllocationScope scope;
  for (const auto& s : inputs) {
    proj_.project(s, out, rep);
    sum += rep.distance_rad;
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GT(sum, 0.0);
}

TEST_F(ProjectorTest, BadInputGivesAStatusAndASafeOutput) {
  std::mt19937_64 rng(23);
  const double bad[] = {std::nan(""), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity(), 1e9};
  for (double v : bad) {
    for (std::size_t i = 0; i < kMaxSensors; ++i) {
      SensorAngles in = test::random_input(rng);
      in[i] = v;
      SensorAngles out;
      ProjectionReport rep;
      proj_.project(in, out, rep);
      EXPECT_EQ(rep.status, std::isfinite(v) ? ProjectionStatus::kInputOutOfRange
                                             : ProjectionStatus::kNonFiniteInput);
      for (double o : out)
        ASSERT_TRUE(std::isfinite(o));
      EXPECT_LE(proj_.max_violation_rad(out), 1e-9);
      EXPECT_TRUE(std::isfinite(rep.distance_rad));
    }
  }
  SensorAngles all_nan;
  all_nan.fill(std::nan(""));
  SensorAngles out;
  ProjectionReport rep;
  proj_.project(all_nan, out, rep);
  EXPECT_EQ(out, proj_.rest_pose());
  EXPECT_EQ(rep.status, ProjectionStatus::kNonFiniteInput);
}

TEST_F(ProjectorTest, ReportsViolatedAndActiveConstraints) {
  SensorAngles in{};
  test::at(in, Sensor::kIndexMp) = 120 * kDeg;  // beyond 3, 11 (<= 90 and <= middle + 25), 12, 10
  SensorAngles out;
  ProjectionReport rep;
  proj_.project(in, out, rep);
  const auto bit = [](int k) { return std::uint32_t{1} << (k - 1); };
  EXPECT_EQ(rep.violated_mask, bit(3) | bit(10) | bit(11) | bit(12));
  EXPECT_NE(rep.active_mask & bit(11), 0u);
  EXPECT_GT(rep.distance_rad, 0.0);
  // out is in place too
  SensorAngles same = in;
  proj_.project(same, same, rep);
  EXPECT_EQ(same, out);
}

}  // namespace
}  // namespace hapticd::hand
