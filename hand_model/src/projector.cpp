// Exact Euclidean projection onto the constraint polytope: independent blocks, intervals for
// single-sensor blocks, the Goldfarb-Idnani dual active-set method (Hessian = identity) for the
// coupled ones. Goldfarb & Idnani, "A numerically stable dual method for solving strictly convex
// quadratic programs", Math. Programming 27 (1983) 1-33.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "hapticd/common/names.hpp"
#include "hapticd/hand_model/constraints.hpp"

namespace hapticd::hand {
namespace {

constexpr int kN = Projector::kMaxBlockVars;
constexpr int kM = Projector::kMaxBlockRows;

/// A row a.x <= b with ||a|| = 1, sparse, in global Sensor indices.
struct SparseRow {
  std::uint8_t terms = 0;
  std::array<std::uint8_t, kMaxSensors> idx{};
  std::array<double, kMaxSensors> a{};
  double b = 0.0;
  std::uint32_t mask = 0;  ///< constraints it stands for (merged duplicates)

  [[nodiscard]] double eval(const SensorAngles& x) const noexcept {
    double v = -b;
    for (std::uint8_t t = 0; t < terms; ++t)
      v += a[t] * x[idx[t]];
    return v;
  }
};

struct Interval {
  std::uint8_t var = 0;
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
};

struct Block {
  int n = 0;
  int m = 0;
  std::array<std::uint8_t, kN> vars{};
  /// Rows in local variables, sparse: row i has terms[i] entries (idx[i][t], a[i][t]).
  std::array<std::uint8_t, kM> terms{};
  std::array<std::array<std::uint8_t, kN>, kM> idx{};
  std::array<std::array<double, kN>, kM> a{};
  std::array<double, kM> b{};
  std::uint32_t mask = 0;  ///< every constraint with a row in the block

