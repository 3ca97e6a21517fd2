// The candidate caches: the triangles near a proxy or a phalanx gathered from the BVH into a
// ball, and the sweep that answers from them while the query stays inside the ball.
#include <cstdint>

#include "touch_world_impl.hpp"

namespace hapticd::collision {

/// Gathers the candidates of the ball (c, radius), world mm.
void TouchWorld::Impl::refill(ProxyCache& cache, const btVector3& c, double radius) const noexcept {
  ++cache.stats.refills;
  cache.valid = false;
  cache.centre = c;
  cache.radius = radius;
  cache.count = 0;
  cache.cluster_count = 0;
  cache.group_count = 0;
  const double reach = radius + 1e-6;  // mm of slack for rounding
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    const btVector3 q = vmin(vmax(c, o.aabb_min), o.aabb_max);
    if ((q - c).length2() > reach * reach) continue;
    const std::uint32_t first_cluster = cache.cluster_count;
    const btVector3 co = o.inverse * c;
    const BvhNode* nodes = o.nodes.data();
    auto near = [&](const btVector3& centre, double r) {
      const double e = reach + r;
      return (centre - co).length2() <= e * e;
    };
    bool full = false;  // a candidate did not fit: the cache stays invalid
    // A cluster (a leaf, or a subtree of up to kClusterNodes nodes) in reach: its leaves in
    // reach, then the cluster itself when it has any.
    auto gather = [&](const BvhNode& n) {
      const std::uint32_t begin = cache.count;
      for (const BvhNode* leaf = &n; leaf != &n + n.size; ++leaf) {
        if (leaf->triangle < 0) continue;
        const Triangle& t = o.triangles[static_cast<std::size_t>(leaf->triangle)];
        if (!(t.n.length2() > 0.0) || !near(t.centre(), t.radius)) continue;
        if (cache.count == kCacheCapacity) {
          full = true;
          return;
        }
        ProxyCache::Sphere& k = cache.triangles[cache.count++];
        k.centre = t.centre();
        k.radius = t.radius;
        k.triangle = leaf->triangle;
      }
      if (cache.count > begin) {
        ProxyCache::Sphere& k = cache.clusters[cache.cluster_count++];
        k.centre = n.centre;
        k.radius = n.radius;
        k.begin = begin;
        k.end = cache.count;
      }
    };
    walk_bvh(
        nodes,
        [&](const BvhNode& n) {
          if (!full && near(n.centre, n.radius)) gather(n);
        },
        [&](const BvhNode& n) {
          if (full || !near(n.centre, n.radius)) return false;
          if (n.size > kClusterNodes) return true;
          gather(n);
          return false;
        },
        // Both children, each tested when reached; the nearer one first, so candidates come
        // roughly nearest first.
        [&](const BvhNode& child, double& key) {
          key = (child.centre - co).length2();
          return true;
        });
    if (full) return;
    if (cache.cluster_count > first_cluster) {
      ProxyCache::Sphere& g = cache.groups[cache.group_count++];
      g.object = static_cast<std::uint16_t>(i);
      g.begin = first_cluster;
      g.end = cache.cluster_count;
    }
  }
  cache.valid = true;
}

/// Makes `cache` cover the segment a-b thickened by r (a sweep or a capsule): when that leaves
/// the cache's ball, refills the cache around it, unless it is backing off after an overflow.
/// Returns whether the cache can answer the query (false: walk the BVH).
bool TouchWorld::Impl::cover(ProxyCache& cache, const btVector3& a, const btVector3& b,
                             double r) noexcept {
  const double inner = cache.radius - r;
  const bool inside = inner >= 0.0 && (a - cache.centre).length2() <= inner * inner &&
                      (b - cache.centre).length2() <= inner * inner;
  if (!inside) {
    if (cache.backoff > 0) {
      --cache.backoff;
    } else {
      refill(cache, (a + b) * 0.5,
             r + 0.5 * (b - a).length() + config.candidate_cache_margin_m * kMm);
      if (!cache.valid) cache.backoff = kOverflowBackoff;
    }
  }
  return cache.valid;
}

/// sweep_world over the cache's candidates only: the same result when the swept sphere lies
/// inside the cache's ball.
TouchWorld::Impl::WorldHit TouchWorld::Impl::sweep_candidates(const ProxyCache& cache,
                                                              const btVector3& from,
                                                              const btVector3& to,
                                                              double r) const noexcept {
  WorldHit best;
  int best_tri = -1;
  for (std::uint32_t g = 0; g < cache.group_count; ++g) {
    const ProxyCache::Sphere& group = cache.groups[g];
    const Object& o = objects[group.object];
    const btVector3 p = o.inverse * from;
    const btVector3 d = o.inverse * to - p;
    double t_best = best.t;
    int tri = -1;
    btVector3 seg = d * t_best;
    double inv_l2 = seg.length2() > 0.0 ? 1.0 / seg.length2() : 0.0;
    auto within = [&](const ProxyCache::Sphere& k) {
      const double reach = r + k.radius;
      return detail::point_segment_distance2(k.centre, p, seg, inv_l2) <= reach * reach;
    };
    visit_candidates(cache, group, within, [&](const ProxyCache::Sphere& cand) {
      const Triangle& t = o.triangles[static_cast<std::size_t>(cand.triangle)];
      double th = 0.0;
      if (detail::sweep_sphere_triangle(p, d, r, t.v[0], t.v[1], t.v[2], t.n, t_best, th) &&
          th <= t_best) {
        t_best = th;
        tri = cand.triangle;
        seg = d * t_best;
        inv_l2 = seg.length2() > 0.0 ? 1.0 / seg.length2() : 0.0;
      }
    });
    if (tri >= 0 && (!best.hit || t_best < best.t)) {
      best.hit = true;
      best.t = t_best;
      best.object = group.object;
      best_tri = tri;
    }
  }
  return finish_hit(best, best_tri, from, to);
}

}  // namespace hapticd::collision
