// Guidance: a virtual fixture that keeps the hand near a guide path (docs/EXPLORATION.md,
// "Guidance"). A guide path is an ordered polyline in scene coordinates with a corridor radius,
// loaded from a CSV file (config/paths/README.md). While guidance is on, the force controller adds
// to the wrist force a soft wall holding the corridor (zero within half its radius; from there a
// spring-damper on the distance, toward the nearest point of the path) and an
// optional gentle pull along the path. The sum goes through the same peak, thermal, ramp, rate
// and passivity limits and fault-to-zero as the contact forces.
//
// Set-up (loading, building) throws; the per-tick members are noexcept and allocate nothing.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace hapticd::force {

/// Bounds of a guide path file.
inline constexpr std::size_t kMaxGuidePoints = 10000;
inline constexpr double kMinCorridorRadius_m = 0.002;
inline constexpr double kMaxCorridorRadius_m = 0.2;
inline constexpr double kMinGuideSegment_m = 1e-4;  ///< consecutive points closer are an error
inline constexpr double kMaxGuideCoordinate_m = 5.0;
inline constexpr std::size_t kMaxGuideFileBytes = 1 << 20;

/// At most this many segments in a leaf of GuidePath's segment hierarchy.
inline constexpr std::size_t kGuideLeafSegments = 4;

/// One precomputed segment of a path: from `start` along the unit `direction` for `length_m`;
/// `arc_m` is the path length before it.
struct GuideSegment {
  Eigen::Vector3d start_m{Eigen::Vector3d::Zero()};
  Eigen::Vector3d direction{Eigen::Vector3d::UnitX()};
  double length_m{0.0};
  double arc_m{0.0};
};

/// The nearest point of a path to a query point.
struct PathPoint {
  Eigen::Vector3d point_m{Eigen::Vector3d::Zero()};   ///< on the polyline
  Eigen::Vector3d tangent{Eigen::Vector3d::UnitX()};  ///< unit, along the path's order
  double distance_m{0.0};                             ///< from the query point
  double arc_m{0.0};                                  ///< path length up to point_m
  std::size_t segment{0};
};

class GuidePath {
 public:
  /// Throws std::invalid_argument naming `source` when there are fewer than two points, more than
  /// kMaxGuidePoints, a non-finite or too large coordinate, two consecutive points closer than
  /// kMinGuideSegment_m, or a radius outside [kMinCorridorRadius_m, kMaxCorridorRadius_m].
  GuidePath(std::vector<Eigen::Vector3d> points_m, double corridor_radius_m, std::string source);

  /// The nearest point of the polyline to `p`. Exact, and the same point a search of every
  /// segment in order finds (of equally near segments, the first). The segments are in a bounding
  /// volume hierarchy built here (axis-aligned boxes, split at the median of the segments'
  /// middles along the longest side, at most kGuideLeafSegments per leaf); a box farther than
  /// the best so far is skipped, the nearer child visited first. `hint` (a segment index, e.g.
  /// the last tick's) is tried first, which makes the bound tight at once for a hand that moves
  /// little per tick; any hint gives the same point. `visited`, if given, receives the number of
  /// segments whose distance was computed (the cost). noexcept, no allocation. A non-finite `p`
  /// gives a non-finite distance.
  [[nodiscard]] PathPoint nearest(const Eigen::Vector3d& p, std::size_t hint = 0,
                                  std::size_t* visited = nullptr) const noexcept;
  /// The same, by visiting every segment in order (the reference the hierarchy is tested
  /// against; linear in the segments).
  [[nodiscard]] PathPoint nearest_exhaustive(const Eigen::Vector3d& p) const noexcept;

  [[nodiscard]] const std::vector<Eigen::Vector3d>& points_m() const noexcept { return points_; }
  [[nodiscard]] const std::vector<GuideSegment>& segments() const noexcept { return segments_; }
  [[nodiscard]] double corridor_radius_m() const noexcept { return radius_m_; }
  [[nodiscard]] double length_m() const noexcept { return length_m_; }
  [[nodiscard]] const std::string& source() const noexcept { return source_; }

  /// The same path with every point mapped by `map` (e.g. the scene's view: scale about a point);
  /// the corridor radius stays (it is about the hand, which is not scaled). Throws as the
  /// constructor.
  template <typename Map>
  [[nodiscard]] GuidePath mapped(Map&& map) const {
    std::vector<Eigen::Vector3d> pts;
    pts.reserve(points_.size());
    for (const Eigen::Vector3d& p : points_)
      pts.push_back(map(p));
    return GuidePath(std::move(pts), radius_m_, source_);
  }