  [[nodiscard]] double eval(int i, const double* x) const noexcept {
    const auto r = static_cast<std::size_t>(i);
    double v = -b[r];
    for (std::uint8_t t = 0; t < terms[r]; ++t)
      v += a[r][t] * x[idx[r][t]];
    return v;
  }
};

enum class SolveStatus { kOk, kInfeasible, kFailed };

/// Cholesky factor of the Gram matrix of the active normals, rebuilt from them (after a drop).
void refactor(const std::array<std::array<double, kN>, kN>& nmat, int q, int n,
              std::array<std::array<double, kN>, kN>& chol) noexcept {
  for (int j = 0; j < q; ++j) {
    const auto sj = static_cast<std::size_t>(j);
    for (int k = 0; k <= j; ++k) {
      const auto sk = static_cast<std::size_t>(k);
      double g = 0.0;
      for (int i = 0; i < n; ++i)
        g += nmat[sj][static_cast<std::size_t>(i)] * nmat[sk][static_cast<std::size_t>(i)];
      for (int h = 0; h < k; ++h)
        g -= chol[sj][static_cast<std::size_t>(h)] * chol[sk][static_cast<std::size_t>(h)];
      chol[sj][sk] = (k == j) ? std::sqrt(std::max(g, 1e-300)) : g / chol[sk][sk];
    }
  }
}

/// min 0.5 |x - x0|^2 s.t. A x <= b (rows of unit norm), from the unconstrained minimum x0.
/// Goldfarb-Idnani with the Hessian the identity: the step direction of a violated row p is the
/// part of its normal orthogonal to the active normals, z = a_p - N r, r = (N^T N)^-1 N^T a_p. The
/// Cholesky factor of N^T N is extended by one row when p joins (that row is the forward solve
/// already done for r) and rebuilt only when a row leaves, which is rare.
SolveStatus solve_block(const Block& blk, double* x, std::uint16_t& iterations) noexcept {
  const int n = blk.n;
  const int max_iter = 4 * (blk.m + n) + 16;
  int q = 0;                       // active rows
  std::array<int, kN> act{};       // their indices
  std::array<double, kN + 1> u{};  // their multipliers (>= 0)
  // Only rows 0..q-1 of these are ever read, each after it is written; not zeroed per call.
  std::array<std::array<double, kN>, kN> nmat;  // NOLINT(cppcoreguidelines-pro-type-member-init)
  std::array<std::array<double, kN>, kN> chol;  // NOLINT(cppcoreguidelines-pro-type-member-init)
  int iter = 0;
  while (true) {
    // The most violated row (ties: lowest index, rows are in canonical order).
    int p = -1;
    double worst = Projector::kFeasTolRad;
    for (int i = 0; i < blk.m; ++i) {
      const double v = blk.eval(i, x);
      if (v > worst) {
        worst = v;
        p = i;
      }
    }
    if (p < 0) return SolveStatus::kOk;
    const auto sp = static_cast<std::size_t>(p);
    std::array<double, kN> ap{};
    for (std::uint8_t t = 0; t < blk.terms[sp]; ++t)
      ap[blk.idx[sp][t]] = blk.a[sp][t];
    double up = 0.0;  // multiplier of p
    while (true) {
      if (++iter > max_iter) return SolveStatus::kFailed;
      ++iterations;
      std::array<double, kN> l{};  // L^-1 N^T a_p
      std::array<double, kN> r{};  // (N^T N)^-1 N^T a_p
      for (int j = 0; j < q; ++j) {
        const auto sj = static_cast<std::size_t>(j);
        double g = 0.0;
        for (std::uint8_t t = 0; t < blk.terms[sp]; ++t)
          g += nmat[sj][blk.idx[sp][t]] * blk.a[sp][t];
        for (int h = 0; h < j; ++h)
          g -= chol[sj][static_cast<std::size_t>(h)] * l[static_cast<std::size_t>(h)];
        l[sj] = g / chol[sj][sj];
      }
      for (int j = q - 1; j >= 0; --j) {
        const auto sj = static_cast<std::size_t>(j);
        double v = l[sj];
        for (int h = j + 1; h < q; ++h)
          v -= chol[static_cast<std::size_t>(h)][sj] * r[static_cast<std::size_t>(h)];
        r[sj] = v / chol[sj][sj];
      }
      std::array<double, kN> z = ap;
      for (int j = 0; j < q; ++j)
        for (int i = 0; i < n; ++i)
          z[static_cast<std::size_t>(i)] -=
              r[static_cast<std::size_t>(j)] *
              nmat[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)];
      double zz = 0.0;
      for (int i = 0; i < n; ++i)
        zz += z[static_cast<std::size_t>(i)] * z[static_cast<std::size_t>(i)];
      double t1 = std::numeric_limits<double>::infinity();  // a multiplier reaches 0
      int k = -1;
      for (int j = 0; j < q; ++j) {
        if (r[static_cast<std::size_t>(j)] > 1e-14) {
          const double t = u[static_cast<std::size_t>(j)] / r[static_cast<std::size_t>(j)];
          if (t < t1) {
            t1 = t;
            k = j;
          }
        }
      }
      const double viol = blk.eval(p, x);
      const double t2 = zz > 1e-20 ? std::max(viol, 0.0) / zz
                                   : std::numeric_limits<double>::infinity();  // p becomes tight
      if (k < 0 && !std::isfinite(t2)) return SolveStatus::kInfeasible;
      const double t = std::min(t1, t2);
      if (std::isfinite(t2))
        for (int i = 0; i < n; ++i)
          x[i] -= t * z[static_cast<std::size_t>(i)];
      for (int j = 0; j < q; ++j)
        u[static_cast<std::size_t>(j)] -= t * r[static_cast<std::size_t>(j)];
      up += t;
      const auto sq = static_cast<std::size_t>(q);
      if (t2 <= t1) {  // full step: p joins the active set
        nmat[sq] = ap;
        for (int j = 0; j < q; ++j)
          chol[sq][static_cast<std::size_t>(j)] = l[static_cast<std::size_t>(j)];
        chol[sq][sq] = std::sqrt(zz);
        act[sq] = p;
        u[sq] = up;
        ++q;
        break;
      }
      // partial step: row act[k] leaves the active set
      for (int j = k; j + 1 < q; ++j) {
        const auto sj = static_cast<std::size_t>(j);
        nmat[sj] = nmat[sj + 1];
        act[sj] = act[sj + 1];
        u[sj] = u[sj + 1];
      }
      --q;
      refactor(nmat, q, n, chol);
    }
  }
}

std::string constraint_list(std::uint32_t mask) {
  std::string s;
  for (int k = 1; k <= kMaxConstraintNumber; ++k) {
    if ((mask >> (k - 1)) & 1U) s += (s.empty() ? "" : ", ") + std::to_string(k);
  }
  return s;
}

}  // namespace

