// The touch world's internals, shared by its translation units: the query BVH (BvhNode,
// Triangle, built once per object), the TouchScene's Impl that holds the objects (shared by the
// worlds of both hands, immutable once built), the TouchWorld's Impl that holds one hand's
// proxies and candidate caches, and the millimetre conversions. Which file holds what:
//   touch_world.cpp    the public TouchScene and TouchWorld API, the scene's construction
//   touch_bvh.cpp      the query BVH: its build and check, the sphere sweep through it
//   touch_cache.cpp    the candidate caches: gather, cover, the sweep over the candidates
//   touch_proxy.cpp    the god-object proxy solver (sweeps, planes, the 3-plane projection)
//   touch_phalanx.cpp  the phalanx capsule contacts (through the BVH or the candidates)
#pragma once

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btCollisionObject.h>
#include <BulletCollision/CollisionDispatch/btCollisionWorld.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletCollision/CollisionShapes/btBvhTriangleMeshShape.h>
#include <BulletCollision/CollisionShapes/btTriangleIndexVertexArray.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "geometry.hpp"
#include "hapticd/collision/touch_world.hpp"

static_assert(sizeof(btScalar) == sizeof(double), "hapticd links the float64 build of Bullet");

namespace hapticd::collision {

/// Bullet units per metre: the touch world is kept in millimetres, so Bullet's absolute
/// tolerances (which assume metre-sized objects) land at micrometres instead.
constexpr double kMm = 1000.0;

inline btVector3 to_bt(const Eigen::Vector3d& v_m) noexcept {
  return {v_m.x() * kMm, v_m.y() * kMm, v_m.z() * kMm};
}
inline Eigen::Vector3d metres(const btVector3& v_mm) noexcept {
  return {v_mm.x() / kMm, v_mm.y() / kMm, v_mm.z() / kMm};
}
inline Eigen::Vector3d to_eigen(const btVector3& v) noexcept {
  return {v.x(), v.y(), v.z()};
}
inline btVector3 vmin(btVector3 a, const btVector3& b) noexcept {
  a.setMin(b);
  return a;
}
inline btVector3 vmax(btVector3 a, const btVector3& b) noexcept {
  a.setMax(b);
  return a;
}

inline bool finite_within(const Eigen::Vector3d& v, double limit) noexcept {
  return v.allFinite() && v.cwiseAbs().maxCoeff() <= limit;
}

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

/// Depth-first walk of a query BVH from its root (`nodes`, in Bullet's order), the nearer (or
/// earlier) child first: `leaf(n)` for every leaf reached; `enter(n)` for every internal node
/// reached (false: skip its subtree), then `child(c, key)` for each of its two children (false:
/// do not visit it; the smaller key is visited first). The one walk of the sphere sweep, the
/// capsule contact and the candidate caches' gather.
template <typename Leaf, typename Enter, typename Child>
inline void walk_bvh(const BvhNode* nodes, Leaf&& leaf, Enter&& enter, Child&& child) noexcept {
  int stack[kMaxBvhDepth + 2];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const int i = stack[--sp];
    const BvhNode& n = nodes[i];
    if (n.triangle >= 0) {
      leaf(n);
      continue;
    }
    if (!enter(n)) continue;
    const int left = i + 1;
    const int right = left + nodes[left].size;
    double kl = 0.0;
    double kr = 0.0;
    const bool hl = child(nodes[left], kl);
    const bool hr = child(nodes[right], kr);
    push_children(stack, sp, left, hl, kl, right, hr, kr);
  }
}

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
                     std::vector<BvhNode>& nodes, std::vector<Triangle>& triangles);

/// One scene object as the touch queries see it: built once with its TouchScene, then read only.
struct TouchObject {
  std::string name;
  double stiffness_n_per_m = 0.0;
  double damping_n_s_per_m = 0.0;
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

/// The shared, immutable part: the objects and the Bullet world that holds them (for
/// reference_sweep only; the per-tick queries walk the objects' query BVHs themselves).
struct TouchScene::Impl {
  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl() {
    for (auto& o : objects)
      world.removeCollisionObject(o.body.get());
  }
  std::string source;
  btDefaultCollisionConfiguration bt_config;
  btCollisionDispatcher dispatcher{&bt_config};
  btDbvtBroadphase broadphase;
  btCollisionWorld world{&dispatcher, &broadphase, &bt_config};
  std::vector<TouchObject> objects;
  std::size_t triangle_count = 0;
};

/// One hand's state over a shared TouchScene: its proxies, contacts and candidate caches.
struct TouchWorld::Impl {
  using Object = TouchObject;
  Impl(std::shared_ptr<const TouchScene> s, const std::vector<TouchObject>& o, const TouchConfig& c)
      : scene(std::move(s)), objects(o), config(c) {}

  std::shared_ptr<const TouchScene> scene;
  const std::vector<TouchObject>& objects;  // the scene's, which `scene` keeps alive
  TouchConfig config;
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

  /// Visits the candidates of one of `cache`'s groups: each triangle whose cluster's and own
  /// bounding sphere pass `within` (asked again for every sphere, so a bound that `visit`
  /// tightens prunes the rest), in cache order. The one loop of sweep_candidates and
  /// capsule_candidates.
  template <typename Within, typename Visit>
  static void visit_candidates(const ProxyCache& cache, const ProxyCache::Sphere& group,
                               Within&& within, Visit&& visit) noexcept {
    for (std::uint32_t c = group.begin; c < group.end; ++c) {
      const ProxyCache::Sphere& cluster = cache.clusters[c];
      if (!within(cluster)) continue;
      for (std::uint32_t k = cluster.begin; k < cluster.end; ++k) {
        const ProxyCache::Sphere& cand = cache.triangles[k];
        if (within(cand)) visit(cand);
      }
    }
  }

  // touch_bvh.cpp
  static bool sweep_object(const Object& o, const btVector3& p, const btVector3& d, double r,
                           double& best_t, int& best_tri) noexcept;
  WorldHit sweep_world(const btVector3& from, const btVector3& to, double r) const noexcept;
  WorldHit finish_hit(WorldHit best, int best_tri, const btVector3& from,
                      const btVector3& to) const noexcept;
  // touch_cache.cpp
  void refill(ProxyCache& cache, const btVector3& c, double radius) const noexcept;
  bool cover(ProxyCache& cache, const btVector3& a, const btVector3& b, double r) noexcept;
  WorldHit sweep_candidates(const ProxyCache& cache, const btVector3& from, const btVector3& to,
                            double r) const noexcept;
  // touch_proxy.cpp
  WorldHit proxy_sweep(std::size_t finger, const btVector3& from, const btVector3& to,
                       double r) noexcept;
  TouchStatus step_proxy(std::size_t finger, ProxyState& s, const Eigen::Vector3d& tracked_m,
                         double radius_m) noexcept;
  // touch_phalanx.cpp
  static bool capsule_object(const Object& o, const btVector3& a, const btVector3& b, double r,
                             double& best_depth, btVector3& point, btVector3& normal) noexcept;
  bool capsule_contact(const SegmentCapsule& c, Contact& out) const noexcept;
  bool capsule_candidates(const ProxyCache& cache, const btVector3& a_w, const btVector3& b_w,
                          double r, Contact& out) const noexcept;
  bool phalanx_contact(std::size_t k, const SegmentCapsule& c, Contact& out) noexcept;
};

}  // namespace hapticd::collision
