// Touch world: Bullet holds each static object as a btBvhTriangleMeshShape (quantized BVH) in a
// millimetre world; the proxies and phalanges query the BVH with exact sphere/capsule-triangle
// narrow phases (geometry.hpp), so a tick is allocation-free and its cost bounded by the
// triangles near each finger.
#include "hapticd/collision/touch_world.hpp"

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btCollisionObject.h>
#include <BulletCollision/CollisionDispatch/btCollisionWorld.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <BulletCollision/CollisionShapes/btOptimizedBvh.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletCollision/CollisionShapes/btTriangleIndexVertexArray.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "geometry.hpp"

static_assert(sizeof(btScalar) == sizeof(double), "hapticd links the float64 build of Bullet");

namespace hapticd::collision {
namespace {

/// Bullet units per metre: the touch world is kept in millimetres, so Bullet's absolute
/// tolerances (which assume metre-sized objects) land at micrometres instead.
constexpr double kMm = 1000.0;

btVector3 to_bt(const Eigen::Vector3d& v_m) noexcept {
  return {v_m.x() * kMm, v_m.y() * kMm, v_m.z() * kMm};
}
Eigen::Vector3d metres(const btVector3& v_mm) noexcept {
  return {v_mm.x() / kMm, v_mm.y() / kMm, v_mm.z() / kMm};
}
Eigen::Vector3d to_eigen(const btVector3& v) noexcept {
  return {v.x(), v.y(), v.z()};
}
btVector3 vmin(btVector3 a, const btVector3& b) noexcept {
  a.setMin(b);
  return a;
}
btVector3 vmax(btVector3 a, const btVector3& b) noexcept {
  a.setMax(b);
  return a;
}

bool finite_within(const Eigen::Vector3d& v, double limit) noexcept {
  return v.allFinite() && v.cwiseAbs().maxCoeff() <= limit;
}

struct Plane {
  btVector3 n;  ///< unit, toward the free side
  btVector3 p;  ///< a point on the plane
};

bool feasible(const btVector3& x, const Plane* planes, int count) noexcept {
  for (int k = 0; k < count; ++k) {
    if (planes[k].n.dot(x - planes[k].p) < -1e-9) return false;
  }
  return true;
}

/// Closest point to `goal` on the free side of every plane (a 3-plane QP solved by enumerating
/// its active sets); `fallback` must be feasible and is returned when nothing closer is.
btVector3 project_onto_planes(const btVector3& goal, const Plane* planes, int count,
                              const btVector3& fallback) noexcept {
  if (feasible(goal, planes, count)) return goal;
  btVector3 best = fallback;
  double best_d2 = (fallback - goal).length2();
  auto consider = [&](const btVector3& x) {
    const double d2 = (x - goal).length2();
    if (d2 < best_d2 && feasible(x, planes, count)) {
      best = x;
      best_d2 = d2;
    }
  };
  for (int i = 0; i < count; ++i) {
    consider(goal - planes[i].n * planes[i].n.dot(goal - planes[i].p));
  }
  for (int i = 0; i < count; ++i) {
    for (int j = i + 1; j < count; ++j) {
      const btVector3& ni = planes[i].n;
      const btVector3& nj = planes[j].n;
      const double c = ni.dot(nj);
      const double det = 1.0 - c * c;
      if (det < 1e-10) continue;  // parallel planes: the single-plane candidates cover them
      const double ri = ni.dot(goal - planes[i].p);
      const double rj = nj.dot(goal - planes[j].p);
      const double alpha = (ri - c * rj) / det;
      const double beta = (rj - c * ri) / det;
      consider(goal - ni * alpha - nj * beta);
    }
  }
  if (count == 3) {
    const btVector3& n0 = planes[0].n;
    const btVector3& n1 = planes[1].n;
    const btVector3& n2 = planes[2].n;
    const double det = n0.dot(n1.cross(n2));
    if (std::abs(det) > 1e-9) {
      const double d0 = n0.dot(planes[0].p);
      const double d1 = n1.dot(planes[1].p);
      const double d2 = n2.dot(planes[2].p);
      consider((n1.cross(n2) * d0 + n2.cross(n0) * d1 + n0.cross(n1) * d2) / det);
    }
  }
  return best;
}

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

std::string_view touch_status_name(TouchStatus s) noexcept {
  switch (s) {
    case TouchStatus::kOk:
      return "ok";
    case TouchStatus::kBadInput:
      return "bad_input";
    case TouchStatus::kSlideLimit:
      return "slide_limit";
  }
  return "unknown";
}

namespace {

/// Deepest BVH the queries' fixed stacks accept (Bullet's balanced split gives ~35 for 2M
/// triangles); a deeper tree is refused when the world is built.
constexpr int kMaxBvhDepth = 96;

/// Pushes the children of a BVH node that a depth-first walk must still visit (`left_hit`,
/// `right_hit`), the one with the smaller key (nearer, or earlier) on top so it is visited first.
inline void push_children(int* stack, int& sp, int left, bool left_hit, double left_key, int right,
                          bool right_hit, double right_key) noexcept {
  if (left_hit && right_hit) {
    stack[sp++] = left_key <= right_key ? right : left;
    stack[sp++] = left_key <= right_key ? left : right;
  } else if (left_hit) {
    stack[sp++] = left;
  } else if (right_hit) {
    stack[sp++] = right;
  }
}

struct BvhNode {
  btVector3 centre;     ///< of the node's box
  btVector3 half;       ///< half extents of the box
  double radius = 0.0;  ///< |half|: the box's bounding sphere
  int triangle = -1;    ///< leaf: the triangle index; internal: -1
  int size = 1;         ///< nodes in this subtree, itself included
};

/// One cache line of what the culling reads (bounding sphere, normal), then the vertices.
struct alignas(64) Triangle {
  double c[3] = {0.0, 0.0, 0.0};  ///< bounding sphere centre
  double radius = 0.0;            ///< bounding sphere radius
  btVector3 n;  ///< unit normal, (v1 - v0) x (v2 - v0); zero for a degenerate triangle
  btVector3 v[3];
  [[nodiscard]] btVector3 centre() const noexcept { return {c[0], c[1], c[2]}; }
};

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

}  // namespace

struct TouchWorld::Impl {
  struct Object {
    std::string name;
    double stiffness_n_per_m = 0.0;
    double damping_ns_per_m = 0.0;
    std::vector<btScalar> vertices_mm;  // object frame
    std::vector<int> indices;
    std::unique_ptr<btTriangleIndexVertexArray> mesh;
    std::unique_ptr<btBvhTriangleMeshShape> shape;
    std::unique_ptr<btCollisionObject> body;
    btTransform pose;              // object in world, mm
    btTransform inverse;           // world in object
    btVector3 aabb_min, aabb_max;  // world, mm
    // Bullet's quantized BVH of the shape, unquantized once (object frame, mm), in Bullet's
    // depth-first order: the left child of internal node i is i + 1, the right one follows the
    // left child's subtree. The queries below walk it front to back with their own bounds.
    std::vector<BvhNode> nodes;
    std::vector<Triangle> triangles;  // per triangle index: vertices, normal, bounding sphere
  };

