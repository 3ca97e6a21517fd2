#include "hapticd/force_control/guidance.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "hapticd/common/text.hpp"

namespace hapticd::force {
namespace {

[[noreturn]] void fail_at(const std::string& source, std::size_t line, std::size_t column,
                          const std::string& what) {
  std::ostringstream os;
  os << source << ':' << line << ':' << column << ": " << what;
  throw std::runtime_error(os.str());
}

std::string shown(std::string_view field) {
  constexpr std::size_t kMax = 40;
  std::string s(field.substr(0, kMax));
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  }
  return "'" + s + (field.size() > kMax ? "...'" : "'");
}

/// One CSV field of a line: its text (trimmed) and its 1-based column.
struct Field {
  std::string_view text;
  std::size_t column;
};

/// Splits a line on ',' (at most `max` fields: one more means too many).
std::size_t split_fields(std::string_view line, Field* out, std::size_t max) {
  std::size_t n = 0;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::string_view raw = line.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (n == max) return max + 1;
    std::size_t lead = 0;
    while (lead < raw.size() && (raw[lead] == ' ' || raw[lead] == '\t'))
      ++lead;
    out[n++] = {common::trim(raw), start + lead + 1};
    if (comma == std::string_view::npos) return n;
    start = comma + 1;
  }
}

void require_setting(const char* name, double v, double lo, double hi, bool lo_open) {
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  if (ok) return;
  std::ostringstream os;
  os << "guidance setting '" << name << "' = " << v << ": must be in " << (lo_open ? "(" : "[")
     << lo << ", " << hi << "]";
  throw std::invalid_argument(os.str());
}

}  // namespace

GuidePath::GuidePath(std::vector<Eigen::Vector3d> points_m, double corridor_radius_m,
                     std::string source)
    : points_(std::move(points_m)), radius_m_(corridor_radius_m), source_(std::move(source)) {
  auto fail = [this](const std::string& what) {
    throw std::invalid_argument(source_ + ": " + what);
  };
  if (points_.size() < 2)
    fail("a guide path needs at least 2 points, got " + std::to_string(points_.size()));
  if (points_.size() > kMaxGuidePoints) {
    fail(std::to_string(points_.size()) + " points, at most " + std::to_string(kMaxGuidePoints));
  }
  if (!std::isfinite(radius_m_) || radius_m_ < kMinCorridorRadius_m ||
      radius_m_ > kMaxCorridorRadius_m) {
    std::ostringstream os;
    os << "corridor radius " << radius_m_ << " m: must be in [" << kMinCorridorRadius_m << ", "
       << kMaxCorridorRadius_m << "]";
    fail(os.str());
  }
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const Eigen::Vector3d& p = points_[i];
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > kMaxGuideCoordinate_m) {
      fail("point " + std::to_string(i + 1) + ": coordinates must be finite, within " +
           std::to_string(kMaxGuideCoordinate_m) + " m of the origin");
    }
  }
  segments_.reserve(points_.size() - 1);
  for (std::size_t i = 0; i + 1 < points_.size(); ++i) {
    const Eigen::Vector3d d = points_[i + 1] - points_[i];
    const double len = d.norm();
    if (!(len >= kMinGuideSegment_m)) {
      fail("points " + std::to_string(i + 1) + " and " + std::to_string(i + 2) +
           " are closer than " + std::to_string(kMinGuideSegment_m) + " m");
    }
    segments_.push_back({points_[i], d / len, len, length_m_});
    length_m_ += len;
  }
  order_.resize(segments_.size());
  for (std::size_t i = 0; i < order_.size(); ++i)
    order_[i] = static_cast<std::uint32_t>(i);
  nodes_.reserve(2 * (segments_.size() / kGuideLeafSegments + 1));
  nodes_.push_back({});
  build(0, 0, static_cast<std::uint32_t>(order_.size()), 1);
  if (depth_ > kSearchStack / 2) fail("segment hierarchy too deep");  // median splits: ~log2 n
}

