// Touch world: Bullet holds each static object as a btBvhTriangleMeshShape (quantized BVH) in a
// millimetre world; the proxies and phalanges query the BVH with exact sphere/capsule-triangle
// narrow phases (geometry.hpp), so a tick is allocation-free and its cost bounded by the
// triangles near each finger.
#include <BulletCollision/CollisionShapes/btOptimizedBvh.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>

#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "hapticd/common/names.hpp"
#include "touch_world_impl.hpp"

namespace hapticd::collision {

namespace {
constexpr std::array<std::string_view, 3> kTouchStatusNames = {"ok", "bad_input", "slide_limit"};
static_assert(kTouchStatusNames.size() == static_cast<std::size_t>(TouchStatus::kSlideLimit) + 1);
}  // namespace

std::string_view touch_status_name(TouchStatus s) noexcept {
  return common::name_at(kTouchStatusNames, s);
}

namespace {

void check_config(const TouchConfig& config) {
  if (!(config.skin_m >= 0.0 && config.skin_m < 1e-3) || config.max_sweeps < 1 ||
      config.max_sweeps > 16 || !(config.max_abs_coordinate_m > 0.0) ||
      !(config.candidate_cache_margin_m >= 0.0 && config.candidate_cache_margin_m <= 0.1)) {
    throw SceneError(
        "TouchConfig: skin_m must be in [0, 1 mm), max_sweeps in 1..16, "
        "max_abs_coordinate_m > 0, candidate_cache_margin_m in [0, 0.1 m]");
  }
}

}  // namespace

TouchScene::TouchScene() : impl_(std::make_unique<Impl>()) {}
TouchScene::~TouchScene() = default;

std::shared_ptr<const TouchScene> TouchScene::build(const Scene& scene) {
  if (scene.objects.empty() || scene.objects.size() > kMaxSceneObjects) {
    throw SceneError(scene.source + ": a touch world needs 1.." + std::to_string(kMaxSceneObjects) +
                     " objects");
  }
  std::shared_ptr<TouchScene> out(new TouchScene());
  Impl& impl = *out->impl_;
  impl.source = scene.source;
  impl.objects.reserve(scene.objects.size());
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& so = scene.objects[i];
    TouchObject o;
    o.name = so.spec.name;
    o.stiffness_n_per_m = so.spec.stiffness_n_per_m;
    o.damping_n_s_per_m = so.spec.damping_n_s_per_m;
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
    impl.triangle_count += o.triangles.size();
    impl.objects.push_back(std::move(o));
  }
  for (auto& o : impl.objects)
    impl.world.addCollisionObject(o.body.get());
  impl.world.updateAabbs();
  return out;
}

std::size_t TouchScene::object_count() const noexcept {
  return impl_->objects.size();
}
const std::string& TouchScene::object_name(std::size_t i) const {
  return impl_->objects.at(i).name;
}
std::size_t TouchScene::triangle_count() const noexcept {
  return impl_->triangle_count;
}
std::size_t TouchScene::memory_bytes() const noexcept {
  std::size_t bytes = sizeof(Impl) + impl_->objects.capacity() * sizeof(TouchObject);
  for (const TouchObject& o : impl_->objects) {
    bytes += o.vertices_mm.capacity() * sizeof(btScalar) + o.indices.capacity() * sizeof(int) +
             o.nodes.capacity() * sizeof(BvhNode) + o.triangles.capacity() * sizeof(Triangle) +
             sizeof(btTriangleIndexVertexArray) + sizeof(btBvhTriangleMeshShape) +
             sizeof(btCollisionObject);
    if (btOptimizedBvh* bvh = o.shape->getOptimizedBvh()) {
      bytes += sizeof(btOptimizedBvh) +
               static_cast<std::size_t>(bvh->getQuantizedNodeArray().capacity()) *
                   sizeof(btQuantizedBvhNode) +
               static_cast<std::size_t>(bvh->getLeafNodeArray().capacity()) *
                   sizeof(btQuantizedBvhNode) +
               static_cast<std::size_t>(bvh->getSubtreeInfoArray().capacity()) *
                   sizeof(btBvhSubtreeInfo);
    }
  }
  return bytes;
}

TouchWorld::TouchWorld(const Scene& scene, const TouchConfig& config)
    : TouchWorld((check_config(config), TouchScene::build(scene)), config) {}

TouchWorld::TouchWorld(std::shared_ptr<const TouchScene> scene, const TouchConfig& config) {
  check_config(config);
  if (scene == nullptr) throw SceneError("TouchWorld: no scene (a null TouchScene)");
  const std::vector<TouchObject>& objects = scene->impl_->objects;
  impl_ = std::make_unique<Impl>(std::move(scene), objects, config);
}

TouchWorld::~TouchWorld() = default;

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
const std::shared_ptr<const TouchScene>& TouchWorld::scene() const noexcept {
  return impl_->scene;
}
std::size_t TouchWorld::hand_state_bytes() noexcept {
  return sizeof(Impl);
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
  impl_->scene->impl_->world.convexSweepTest(&sphere, from, to, cb, 0.0);
  if (!cb.hasHit()) return out;
  out.hit = true;
  out.fraction = cb.m_closestHitFraction;
  out.point_m = metres(cb.m_hitPointWorld);
  out.normal = to_eigen(cb.m_hitNormalWorld).normalized();
  out.object = cb.m_hitCollisionObject->getUserIndex();
  return out;
}

}  // namespace hapticd::collision