  TouchConfig config;
  btDefaultCollisionConfiguration bt_config;
  btCollisionDispatcher dispatcher{&bt_config};
  btDbvtBroadphase broadphase;
  btCollisionWorld world{&dispatcher, &broadphase, &bt_config};
  std::vector<Object> objects;
  std::array<ProxyState, kFingers> proxies{};
  std::array<bool, kFingers> placed{};
  ContactSet contacts{};

  static constexpr std::size_t kCacheCapacity = 1024;
  /// After a gather did not fit, this many queries outside its ball walk the BVH before the
  /// next gather is tried (a big capsule in a dense mesh would otherwise pay a failed gather
  /// each time it leaves the ball).
  static constexpr std::uint32_t kOverflowBackoff = 64;
  /// Largest BVH subtree (in nodes) gathered as one cluster: up to 8 triangles.
  static constexpr int kClusterNodes = 15;
  /// Every non-degenerate triangle of every object whose bounding sphere meets the ball
  /// (centre, radius) (world, mm), in clusters (small BVH subtrees, each with its box's
  /// bounding sphere), the clusters grouped by object in object order; all in the object's frame.
  /// `valid` is false when they did not fit (the ball is kept so that the sweeps inside it do
  /// not retry the gather).
  struct ProxyCache {
    struct Sphere {
      btVector3 centre;
      double radius = 0.0;
      std::uint32_t begin = 0, end = 0;  // cluster: its triangles; group: its clusters
      int triangle = -1;                 // triangle: its index in the object
      std::uint16_t object = 0;          // group: the object
    };
    bool valid = false;
    std::uint32_t backoff = 0;  // queries left before a gather is tried again after an overflow
    btVector3 centre{0, 0, 0};
    double radius = -1.0;
    std::uint32_t count = 0;  // triangles
    std::uint32_t cluster_count = 0;
    std::uint32_t group_count = 0;
    std::array<Sphere, kCacheCapacity> triangles;
    std::array<Sphere, kCacheCapacity> clusters;
    std::array<Sphere, kMaxSceneObjects> groups;
    ProxyCacheStats stats;
  };
  std::array<ProxyCache, kFingers> caches;
  std::array<ProxyCache, kPhalanges> phalanx_caches;