void GuidePath::build(std::uint32_t self, std::uint32_t begin, std::uint32_t end,
                      std::size_t depth) {
  depth_ = std::max(depth_, depth);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  Eigen::Vector3d mid_lo = lo;
  Eigen::Vector3d mid_hi = hi;
  for (std::uint32_t k = begin; k < end; ++k) {
    const std::uint32_t i = order_[k];
    lo = lo.cwiseMin(points_[i]).cwiseMin(points_[i + 1]);
    hi = hi.cwiseMax(points_[i]).cwiseMax(points_[i + 1]);
    const Eigen::Vector3d mid = 0.5 * (points_[i] + points_[i + 1]);
    mid_lo = mid_lo.cwiseMin(mid);
    mid_hi = mid_hi.cwiseMax(mid);
  }
  // Padded by far more than a rounding error of a point on a segment (the box must hold every
  // point visit() can compute, or a tie could be lost), far less than anything felt.
  nodes_[self].lo_m = lo.array() - kBoxPad_m;
  nodes_[self].hi_m = hi.array() + kBoxPad_m;
  if (end - begin <= kGuideLeafSegments) {
    nodes_[self].first = begin;
    nodes_[self].count = end - begin;
    return;
  }
  int axis = 0;
  (mid_hi - mid_lo).maxCoeff(&axis);
  const std::uint32_t half = begin + (end - begin) / 2;
  const auto key = [&](std::uint32_t i) { return points_[i][axis] + points_[i + 1][axis]; };
  std::nth_element(order_.begin() + begin, order_.begin() + half, order_.begin() + end,
                   [&](std::uint32_t a, std::uint32_t b) {
                     return key(a) < key(b) || (key(a) == key(b) && a < b);
                   });
  const auto left = static_cast<std::uint32_t>(nodes_.size());
  nodes_[self].first = left;
  nodes_[self].count = 0;
  nodes_.push_back({});  // the two children side by side; their subtrees after them
  nodes_.push_back({});
  build(left, begin, half, depth + 1);
  build(left + 1, half, end, depth + 1);
}

namespace {

/// Squared distance from `p` to the box [lo, hi] (0 inside); NaN for a non-finite p.
double box_distance2(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                     const Eigen::Vector3d& hi) noexcept {
  const Eigen::Vector3d below = (lo - p).cwiseMax(0.0);
  const Eigen::Vector3d above = (p - hi).cwiseMax(0.0);
  return (below + above).squaredNorm();
}

/// The nearest point of the segments visited, kept in `best` when nearer than it (or as near and
/// earlier in the path: the exhaustive search's tie rule).
struct Nearest {
  const Eigen::Vector3d& p;
  PathPoint best{};
  double best_d2{std::numeric_limits<double>::infinity()};
  std::size_t visited{0};

  void visit(const GuideSegment& s, std::size_t i) noexcept {
    ++visited;
    const double t = std::clamp((p - s.start_m).dot(s.direction), 0.0, s.length_m);
    const Eigen::Vector3d q = s.start_m + t * s.direction;
    const double d2 = (p - q).squaredNorm();
    if (d2 < best_d2 || (d2 == best_d2 && i < best.segment)) {
      best_d2 = d2;
      best.point_m = q;
      best.tangent = s.direction;
      best.arc_m = s.arc_m + t;
      best.segment = i;
    }
  }

  PathPoint finish(const std::vector<GuideSegment>& segments) noexcept {
    if (!std::isfinite(best_d2)) {
      best.distance_m = std::numeric_limits<double>::quiet_NaN();
      best.point_m = segments.front().start_m;
      best.tangent = segments.front().direction;
      best.arc_m = 0.0;
      best.segment = 0;
      return best;
    }
    best.distance_m = std::sqrt(best_d2);
    return best;
  }
};

}  // namespace

