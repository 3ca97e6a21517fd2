// The query BVH: Bullet's quantized BVH of each object copied out and checked once, and the
// sphere sweep that walks it front to back (the proxies' path when their cache cannot answer).
#include <BulletCollision/CollisionShapes/btOptimizedBvh.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "touch_world_impl.hpp"

namespace hapticd::collision {
namespace {

/// Earliest time in [0, t_max] at which a sphere of radius r moving along p + d t can touch the
/// box (centre c, half extents h): a slab test against the box grown by r on every side (a
/// superset of the box grown by a sphere). False when it cannot within t_max. `inv_d` holds
/// 1 / d per axis (0 where d is 0).
bool sweep_reaches_box(const btVector3& p, const btVector3& d, const btVector3& inv_d, double r,
                       double t_max, const btVector3& c, const btVector3& h,
                       double& t_enter) noexcept {
  double t0 = 0.0;
  double t1 = t_max;
  for (int k = 0; k < 3; ++k) {
    const double lo = c[k] - h[k] - r;
    const double hi = c[k] + h[k] + r;
    if (d[k] == 0.0) {
      if (p[k] < lo || p[k] > hi) return false;
      continue;
    }
    double a = (lo - p[k]) * inv_d[k];
    double b = (hi - p[k]) * inv_d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);  // a NaN (0 * inf) leaves the bound as it was: conservative
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  t_enter = t0;
  return true;
}

}  // namespace

/// Copies `shape`'s quantized BVH into nodes/triangles and checks its structure; throws.
void build_query_bvh(btBvhTriangleMeshShape& shape, const std::vector<btScalar>& vertices,
                     const std::vector<int>& indices, const std::string& name,
                     std::vector<BvhNode>& nodes, std::vector<Triangle>& triangles) {
  const std::size_t count = indices.size() / 3;
  triangles.resize(count);
  for (std::size_t t = 0; t < count; ++t) {
    Triangle& tri = triangles[t];
    for (int k = 0; k < 3; ++k) {
      const auto base = static_cast<std::size_t>(indices[3 * t + static_cast<std::size_t>(k)]) * 3;
      tri.v[k] = btVector3(vertices[base], vertices[base + 1], vertices[base + 2]);
    }
    const btVector3 n = (tri.v[1] - tri.v[0]).cross(tri.v[2] - tri.v[0]);
    const double len = n.length();
    tri.n = len > 0.0 ? n / len : btVector3(0, 0, 0);
    const btVector3 centre = (tri.v[0] + tri.v[1] + tri.v[2]) / 3.0;
    tri.c[0] = centre.x();
    tri.c[1] = centre.y();
    tri.c[2] = centre.z();
    tri.radius = std::sqrt(std::max({(tri.v[0] - centre).length2(), (tri.v[1] - centre).length2(),
                                     (tri.v[2] - centre).length2()}));
  }
  btOptimizedBvh* bvh = shape.getOptimizedBvh();
  auto fail = [&name](const std::string& why) {
    return SceneError("object '" + name + "': " + why);
  };
  if (bvh == nullptr || !bvh->isQuantized()) throw fail("Bullet built no quantized BVH");
  const auto& q = bvh->getQuantizedNodeArray();
  if (q.size() == 0) throw fail("empty BVH");
  const int total = q[0].isLeafNode() ? 1 : q[0].getEscapeIndex();
  if (total < 1 || total > q.size()) throw fail("BVH root out of range");
  nodes.resize(static_cast<std::size_t>(total));
  for (int i = 0; i < total; ++i) {
    const btQuantizedBvhNode& qn = q[i];
    const btVector3 lo = bvh->unQuantize(qn.m_quantizedAabbMin);
    const btVector3 hi = bvh->unQuantize(qn.m_quantizedAabbMax);
    BvhNode& n = nodes[static_cast<std::size_t>(i)];
    n.centre = (lo + hi) * 0.5;
    n.half = (hi - lo) * 0.5;
    n.radius = n.half.length();
    if (qn.isLeafNode()) {
      if (qn.getPartId() != 0 || static_cast<std::size_t>(qn.getTriangleIndex()) >= count) {
        throw fail("BVH leaf names a triangle that does not exist");
      }
      n.triangle = qn.getTriangleIndex();
    } else {
      n.size = qn.getEscapeIndex();
    }
  }
  // Every subtree must be its node plus two adjacent child subtrees, every triangle one leaf,
  // and the depth within what the queries' stacks hold.
  std::vector<std::pair<int, int>> stack{{0, 0}};
  std::vector<char> seen(count, 0);
  std::size_t leaves = 0;
  while (!stack.empty()) {
    const auto [i, depth] = stack.back();
    stack.pop_back();
    const BvhNode& n = nodes[static_cast<std::size_t>(i)];
    if (depth > kMaxBvhDepth) throw fail("BVH deeper than " + std::to_string(kMaxBvhDepth));
    if (n.triangle >= 0) {
      if (seen[static_cast<std::size_t>(n.triangle)]++ != 0) throw fail("BVH leaf repeated");
      ++leaves;
      continue;
    }
    const int left = i + 1;
    if (n.size < 3 || i + n.size > total) throw fail("BVH subtree out of range");
    const int right = left + nodes[static_cast<std::size_t>(left)].size;
    if (right >= i + n.size || right + nodes[static_cast<std::size_t>(right)].size != i + n.size) {
      throw fail("BVH children do not tile their parent");
    }
    stack.emplace_back(left, depth + 1);
    stack.emplace_back(right, depth + 1);
  }
  if (leaves != count) throw fail("BVH does not hold every triangle once");
}

/// Earliest touching triangle of a sphere moving p + d t, t in [0, best_t], in one object
/// (object frame): front-to-back walk of the BVH, each node culled by the sweep's slab test
/// with the best time found so far, each triangle by its bounding sphere, then the exact test.
bool TouchWorld::Impl::sweep_object(const Object& o, const btVector3& p, const btVector3& d,
                                    double r, double& best_t, int& best_tri) noexcept {
  const btVector3 inv(d.x() != 0.0 ? 1.0 / d.x() : 0.0, d.y() != 0.0 ? 1.0 / d.y() : 0.0,
                      d.z() != 0.0 ? 1.0 / d.z() : 0.0);
  bool hit = false;
  btVector3 seg = d * best_t;
  double inv_l2 = seg.length2() > 0.0 ? 1.0 / seg.length2() : 0.0;
  auto leaf = [&](const BvhNode& n) {
    const Triangle& t = o.triangles[static_cast<std::size_t>(n.triangle)];
    const double reach = r + t.radius;
    if (detail::point_segment_distance2(t.centre(), p, seg, inv_l2) > reach * reach) return;
    double th = 0.0;
    if (t.n.length2() > 0.0 &&
        detail::sweep_sphere_triangle(p, d, r, t.v[0], t.v[1], t.v[2], t.n, best_t, th) &&
        th <= best_t) {
      best_t = th;
      best_tri = n.triangle;
      hit = true;
      seg = d * best_t;
      inv_l2 = seg.length2() > 0.0 ? 1.0 / seg.length2() : 0.0;
    }
  };
  auto enter = [&](const BvhNode& n) {
    double te = 0.0;
    const double reach = r + n.radius;
    return detail::point_segment_distance2(n.centre, p, seg, inv_l2) <= reach * reach &&
           sweep_reaches_box(p, d, inv, r, best_t, n.centre, n.half, te);
  };
  auto child = [&](const BvhNode& c, double& t_enter) {
    return sweep_reaches_box(p, d, inv, r, best_t, c.centre, c.half, t_enter);
  };
  walk_bvh(o.nodes.data(), leaf, enter, child);
  return hit;
}

TouchWorld::Impl::WorldHit TouchWorld::Impl::sweep_world(const btVector3& from, const btVector3& to,
                                                         double r) const noexcept {
  WorldHit best;
  const btVector3 lo = vmin(from, to) - btVector3(r, r, r);
  const btVector3 hi = vmax(from, to) + btVector3(r, r, r);
  int best_tri = -1;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    if (lo.x() > o.aabb_max.x() || hi.x() < o.aabb_min.x() || lo.y() > o.aabb_max.y() ||
        hi.y() < o.aabb_min.y() || lo.z() > o.aabb_max.z() || hi.z() < o.aabb_min.z()) {
      continue;
    }
    const btVector3 p = o.inverse * from;
    const btVector3 d = o.inverse * to - p;
    double t = best.t;
    int tri = -1;
    if (sweep_object(o, p, d, r, t, tri) && (!best.hit || t < best.t)) {
      best.hit = true;
      best.t = t;
      best.object = static_cast<int>(i);
      best_tri = tri;
    }
  }
  return finish_hit(best, best_tri, from, to);
}

/// The contact point and normal of the earliest hit: the closest point of its triangle to the
/// sphere centre where it stopped.
TouchWorld::Impl::WorldHit TouchWorld::Impl::finish_hit(WorldHit best, int best_tri,
                                                        const btVector3& from,
                                                        const btVector3& to) const noexcept {
  if (!best.hit) return best;
  const Object& o = objects[static_cast<std::size_t>(best.object)];
  const btVector3* tri = o.triangles[static_cast<std::size_t>(best_tri)].v;
  const btVector3 at = o.inverse * (from + (to - from) * best.t);
  const btVector3 q = detail::closest_point_on_triangle(at, tri[0], tri[1], tri[2]);
  btVector3 n = at - q;
  if (n.length2() > 1e-24) {
    n.normalize();
  } else {  // centre on the surface (start-up only): the face normal, against the motion
    n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalized();
    if (n.dot(o.inverse.getBasis() * (to - from)) > 0.0) n = -n;
  }
  best.point = o.pose * q;
  best.normal = o.pose.getBasis() * n;
  return best;
}

}  // namespace hapticd::collision