  struct WorldHit {
    bool hit = false;
    double t = 1.0;
    int object = -1;
    btVector3 point, normal;  // world, mm
  };

  /// Earliest touching triangle of a sphere moving p + d t, t in [0, best_t], in one object
  /// (object frame): front-to-back walk of the BVH, each node culled by the sweep's slab test
  /// with the best time found so far, each triangle by its bounding sphere, then the exact test.
  static bool sweep_object(const Object& o, const btVector3& p, const btVector3& d, double r,
                           double& best_t, int& best_tri) noexcept {
    const btVector3 inv(d.x() != 0.0 ? 1.0 / d.x() : 0.0, d.y() != 0.0 ? 1.0 / d.y() : 0.0,
                        d.z() != 0.0 ? 1.0 / d.z() : 0.0);
    const BvhNode* nodes = o.nodes.data();
    bool hit = false;
    btVector3 seg = d * best_t;
    double inv_l2 = seg.length2() > 0.0 ? 1.0 / seg.length2() : 0.0;
    int stack[kMaxBvhDepth + 2];
    int sp = 0;
    stack[sp++] = 0;
    while (sp > 0) {
      const int i = stack[--sp];
      const BvhNode& n = nodes[i];
      if (n.triangle >= 0) {
        const Triangle& t = o.triangles[static_cast<std::size_t>(n.triangle)];
        const double reach = r + t.radius;
        if (detail::point_segment_distance2(t.centre(), p, seg, inv_l2) > reach * reach) continue;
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
        continue;
      }
      double te = 0.0;
      const double reach = r + n.radius;
      if (detail::point_segment_distance2(n.centre, p, seg, inv_l2) > reach * reach ||
          !sweep_reaches_box(p, d, inv, r, best_t, n.centre, n.half, te)) {
        continue;
      }
      const int left = i + 1;
      const int right = left + nodes[left].size;
      double tl = 0.0;
      double tr = 0.0;
      const bool hl =
          sweep_reaches_box(p, d, inv, r, best_t, nodes[left].centre, nodes[left].half, tl);
      const bool hr =
          sweep_reaches_box(p, d, inv, r, best_t, nodes[right].centre, nodes[right].half, tr);
      push_children(stack, sp, left, hl, tl, right, hr, tr);
    }
    return hit;
  }