PathPoint GuidePath::nearest(const Eigen::Vector3d& p, std::size_t hint,
                             std::size_t* visited) const noexcept {
  Nearest n{p};
  const std::size_t first = hint < segments_.size() ? hint : 0;
  n.visit(segments_[first], first);
  // Depth first, the nearer child first; each entry keeps the bound it was pushed with (the
  // best may have improved since). The stack holds at most one entry per level plus one.
  struct Entry {
    std::uint32_t node;
    double d2;
  };
  std::array<Entry, kSearchStack> stack;
  std::size_t top = 0;
  stack[top++] = {0, box_distance2(p, nodes_[0].lo_m, nodes_[0].hi_m)};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 > n.best_d2) continue;
    const Node& node = nodes_[e.node];
    if (node.count > 0) {
      for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
        const std::uint32_t i = order_[k];
        if (i != first) n.visit(segments_[i], i);
      }
      continue;
    }
    const std::uint32_t a = node.first;
    const std::uint32_t b = node.first + 1;
    const double da = box_distance2(p, nodes_[a].lo_m, nodes_[a].hi_m);
    const double db = box_distance2(p, nodes_[b].lo_m, nodes_[b].hi_m);
    // A NaN bound (a non-finite p) is pushed too: every segment is then visited, none is kept.
    const bool a_first = !(db < da);
    const Entry near{a_first ? a : b, a_first ? da : db};
    const Entry far{a_first ? b : a, a_first ? db : da};
    if (!(far.d2 > n.best_d2)) stack[top++] = far;
    if (!(near.d2 > n.best_d2)) stack[top++] = near;
  }
  if (visited != nullptr) *visited = n.visited;
  return n.finish(segments_);
}

PathPoint GuidePath::nearest_exhaustive(const Eigen::Vector3d& p) const noexcept {
  Nearest n{p};
  for (std::size_t i = 0; i < segments_.size(); ++i)
    n.visit(segments_[i], i);
  return n.finish(segments_);
}

GuidePath parse_guide_path(std::string_view text, const std::string& source) {
  std::vector<Eigen::Vector3d> points;
  double radius = 0.0;
  enum class Expect { kRadius, kHeader, kPoints } expect = Expect::kRadius;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    std::string_view line =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    for (std::size_t i = 0; i < line.size(); ++i) {
      const auto c = static_cast<unsigned char>(line[i]);
      if ((c < 0x20 && c != '\t') || c == 0x7f) {
        fail_at(source, line_no, i + 1, "control byte " + std::to_string(c) + " in the file");
      }
    }
    const std::string_view body = common::trim(line);
    if (body.empty() || body.front() == '#') continue;
    Field f[4];
    const std::size_t n = split_fields(line, f, 3);
    switch (expect) {
      case Expect::kRadius: {
        if (n != 2 || f[0].text != "corridor_radius_m") {
          fail_at(source, line_no, f[0].column,
                  "expected 'corridor_radius_m,R' as the first line, got " + shown(body));
        }
        const auto r = common::parse_double(f[1].text);
        if (!r || *r < kMinCorridorRadius_m || *r > kMaxCorridorRadius_m) {
          std::ostringstream os;
          os << "corridor_radius_m = " << shown(f[1].text) << ": a number of metres in ["
             << kMinCorridorRadius_m << ", " << kMaxCorridorRadius_m << "]";
          fail_at(source, line_no, f[1].column, os.str());
        }
        radius = *r;
        expect = Expect::kHeader;
        break;
      }
      case Expect::kHeader:
        if (n != 3 || f[0].text != "x_m" || f[1].text != "y_m" || f[2].text != "z_m") {
          fail_at(source, line_no, f[0].column,
                  "expected the header 'x_m,y_m,z_m', got " + shown(body));
        }
        expect = Expect::kPoints;
        break;
      case Expect::kPoints: {
        if (n != 3) {
          const std::size_t col = n > 3 ? f[2].column + f[2].text.size() : f[n - 1].column;
          fail_at(source, line_no, col,
                  "expected 3 fields x_m,y_m,z_m, got " + std::string(n > 3 ? "more" : "fewer"));
        }
        if (points.size() == kMaxGuidePoints) {
          fail_at(source, line_no, 1, "more than " + std::to_string(kMaxGuidePoints) + " points");
        }
        Eigen::Vector3d p;
        for (int k = 0; k < 3; ++k) {
          const auto v = common::parse_double(f[k].text);
          if (!v || std::abs(*v) > kMaxGuideCoordinate_m) {
            fail_at(source, line_no, f[k].column,
                    std::string(1, static_cast<char>('x' + k)) + "_m = " + shown(f[k].text) +
                        ": a finite number of metres within +/-" +
                        std::to_string(kMaxGuideCoordinate_m).substr(0, 3));
          }
          p[k] = *v;
        }
        if (!points.empty() && (p - points.back()).norm() < kMinGuideSegment_m) {
          fail_at(source, line_no, f[0].column,
                  "the same point as the line before (closer than 0.1 mm)");
        }
        points.push_back(p);
        break;
      }
    }
  }
  if (expect != Expect::kPoints || points.size() < 2) {
    fail_at(source, line_no + 1, 1,
            expect == Expect::kRadius ? std::string("no 'corridor_radius_m,R' line")
            : expect == Expect::kHeader
                ? std::string("no 'x_m,y_m,z_m' header")
                : "at least 2 points needed, got " + std::to_string(points.size()));
  }
  return GuidePath(std::move(points), radius, source);
}