struct Projector::Impl {
  std::vector<SparseRow> rows;  ///< canonical order
  std::vector<Interval> intervals;
  std::vector<Block> blocks;
  SensorAngles rest{};

  /// Projects x (already finite) into y; returns false if a block failed (then set to rest).
  bool solve(const SensorAngles& x, SensorAngles& y, std::uint16_t& iterations,
             SolveStatus* first_bad = nullptr, std::uint32_t* bad_mask = nullptr) const noexcept {
    y = x;
    bool ok = true;
    for (const Interval& iv : intervals)
      y[iv.var] = std::clamp(x[iv.var], iv.lo, iv.hi);
    for (const Block& blk : blocks) {
      std::array<double, kN> v{};
      for (int i = 0; i < blk.n; ++i)
        v[static_cast<std::size_t>(i)] = x[blk.vars[static_cast<std::size_t>(i)]];
      SolveStatus st = solve_block(blk, v.data(), iterations);
      if (st == SolveStatus::kOk) {  // verify: every row to kActiveTolRad (1e-9)
        for (int i = 0; i < blk.m; ++i)
          if (blk.eval(i, v.data()) > kActiveTolRad) st = SolveStatus::kFailed;
      }
      if (st != SolveStatus::kOk) {
        ok = false;
        if (first_bad != nullptr && *first_bad == SolveStatus::kOk) {
          *first_bad = st;
          *bad_mask = blk.mask;
        }
        for (int i = 0; i < blk.n; ++i) {
          const auto g = blk.vars[static_cast<std::size_t>(i)];
          y[g] = rest[g];
        }
        continue;
      }
      for (int i = 0; i < blk.n; ++i)
        y[blk.vars[static_cast<std::size_t>(i)]] = v[static_cast<std::size_t>(i)];
    }
    return ok;
  }
};