 private:
  std::vector<Eigen::Vector3d> points_;
  std::vector<GuideSegment> segments_;
  /// A node of the segment hierarchy: a box holding its segments; a leaf holds
  /// order_[first, first + count), an inner node (count 0) has its children at first, first + 1.
  struct Node {
    Eigen::Vector3d lo_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d hi_m = Eigen::Vector3d::Zero();
    std::uint32_t first = 0;
    std::uint32_t count = 0;
  };
  void build(std::uint32_t node, std::uint32_t begin, std::uint32_t end, std::size_t depth);
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> order_;  ///< segment indices, grouped by leaf
  std::size_t depth_{0};              ///< of the hierarchy (the search's stack is fixed)
  static constexpr std::size_t kSearchStack = 128;
  static constexpr double kBoxPad_m = 1e-9;
  double radius_m_;
  double length_m_{0.0};
  std::string source_;
};

/// Parses a guide path CSV (format in config/paths/README.md). `source` names it in errors, which
/// are std::runtime_error "SOURCE:LINE:COLUMN: what" (column 1-based, of the offending field).
[[nodiscard]] GuidePath parse_guide_path(std::string_view text, const std::string& source);
/// Reads and parses a guide path file (at most kMaxGuideFileBytes).
[[nodiscard]] GuidePath load_guide_path(const std::string& path);

/// How strongly the fixture acts. Defaults: gentle enough to resist (a user pushing 3 N leaves the
/// corridor by 1 cm), stiff enough to lead a relaxed hand.
struct GuideSettings {
  double stiffness_n_per_m{300.0};  ///< wall spring past the corridor's free half
  double damping_n_s_per_m{3.0};    ///< on the radial speed, where the spring acts
  double pull_n{0.0};               ///< along the path's tangent, in [0, kMaxGuidePull_n]
  double max_force_n{3.0};          ///< the fixture's own cap (the device's peak applies too)
};
inline constexpr double kMaxGuideStiffness_n_per_m = 2000.0;
inline constexpr double kMaxGuidePull_n = 2.0;
inline constexpr double kMaxGuideForce_n = 8.0;

/// Throws std::invalid_argument naming the field and value when a setting is non-finite or out
/// of its range (stiffness [0, 2000] N/m, damping [0, 50] N s/m, pull [0, 2] N, cap (0, 8] N).
void validate_guide_settings(const GuideSettings& s);

/// One guidance: a path and its settings, immutable once built (the daemon hands it to the servo
/// thread whole; the controller keeps a pointer while it is in force).
struct Guidance {
  GuidePath path;
  GuideSettings settings;
  bool on{true};  ///< false: guidance off (the controller ramps the last one down)
  /// True when this replaces the guidance in force with the same path seen in another view
  /// (the scene rescaled): the ramp continues where it is instead of starting over.
  bool continues{false};
};

/// The fixture leaves the hand free within this fraction of the corridor's radius; from there the
/// wall's spring acts, so that at the corridor's edge it already holds k (1 - f) r against a hand
/// pushing out (3 N at the default 300 N/m and a 2 cm corridor). A spring starting only at the
/// edge would let any steady push take the hand out of the corridor.
inline constexpr double kGuideFreeFraction = 0.5;

/// What the fixture does at one point, before the controller's limits.
struct GuideForce {
  Eigen::Vector3d force_n{Eigen::Vector3d::Zero()};
  double distance_m{0.0};  ///< from the path
  bool inside{true};       ///< within the corridor
  double arc_m{0.0};       ///< path length up to the nearest point: where along the path it is
  std::size_t segment{0};  ///< the nearest segment (the next call's hint)
};

/// The fixture's force on the guided point at `p` moving at `v`:
///   past the free part of the corridor (d > f r, f = kGuideFreeFraction): k (d - f r) + b v_away
///   toward the nearest point, v_away the speed away from the path (negative when coming back),
///   never outward (the wall is unilateral);
///   within f r: nothing from the wall;
///   plus `pull_n` along the tangent, faded out over the last corridor radius of the path (the
///   tour ends at its last point) and over the corridor's width outside it (a hand far off is
///   brought back first, not dragged along);
///   the whole capped at max_force_n. A non-finite p or v gives zero (the controller faults on
///   non-finite input). noexcept, no allocation.
[[nodiscard]] GuideForce guide_force(const GuidePath& path, const GuideSettings& settings,
                                     const Eigen::Vector3d& p_m, const Eigen::Vector3d& v_m_s,
                                     std::size_t hint = 0) noexcept;

/// Removes from `force` every component that pushes into a surface in contact: for each unit
/// `normal` (the direction the surface pushes, from its contact force) with force . normal < 0,
/// that component is removed. Repeated over the normals until none pushes in (at most 4 passes;
/// then zero). So guidance can slide the hand along a surface or lift it off, never press it in.
/// `normals` has `count` entries; noexcept, no allocation.
[[nodiscard]] Eigen::Vector3d without_push_into(const Eigen::Vector3d& force_n,
                                                const Eigen::Vector3d* normals,
                                                std::size_t count) noexcept;

}  // namespace hapticd::force
