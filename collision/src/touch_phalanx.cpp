// The phalanx contacts: the deepest contact of each phalanx capsule with the scene, through
// the BVH or through the phalanx's candidate cache, with the exact capsule-triangle test.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "touch_world_impl.hpp"

namespace hapticd::collision {
namespace {

/// Deepest contact of capsule a-b (radius r) with triangle `t` (unit normal `n`), if deeper than
/// `best_depth`: updates best_depth, point (on the triangle) and normal (toward the capsule).
bool capsule_triangle(const btVector3& a, const btVector3& b, double r, const btVector3* t,
                      const btVector3& n, double& best_depth, btVector3& point,
                      btVector3& normal) noexcept {
  const double sa = n.dot(a - t[0]);
  const double sb = n.dot(b - t[0]);
  // Not crossing, a deeper contact needs a distance below r - best_depth: the plane's distance
  // bounds it from below.
  const double left = std::max(0.0, r - best_depth);
  if ((sa > left && sb > left) || (sa < -left && sb < -left)) return false;
  if (sa * sb < 0.0) {  // the axis crosses the plane: through the triangle?
    const btVector3 x = a + (b - a) * (sa / (sa - sb));
    const btVector3 q = detail::closest_point_on_triangle(x, t[0], t[1], t[2]);
    if ((q - x).length2() <= 1e-18) {
      const double depth = r + std::min(std::abs(sa), std::abs(sb));
      if (depth > best_depth) {
        best_depth = depth;
        point = x;
        normal = sa > 0.0 ? n : -n;  // toward the proximal end, where the finger came from
        return true;
      }
      return false;
    }
  }
  double best_d2 = left * left;  // d2 below it: r - distance > best_depth
  btVector3 seg_point(0, 0, 0);
  btVector3 tri_point(0, 0, 0);
  bool near = false;
  auto consider = [&](const btVector3& on_seg, const btVector3& on_tri) {
    const double d2 = (on_seg - on_tri).length2();
    if (d2 < best_d2) {
      best_d2 = d2;
      seg_point = on_seg;
      tri_point = on_tri;
      near = true;
    }
  };
  consider(a, detail::closest_point_on_triangle(a, t[0], t[1], t[2]));
  consider(b, detail::closest_point_on_triangle(b, t[0], t[1], t[2]));
  for (int i = 0; i < 3; ++i) {
    btVector3 c1, c2;
    detail::closest_points_segments(a, b, t[i], t[(i + 1) % 3], c1, c2);
    consider(c1, c2);
  }
  if (!near) return false;
  const double dist = std::sqrt(best_d2);
  const double depth = r - dist;
  if (!(depth > best_depth)) return false;
  best_depth = depth;
  point = tri_point;
  normal = dist > 0.0 ? (seg_point - tri_point) / dist : (sa >= 0.0 ? n : -n);
  return true;
}

}  // namespace

/// Deepest contact of capsule a-b (radius r) with one object (object frame) deeper than
/// best_depth: front-to-back walk of the BVH; a node or triangle is skipped when its bounding
/// sphere is farther from the axis than the radius left over the deepest contact so far
/// (a deeper contact needs a distance below r - best_depth, or a crossing: distance 0).
bool TouchWorld::Impl::capsule_object(const Object& o, const btVector3& a, const btVector3& b,
                                      double r, double& best_depth, btVector3& point,
                                      btVector3& normal) noexcept {
  const btVector3 ab = b - a;
  const double inv_l2 = ab.length2() > 0.0 ? 1.0 / ab.length2() : 0.0;
  const btVector3 lo = vmin(a, b);
  const btVector3 hi = vmax(a, b);
  constexpr double kSlack = 1e-6;  // mm: the crossing test's tolerance and rounding
  auto reach = [&] { return std::max(0.0, r - best_depth) + kSlack; };
  // Lower bound of the distance from the axis to node n's box; false when it is out of reach.
  auto near = [&](const BvhNode& n, double& key) {
    const double e = reach();
    for (int k = 0; k < 3; ++k) {
      if (lo[k] - e > n.centre[k] + n.half[k] || hi[k] + e < n.centre[k] - n.half[k]) {
        return false;
      }
    }
    key = std::sqrt(detail::point_segment_distance2(n.centre, a, ab, inv_l2)) - n.radius;
    return key <= e;
  };
  bool hit = false;
  auto leaf = [&](const BvhNode& n) {
    double key = 0.0;
    if (!near(n, key)) return;
    const Triangle& t = o.triangles[static_cast<std::size_t>(n.triangle)];
    const double e = reach() + t.radius;
    if (t.n.length2() > 0.0 &&
        detail::point_segment_distance2(t.centre(), a, ab, inv_l2) <= e * e &&
        capsule_triangle(a, b, r, t.v, t.n, best_depth, point, normal)) {
      hit = true;
    }
  };
  auto enter = [&](const BvhNode& n) {
    double key = 0.0;
    return near(n, key);
  };
  walk_bvh(o.nodes.data(), leaf, enter, near);
  return hit;
}

bool TouchWorld::Impl::capsule_contact(const SegmentCapsule& c, Contact& out) const noexcept {
  const btVector3 a = to_bt(c.a_m);
  const btVector3 b = to_bt(c.b_m);
  const double r = c.radius_m * kMm;
  const btVector3 lo = vmin(a, b) - btVector3(r, r, r);
  const btVector3 hi = vmax(a, b) + btVector3(r, r, r);
  bool found = false;
  double best = 0.0;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    if (lo.x() > o.aabb_max.x() || hi.x() < o.aabb_min.x() || lo.y() > o.aabb_max.y() ||
        hi.y() < o.aabb_min.y() || lo.z() > o.aabb_max.z() || hi.z() < o.aabb_min.z()) {
      continue;
    }
    btVector3 point, normal;
    double depth = best;
    if (capsule_object(o, o.inverse * a, o.inverse * b, r, depth, point, normal) && depth > best) {
      best = depth;
      found = true;
      out.point_m = metres(o.pose * point);
      out.normal = to_eigen(o.pose.getBasis() * normal);
      out.depth_m = best / kMm;
      out.object = static_cast<std::uint16_t>(i);
    }
  }
  return found;
}