  WorldHit sweep_world(const btVector3& from, const btVector3& to, double r) const noexcept {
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
  WorldHit finish_hit(WorldHit best, int best_tri, const btVector3& from,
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

  /// Gathers the candidates of the ball (c, radius), world mm.
  void refill(ProxyCache& cache, const btVector3& c, double radius) const noexcept {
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
      int stack[kMaxBvhDepth + 2];
      int sp = 0;
      stack[sp++] = 0;
      while (sp > 0) {
        const int at = stack[--sp];
        const BvhNode& n = nodes[at];
        if (!near(n.centre, n.radius)) continue;
        if (n.size <= kClusterNodes) {  // a cluster: its leaves in reach
          const std::uint32_t begin = cache.count;
          for (int j = at; j < at + n.size; ++j) {
            if (nodes[j].triangle < 0) continue;
            const Triangle& t = o.triangles[static_cast<std::size_t>(nodes[j].triangle)];
            if (!(t.n.length2() > 0.0) || !near(t.centre(), t.radius)) continue;
            if (cache.count == kCacheCapacity) return;  // does not fit: stays invalid
            ProxyCache::Sphere& k = cache.triangles[cache.count++];
            k.centre = t.centre();
            k.radius = t.radius;
            k.triangle = nodes[j].triangle;
          }
          if (cache.count > begin) {
            ProxyCache::Sphere& k = cache.clusters[cache.cluster_count++];
            k.centre = n.centre;
            k.radius = n.radius;
            k.begin = begin;
            k.end = cache.count;
          }
          continue;
        }
        const int left = at + 1;
        const int right = left + nodes[left].size;
        // The nearer child on top, so candidates come roughly nearest first.
        const bool left_first =
            (nodes[left].centre - co).length2() <= (nodes[right].centre - co).length2();
        stack[sp++] = left_first ? right : left;
        stack[sp++] = left_first ? left : right;
      }
      if (cache.cluster_count > first_cluster) {
        ProxyCache::Sphere& g = cache.groups[cache.group_count++];
        g.object = static_cast<std::uint16_t>(i);
        g.begin = first_cluster;
        g.end = cache.cluster_count;
      }
    }
    cache.valid = true;
  }

  /// sweep_world over the cache's candidates only: the same result when the swept sphere lies
  /// inside the cache's ball.
  WorldHit sweep_candidates(const ProxyCache& cache, const btVector3& from, const btVector3& to,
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
      for (std::uint32_t c = group.begin; c < group.end; ++c) {
        const ProxyCache::Sphere& cluster = cache.clusters[c];
        if (!within(cluster)) continue;
        for (std::uint32_t k = cluster.begin; k < cluster.end; ++k) {
          const ProxyCache::Sphere& cand = cache.triangles[k];
          if (!within(cand)) continue;
          const Triangle& t = o.triangles[static_cast<std::size_t>(cand.triangle)];
          double th = 0.0;
          if (detail::sweep_sphere_triangle(p, d, r, t.v[0], t.v[1], t.v[2], t.n, t_best, th) &&
              th <= t_best) {
            t_best = th;
            tri = cand.triangle;
            seg = d * t_best;
            inv_l2 = seg.length2() > 0.0 ? 1.0 / seg.length2() : 0.0;
          }
        }
      }
      if (tri >= 0 && (!best.hit || t_best < best.t)) {
        best.hit = true;
        best.t = t_best;
        best.object = group.object;
        best_tri = tri;
      }
    }
    return finish_hit(best, best_tri, from, to);
  }