namespace {

// Step 1 of the set-up: every row of `set` with a unit normal, sparse.
std::vector<SparseRow> unit_rows(const ConstraintSet& set) {
  const std::string& origin = set.origin();
  std::vector<SparseRow> rows;
  for (const ConstraintRow& cr : set.rows()) {
    double norm2 = 0.0;
    for (double v : cr.a)
      norm2 += v * v;
    const double norm = std::sqrt(norm2);
    if (!(norm > 0.0) || !std::isfinite(norm) || !std::isfinite(cr.b_rad))
      throw std::runtime_error(origin + ":" + std::to_string(cr.line) + ": constraint " +
                               std::to_string(cr.constraint) + ": degenerate row");
    SparseRow r;
    for (std::size_t i = 0; i < kMaxSensors; ++i) {
      if (cr.a[i] != 0.0) {
        r.idx[r.terms] = static_cast<std::uint8_t>(i);
        r.a[r.terms] = cr.a[i] / norm;
        ++r.terms;
      }
    }
    r.b = cr.b_rad / norm;
    r.mask = std::uint32_t{1} << (cr.constraint - 1);
    rows.push_back(r);
  }
  return rows;
}

// Step 2: the rows in a canonical order (dense coefficient vector, then bound), duplicates
// merged: nothing after it depends on the order of the file.
std::vector<SparseRow> canonical_rows(std::vector<SparseRow> rows) {
  auto dense = [](const SparseRow& r) {
    std::array<double, kMaxSensors> d{};
    for (std::uint8_t t = 0; t < r.terms; ++t)
      d[r.idx[t]] = r.a[t];
    return d;
  };
  std::sort(rows.begin(), rows.end(), [&](const SparseRow& x, const SparseRow& y) {
    const auto dx = dense(x);
    const auto dy = dense(y);
    if (dx != dy) return dx < dy;
    if (x.b != y.b) return x.b < y.b;
    return x.mask < y.mask;
  });
  std::vector<SparseRow> merged;
  for (const SparseRow& r : rows) {
    if (!merged.empty()) {
      SparseRow& last = merged.back();
      const auto dl = dense(last);
      const auto dr = dense(r);
      bool same = std::abs(last.b - r.b) <= 1e-12;
      for (std::size_t i = 0; i < kMaxSensors && same; ++i)
        same = std::abs(dl[i] - dr[i]) <= 1e-12;
      if (same) {
        last.mask |= r.mask;
        continue;
      }
    }
    merged.push_back(r);
  }
  return merged;
}

// Step 3: the blocks, sensors joined by rows with two or more terms (union-find); a sensor in
// no such row is an interval.
void build_blocks(const std::vector<SparseRow>& merged, const std::string& origin,
                  std::vector<Interval>& intervals, std::vector<Block>& blocks) {
  std::array<int, kMaxSensors> parent{};
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&parent](int v) {
    while (parent[static_cast<std::size_t>(v)] != v)
      v = parent[static_cast<std::size_t>(v)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
    return v;
  };
  std::array<bool, kMaxSensors> used{};
  for (const SparseRow& r : merged) {
    for (std::uint8_t t = 0; t < r.terms; ++t)
      used[r.idx[t]] = true;
    for (std::uint8_t t = 1; t < r.terms; ++t) {
      const int ra = find(r.idx[0]);
      const int rb = find(r.idx[t]);
      if (ra != rb) parent[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
    }
  }
  for (int root = 0; root < static_cast<int>(kMaxSensors); ++root) {
    if (!used[static_cast<std::size_t>(root)] || find(root) != root) continue;
    std::vector<std::uint8_t> vars;
    for (int v = 0; v < static_cast<int>(kMaxSensors); ++v)
      if (used[static_cast<std::size_t>(v)] && find(v) == root)
        vars.push_back(static_cast<std::uint8_t>(v));
    std::vector<const SparseRow*> block_rows;
    std::uint32_t mask = 0;
    for (const SparseRow& r : merged) {
      if (find(r.idx[0]) == root) {
        block_rows.push_back(&r);
        mask |= r.mask;
      }
    }
    if (vars.size() == 1) {
      Interval iv;
      iv.var = vars[0];
      for (const SparseRow* r : block_rows) {
        const double v = r->b / r->a[0];
        if (r->a[0] > 0.0)
          iv.hi = std::min(iv.hi, v);
        else
          iv.lo = std::max(iv.lo, v);
      }
      if (iv.lo > iv.hi + Projector::kFeasTolRad)
        throw std::runtime_error(origin + ": constraints " + constraint_list(mask) +
                                 ": infeasible (empty range for sensor '" +
                                 std::string(sensor_name(static_cast<Sensor>(iv.var))) + "')");
      if (iv.lo > iv.hi) iv.lo = iv.hi = 0.5 * (iv.lo + iv.hi);
      intervals.push_back(iv);
      continue;
    }
    if (static_cast<int>(vars.size()) > Projector::kMaxBlockVars ||
        static_cast<int>(block_rows.size()) > Projector::kMaxBlockRows)
      throw std::runtime_error(
          origin + ": constraints " + constraint_list(mask) + " couple " +
          std::to_string(vars.size()) + " sensors in " + std::to_string(block_rows.size()) +
          " rows; the projector handles at most " + std::to_string(Projector::kMaxBlockVars) +
          " sensors and " + std::to_string(Projector::kMaxBlockRows) + " rows per coupled block");
    Block blk;
    blk.n = static_cast<int>(vars.size());
    blk.m = static_cast<int>(block_rows.size());
    blk.mask = mask;
    std::copy(vars.begin(), vars.end(), blk.vars.begin());
    for (int i = 0; i < blk.m; ++i) {
      const auto si = static_cast<std::size_t>(i);
      const SparseRow& r = *block_rows[si];
      for (std::uint8_t t = 0; t < r.terms; ++t) {
        const auto local = std::find(vars.begin(), vars.end(), r.idx[t]) - vars.begin();
        blk.idx[si][t] = static_cast<std::uint8_t>(local);
        blk.a[si][t] = r.a[t];
      }
      blk.terms[si] = r.terms;
      blk.b[si] = r.b;
    }
    blocks.push_back(blk);
  }
}

}  // namespace

Projector::Projector(const ConstraintSet& set) : impl_(std::make_unique<Impl>()) {
  const std::string& origin = set.origin();
  impl_->rows = canonical_rows(unit_rows(set));
  build_blocks(impl_->rows, origin, impl_->intervals, impl_->blocks);

  // Step 4: the rest pose, the projection of 0. Its failure is an empty polytope.
  SensorAngles zero{};
  std::uint16_t iters = 0;
  SolveStatus bad = SolveStatus::kOk;
  std::uint32_t bad_mask = 0;
  if (!impl_->solve(zero, impl_->rest, iters, &bad, &bad_mask)) {
    throw std::runtime_error(origin + ": constraints " + constraint_list(bad_mask) +
                             (bad == SolveStatus::kInfeasible
                                  ? ": infeasible (the polytope they define is empty)"
                                  : ": the projection failed numerically"));
  }
}

Projector::~Projector() = default;
Projector::Projector(Projector&&) noexcept = default;
Projector& Projector::operator=(Projector&&) noexcept = default;

const SensorAngles& Projector::rest_pose() const noexcept {
  return impl_->rest;
}

int Projector::coupled_block_count() const noexcept {
  return static_cast<int>(impl_->blocks.size());
}

double Projector::max_violation_rad(const SensorAngles& x) const noexcept {
  double worst = -std::numeric_limits<double>::infinity();
  for (const SparseRow& r : impl_->rows)
    worst = std::max(worst, r.eval(x));
  return worst;
}

void Projector::project(const SensorAngles& in, SensorAngles& out,
                        ProjectionReport& rep) const noexcept {
  rep = ProjectionReport{};
  SensorAngles x = in;
  for (std::size_t i = 0; i < kMaxSensors; ++i) {
    if (!std::isfinite(x[i])) {
      x[i] = impl_->rest[i];
      rep.status = ProjectionStatus::kNonFiniteInput;
    } else if (std::abs(x[i]) > kMaxAbsInputRad) {
      x[i] = impl_->rest[i];
      if (rep.status == ProjectionStatus::kOk) rep.status = ProjectionStatus::kInputOutOfRange;
    }
  }
  SensorAngles y;
  if (!impl_->solve(x, y, rep.iterations) && rep.status == ProjectionStatus::kOk)
    rep.status = ProjectionStatus::kSolverFailed;
  double d2 = 0.0;
  for (std::size_t i = 0; i < kMaxSensors; ++i)
    d2 += (y[i] - x[i]) * (y[i] - x[i]);
  rep.distance_rad = std::sqrt(d2);
  for (const SparseRow& r : impl_->rows) {
    if (std::abs(r.eval(y)) <= kActiveTolRad) rep.active_mask |= r.mask;
    if (r.eval(x) > kFeasTolRad) rep.violated_mask |= r.mask;
  }
  out = y;
}

namespace {
constexpr std::array<std::string_view, 4> kProjectionStatusNames = {
    "ok",
    "non-finite input",
    "input out of range",
    "solver failed",
};
static_assert(kProjectionStatusNames.size() ==
              static_cast<std::size_t>(ProjectionStatus::kSolverFailed) + 1);
}  // namespace

std::string_view to_string(ProjectionStatus s) noexcept {
  return common::name_at(kProjectionStatusNames, s);
}

}  // namespace hapticd::hand