/// capsule_contact over the cache's candidates only: the same result when the capsule lies
/// inside the cache's ball (world, mm).
bool TouchWorld::Impl::capsule_candidates(const ProxyCache& cache, const btVector3& a_w,
                                          const btVector3& b_w, double r,
                                          Contact& out) const noexcept {
  constexpr double kSlack = 1e-6;  // as in capsule_object
  bool found = false;
  double best = 0.0;
  for (std::uint32_t g = 0; g < cache.group_count; ++g) {
    const ProxyCache::Sphere& group = cache.groups[g];
    const Object& o = objects[group.object];
    const btVector3 a = o.inverse * a_w;
    const btVector3 b = o.inverse * b_w;
    const btVector3 ab = b - a;
    const double inv_l2 = ab.length2() > 0.0 ? 1.0 / ab.length2() : 0.0;
    double depth = best;
    btVector3 point, normal;
    bool hit = false;
    auto within = [&](const ProxyCache::Sphere& k) {
      const double e = std::max(0.0, r - depth) + kSlack + k.radius;
      return detail::point_segment_distance2(k.centre, a, ab, inv_l2) <= e * e;
    };
    visit_candidates(cache, group, within, [&](const ProxyCache::Sphere& cand) {
      const Triangle& t = o.triangles[static_cast<std::size_t>(cand.triangle)];
      if (capsule_triangle(a, b, r, t.v, t.n, depth, point, normal)) hit = true;
    });
    if (hit && depth > best) {
      best = depth;
      found = true;
      out.point_m = metres(o.pose * point);
      out.normal = to_eigen(o.pose.getBasis() * normal);
      out.depth_m = best / kMm;
      out.object = group.object;
    }
  }
  return found;
}

/// Phalanx k's contact: from its candidate cache when the capsule lies inside the cache's
/// ball (refilled around it when it does not), else through the BVH.
bool TouchWorld::Impl::phalanx_contact(std::size_t k, const SegmentCapsule& c,
                                       Contact& out) noexcept {
  ProxyCache& cache = phalanx_caches[k];
  if (!config.candidate_cache) {
    ++cache.stats.uncached_sweeps;
    return capsule_contact(c, out);
  }
  const btVector3 a = to_bt(c.a_m);
  const btVector3 b = to_bt(c.b_m);
  const double r = c.radius_m * kMm;
  if (!cover(cache, a, b, r)) {
    ++cache.stats.uncached_sweeps;
    return capsule_contact(c, out);
  }
  ++cache.stats.cached_sweeps;
  return capsule_candidates(cache, a, b, r, out);
}

}  // namespace hapticd::collision