  /// Makes `cache` cover the segment a-b thickened by r (a sweep or a capsule): when that leaves
  /// the cache's ball, refills the cache around it, unless it is backing off after an overflow.
  /// Returns whether the cache can answer the query (false: walk the BVH).
  bool cover(ProxyCache& cache, const btVector3& a, const btVector3& b, double r) noexcept {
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

  /// A proxy's sweep: from its candidate cache when the swept sphere lies inside the cache's
  /// ball (refilled around this sweep when it does not), else through the BVH.
  WorldHit proxy_sweep(std::size_t finger, const btVector3& from, const btVector3& to,
                       double r) noexcept {
    ProxyCache& cache = caches[finger];
    if (!config.candidate_cache) {
      ++cache.stats.uncached_sweeps;
      return sweep_world(from, to, r);
    }
    if (!cover(cache, from, to, r)) {  // too many triangles around: walk the BVH
      ++cache.stats.uncached_sweeps;
      return sweep_world(from, to, r);
    }
    ++cache.stats.cached_sweeps;
    return sweep_candidates(cache, from, to, r);
  }

  TouchStatus step_proxy(std::size_t finger, ProxyState& s, const Eigen::Vector3d& tracked_m,
                         double radius_m) noexcept {
    if (!finite_within(tracked_m, config.max_abs_coordinate_m) || !std::isfinite(radius_m) ||
        radius_m < 0.0 || radius_m > 0.1) {
      return TouchStatus::kBadInput;
    }
    s.tracked_m = tracked_m;
    s.radius_m = radius_m;
    s.in_contact = false;
    s.planes = 0;
    s.stiffness_n_per_m = 0.0;
    s.damping_ns_per_m = 0.0;
    const double r = radius_m * kMm;
    const double skin = config.skin_m * kMm;
    const btVector3 goal = to_bt(tracked_m);
    btVector3 pos = to_bt(s.proxy_m);
    btVector3 target = goal;
    Plane planes[3];
    int count = 0;
    TouchStatus status = TouchStatus::kSlideLimit;
    for (int i = 0; i < config.max_sweeps; ++i) {
      const btVector3 move = target - pos;
      const double l2 = move.length2();
      if (l2 <= 1e-18) {  // within a picometre: arrived
        status = TouchStatus::kOk;
        break;
      }
      const WorldHit hit = proxy_sweep(finger, pos, target, r);
      if (!hit.hit) {
        pos = target;
        status = TouchStatus::kOk;
        break;
      }
      const double l = std::sqrt(l2);
      pos += move * std::max(0.0, hit.t - skin / l);
      btVector3 n = hit.normal;
      if (n.dot(move) > 0.0) n = -n;
      if (!s.in_contact) {
        s.in_contact = true;
        s.contact.point_m = metres(hit.point);
        s.contact.normal = to_eigen(n);
        s.contact.object = static_cast<std::uint16_t>(hit.object);
        const Object& o = objects[static_cast<std::size_t>(hit.object)];
        s.stiffness_n_per_m = o.stiffness_n_per_m;
        s.damping_ns_per_m = o.damping_ns_per_m;
      }
      if (count == 3) {  // wedged in a corner: stay
        status = TouchStatus::kOk;
        break;
      }
      planes[count++] = Plane{n, pos};
      target = project_onto_planes(goal, planes, count, pos);
    }
    s.planes = static_cast<std::uint8_t>(count);
    s.proxy_m = metres(pos);
    if (s.in_contact) {
      s.contact.depth_m = std::max(0.0, s.contact.normal.dot(s.proxy_m - tracked_m));
    }
    return status;
  }

  /// Deepest contact of capsule a-b (radius r) with one object (object frame) deeper than
  /// best_depth: front-to-back walk of the BVH; a node or triangle is skipped when its bounding
  /// sphere is farther from the axis than the radius left over the deepest contact so far
  /// (a deeper contact needs a distance below r - best_depth, or a crossing: distance 0).
  static bool capsule_object(const Object& o, const btVector3& a, const btVector3& b, double r,
                             double& best_depth, btVector3& point, btVector3& normal) noexcept {
    const BvhNode* nodes = o.nodes.data();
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
    int stack[kMaxBvhDepth + 2];
    int sp = 0;
    stack[sp++] = 0;
    while (sp > 0) {
      const int i = stack[--sp];
      const BvhNode& n = nodes[i];
      double key = 0.0;
      if (!near(n, key)) continue;
      if (n.triangle >= 0) {
        const Triangle& t = o.triangles[static_cast<std::size_t>(n.triangle)];
        const double e = reach() + t.radius;
        if (t.n.length2() > 0.0 &&
            detail::point_segment_distance2(t.centre(), a, ab, inv_l2) <= e * e &&
            capsule_triangle(a, b, r, t.v, t.n, best_depth, point, normal)) {
          hit = true;
        }
        continue;
      }
      const int left = i + 1;
      const int right = left + nodes[left].size;
      double kl = 0.0;
      double kr = 0.0;
      const bool hl = near(nodes[left], kl);
      const bool hr = near(nodes[right], kr);
      push_children(stack, sp, left, hl, kl, right, hr, kr);
    }
    return hit;
  }

  /// capsule_contact over the cache's candidates only: the same result when the capsule lies
  /// inside the cache's ball (world, mm).
  bool capsule_candidates(const ProxyCache& cache, const btVector3& a_w, const btVector3& b_w,
                          double r, Contact& out) const noexcept {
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
      for (std::uint32_t c = group.begin; c < group.end; ++c) {
        const ProxyCache::Sphere& cluster = cache.clusters[c];
        if (!within(cluster)) continue;
        for (std::uint32_t k = cluster.begin; k < cluster.end; ++k) {
          const ProxyCache::Sphere& cand = cache.triangles[k];
          if (!within(cand)) continue;
          const Triangle& t = o.triangles[static_cast<std::size_t>(cand.triangle)];
          if (capsule_triangle(a, b, r, t.v, t.n, depth, point, normal)) hit = true;
        }
      }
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
  bool phalanx_contact(std::size_t k, const SegmentCapsule& c, Contact& out) noexcept {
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

  bool capsule_contact(const SegmentCapsule& c, Contact& out) const noexcept {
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
      if (capsule_object(o, o.inverse * a, o.inverse * b, r, depth, point, normal) &&
          depth > best) {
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
};

TouchWorld::TouchWorld(const Scene& scene, const TouchConfig& config)
    : impl_(std::make_unique<Impl>()) {
  if (!(config.skin_m >= 0.0 && config.skin_m < 1e-3) || config.max_sweeps < 1 ||
      config.max_sweeps > 16 || !(config.max_abs_coordinate_m > 0.0) ||
      !(config.candidate_cache_margin_m >= 0.0 && config.candidate_cache_margin_m <= 0.1)) {
    throw SceneError(
        "TouchConfig: skin_m must be in [0, 1 mm), max_sweeps in 1..16, "
        "max_abs_coordinate_m > 0, candidate_cache_margin_m in [0, 0.1 m]");
  }
  if (scene.objects.empty() || scene.objects.size() > kMaxSceneObjects) {
    throw SceneError(scene.source + ": a touch world needs 1.." + std::to_string(kMaxSceneObjects) +
                     " objects");
  }
  impl_->config = config;
  impl_->objects.reserve(scene.objects.size());
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& so = scene.objects[i];
    Impl::Object o;
    o.name = so.spec.name;
    o.stiffness_n_per_m = so.spec.stiffness_n_per_m;
    o.damping_ns_per_m = so.spec.damping_ns_per_m;
    o.vertices_mm.reserve(so.mesh.vertices_m.size() * 3);
    for (const auto& v : so.mesh.vertices_m) {
      for (int k = 0; k < 3; ++k)
        o.vertices_mm.push_back(v[k] * kMm);
    }
    o.indices.reserve(so.mesh.triangles.size() * 3);
    for (const auto& t : so.mesh.triangles) {
      for (auto idx : t)
        o.indices.push_back(static_cast<int>(idx));
    }
    o.mesh = std::make_unique<btTriangleIndexVertexArray>(
        static_cast<int>(so.mesh.triangles.size()), o.indices.data(),
        static_cast<int>(3 * sizeof(int)), static_cast<int>(so.mesh.vertices_m.size()),
        o.vertices_mm.data(), static_cast<int>(3 * sizeof(btScalar)));
    o.shape = std::make_unique<btBvhTriangleMeshShape>(o.mesh.get(), true, true);
    // Exact surfaces: no collision margin around the triangles (Bullet's default is 0.04 units).
    o.shape->setMargin(0.0);
    build_query_bvh(*o.shape, o.vertices_mm, o.indices, o.name, o.nodes, o.triangles);
    o.body = std::make_unique<btCollisionObject>();
    o.body->setCollisionShape(o.shape.get());
    o.body->setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
    // Static: only touching contacts are processed (the default BT_LARGE_FLOAT processes all).
    o.body->setContactProcessingThreshold(0.0);
    o.body->setUserIndex(static_cast<int>(i));
    const Eigen::Isometry3d& pose = so.spec.pose_in_world;
    const Eigen::Matrix3d& r = pose.linear();
    o.pose.setBasis(btMatrix3x3(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0),
                                r(2, 1), r(2, 2)));
    o.pose.setOrigin(to_bt(pose.translation()));
    o.inverse = o.pose.inverse();
    o.body->setWorldTransform(o.pose);
    o.shape->getAabb(o.pose, o.aabb_min, o.aabb_max);
    impl_->objects.push_back(std::move(o));
  }
  for (auto& o : impl_->objects)
    impl_->world.addCollisionObject(o.body.get());
  impl_->world.updateAabbs();
}

TouchWorld::~TouchWorld() {
  if (impl_) {
    for (auto& o : impl_->objects)
      impl_->world.removeCollisionObject(o.body.get());
  }
}

void TouchWorld::reset(const HandInput& in) noexcept {
  for (std::size_t f = 0; f < kFingers; ++f) {
    ProxyState& s = impl_->proxies[f];
    if (!finite_within(in.fingertips_m[f], impl_->config.max_abs_coordinate_m)) continue;
    s = ProxyState{};
    s.proxy_m = in.fingertips_m[f];
    s.tracked_m = in.fingertips_m[f];
    s.radius_m = in.fingertip_radius_m[f];
    impl_->placed[f] = true;
  }
  impl_->contacts.count = 0;
}

TouchStatus TouchWorld::update_fingertip(std::size_t finger, const Eigen::Vector3d& tracked_m,
                                         double radius_m) noexcept {
  if (finger >= kFingers) return TouchStatus::kBadInput;
  ProxyState& s = impl_->proxies[finger];
  if (!impl_->placed[finger]) {
    if (!finite_within(tracked_m, impl_->config.max_abs_coordinate_m)) {
      return TouchStatus::kBadInput;
    }
    s.proxy_m = tracked_m;
    impl_->placed[finger] = true;
  }
  return impl_->step_proxy(finger, s, tracked_m, radius_m);
}

TouchStatus TouchWorld::update(const HandInput& in) noexcept {
  TouchStatus status = TouchStatus::kOk;
  auto worst = [&status](TouchStatus s) {
    if (s == TouchStatus::kBadInput || (s != TouchStatus::kOk && status == TouchStatus::kOk)) {
      status = s;
    }
  };
  ContactSet& cs = impl_->contacts;
  cs.count = 0;
  for (std::size_t f = 0; f < kFingers; ++f) {
    if (in.fingertip_radius_m[f] <= 0.0) {
      impl_->proxies[f].in_contact = false;
      continue;
    }
    worst(update_fingertip(f, in.fingertips_m[f], in.fingertip_radius_m[f]));
    const ProxyState& s = impl_->proxies[f];
    if (s.in_contact && cs.count < kMaxContacts) {
      Contact c = s.contact;
      c.segment = static_cast<std::uint8_t>(kFingertipSegment0 + f);
      cs.items[cs.count++] = c;
    }
  }
  if (impl_->config.phalanx_contacts) {
    for (std::size_t k = 0; k < kPhalanges; ++k) {
      const SegmentCapsule& c = in.phalanges[k];
      if (c.radius_m <= 0.0) continue;
      if (!finite_within(c.a_m, impl_->config.max_abs_coordinate_m) ||
          !finite_within(c.b_m, impl_->config.max_abs_coordinate_m) || !std::isfinite(c.radius_m) ||
          c.radius_m > 0.1) {
        worst(TouchStatus::kBadInput);
        continue;
      }
      Contact contact;
      if (impl_->phalanx_contact(k, c, contact) && cs.count < kMaxContacts) {
        contact.segment = static_cast<std::uint8_t>(k);
        cs.items[cs.count++] = contact;
      }
    }
  }
  return status;
}

const std::array<ProxyState, kFingers>& TouchWorld::proxies() const noexcept {
  return impl_->proxies;
}
const ContactSet& TouchWorld::contacts() const noexcept {
  return impl_->contacts;
}
namespace {
template <typename Cache>
ProxyCacheStats stats_of(const Cache& c) noexcept {
  ProxyCacheStats out = c.stats;
  out.candidates = c.count;
  out.valid = c.valid;
  return out;
}
}  // namespace

ProxyCacheStats TouchWorld::cache_stats(std::size_t finger) const noexcept {
  return finger < kFingers ? stats_of(impl_->caches[finger]) : ProxyCacheStats{};
}
ProxyCacheStats TouchWorld::phalanx_cache_stats(std::size_t phalanx) const noexcept {
  return phalanx < kPhalanges ? stats_of(impl_->phalanx_caches[phalanx]) : ProxyCacheStats{};
}
std::size_t TouchWorld::object_count() const noexcept {
  return impl_->objects.size();
}
const std::string& TouchWorld::object_name(std::size_t i) const {
  return impl_->objects.at(i).name;
}
const TouchConfig& TouchWorld::config() const noexcept {
  return impl_->config;
}

SweepHit TouchWorld::sweep(const Eigen::Vector3d& from_m, const Eigen::Vector3d& to_m,
                           double radius_m) const noexcept {
  SweepHit out;
  if (!from_m.allFinite() || !to_m.allFinite() || !std::isfinite(radius_m)) return out;
  const Impl::WorldHit h = impl_->sweep_world(to_bt(from_m), to_bt(to_m), radius_m * kMm);
  if (!h.hit) return out;
  out.hit = true;
  out.fraction = h.t;
  out.point_m = metres(h.point);
  out.normal = to_eigen(h.normal);
  out.object = h.object;
  return out;
}

SweepHit TouchWorld::reference_sweep(const Eigen::Vector3d& from_m, const Eigen::Vector3d& to_m,
                                     double radius_m) const {
  SweepHit out;
  btSphereShape sphere(radius_m * kMm);
  btTransform from = btTransform::getIdentity();
  btTransform to = btTransform::getIdentity();
  from.setOrigin(to_bt(from_m));
  to.setOrigin(to_bt(to_m));
  btCollisionWorld::ClosestConvexResultCallback cb(from.getOrigin(), to.getOrigin());
  impl_->world.convexSweepTest(&sphere, from, to, cb, 0.0);
  if (!cb.hasHit()) return out;
  out.hit = true;
  out.fraction = cb.m_closestHitFraction;
  out.point_m = metres(cb.m_hitPointWorld);
  out.normal = to_eigen(cb.m_hitNormalWorld).normalized();
  out.object = cb.m_hitCollisionObject->getUserIndex();
  return out;
}

}  // namespace hapticd::collision