GuidePath load_guide_path(const std::string& path) {
  return parse_guide_path(common::read_text_file(path, kMaxGuideFileBytes), path);
}

void validate_guide_settings(const GuideSettings& s) {
  require_setting("stiffness_n_per_m", s.stiffness_n_per_m, 0.0, kMaxGuideStiffness_n_per_m, false);
  require_setting("damping_n_s_per_m", s.damping_n_s_per_m, 0.0, 50.0, false);
  require_setting("pull_n", s.pull_n, 0.0, kMaxGuidePull_n, false);
  require_setting("max_force_n", s.max_force_n, 0.0, kMaxGuideForce_n, true);
}

GuideForce guide_force(const GuidePath& path, const GuideSettings& s, const Eigen::Vector3d& p_m,
                       const Eigen::Vector3d& v_m_s, std::size_t hint) noexcept {
  GuideForce out;
  if (!p_m.allFinite() || !v_m_s.allFinite()) {
    out.distance_m = std::numeric_limits<double>::quiet_NaN();
    out.inside = false;
    return out;
  }
  const PathPoint near = path.nearest(p_m, hint);
  const double r = path.corridor_radius_m();
  out.distance_m = near.distance_m;
  out.segment = near.segment;
  out.arc_m = near.arc_m;
  out.inside = near.distance_m <= r;
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  const double free_m = kGuideFreeFraction * r;
  if (near.distance_m > free_m) {
    const Eigen::Vector3d toward = (near.point_m - p_m) / near.distance_m;  // d > free_m > 0
    // A unilateral wall: the spring on the excess plus damping of the radial speed (moving
    // away adds, moving back takes off), never pushing outward.
    const double away_speed = -v_m_s.dot(toward);
    const double push =
        s.stiffness_n_per_m * (near.distance_m - free_m) + s.damping_n_s_per_m * away_speed;
    f = std::max(0.0, push) * toward;
  }
  if (s.pull_n > 0.0) {
    // Faded out over the last corridor radius of the path, and outside the corridor over one
    // more radius: a hand far off is brought back first.
    const double to_end = path.length_m() - near.arc_m;
    const double end_fade = std::clamp(to_end / r, 0.0, 1.0);
    const double off_fade = std::clamp(2.0 - near.distance_m / r, 0.0, 1.0);
    f += s.pull_n * end_fade * off_fade * near.tangent;
  }
  const double n = f.norm();
  if (n > s.max_force_n) f *= s.max_force_n / n;
  out.force_n = f;
  return out;
}

Eigen::Vector3d without_push_into(const Eigen::Vector3d& force_n, const Eigen::Vector3d* normals,
                                  std::size_t count) noexcept {
  Eigen::Vector3d f = force_n;
  for (int pass = 0; pass < 4; ++pass) {
    bool pushes = false;
    for (std::size_t i = 0; i < count; ++i) {
      const double along = f.dot(normals[i]);
      if (along < 0.0) {
        f -= along * normals[i];
        pushes = true;
      }
    }
    if (!pushes) return f;
  }
  // Still pushing into one after 4 passes (normals that box the force in): nothing is safe.
  for (std::size_t i = 0; i < count; ++i) {
    if (f.dot(normals[i]) < -1e-12) return Eigen::Vector3d::Zero();
  }
  return f;
}

}  // namespace hapticd::force
