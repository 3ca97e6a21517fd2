// The god-object proxy solver: each fingertip's proxy sweeps toward its tracked position, slides
// along the planes it meets (up to three, a QP over their active sets) and stops wedged.
#include <algorithm>
#include <cmath>

#include "touch_world_impl.hpp"

namespace hapticd::collision {
namespace {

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

}  // namespace

/// A proxy's sweep: from its candidate cache when the swept sphere lies inside the cache's
/// ball (refilled around this sweep when it does not), else through the BVH.
TouchWorld::Impl::WorldHit TouchWorld::Impl::proxy_sweep(std::size_t finger, const btVector3& from,
                                                         const btVector3& to, double r) noexcept {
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

TouchStatus TouchWorld::Impl::step_proxy(std::size_t finger, ProxyState& s,
                                         const Eigen::Vector3d& tracked_m,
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
  s.damping_n_s_per_m = 0.0;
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
      s.damping_n_s_per_m = o.damping_n_s_per_m;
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

}  // namespace hapticd::collision

namespace hapticd::collision {

std::size_t TouchWorld::reseat(const std::array<ProxyState, kFingers>& previous,
                               const Eigen::Affine3d& old_to_new) noexcept {
  static constexpr double kProbe_mm = 1e-3;  // 1 um: a probe move toward a surface
  static const btVector3 kProbes[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                       {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  const double limit = impl_->config.max_abs_coordinate_m;
  const double skin = impl_->config.skin_m * kMm;
  std::size_t moved = 0;
  for (std::size_t f = 0; f < kFingers; ++f) {
    const ProxyState& old = previous[f];
    const Eigen::Vector3d p_m = old_to_new * old.proxy_m;
    if (!(old.radius_m > 0.0 && old.radius_m <= 0.1) || !finite_within(p_m, limit) ||
        !finite_within(old.tracked_m, limit)) {
      continue;  // not placed there: the first update places it on its tracked point
    }
    ProxyState& s = impl_->proxies[f];
    s = ProxyState{};
    s.tracked_m = old.tracked_m;
    s.radius_m = old.radius_m;
    const double r = old.radius_m * kMm;
    const btVector3 p = to_bt(p_m);
    // The side the proxy must stay on: its old contact's normal, or (free before) the normal of a
    // surface its sphere overlaps here (a sphere within r of a triangle hits it at t = 0 when it
    // moves toward it, and only then).
    btVector3 n(0, 0, 0);
    if (old.in_contact && old.contact.normal.allFinite() &&
        std::abs(old.contact.normal.norm() - 1.0) < 1e-6) {
      n = to_bt(old.contact.normal) / kMm;
    } else {
      for (const btVector3& d : kProbes) {
        const Impl::WorldHit h = impl_->sweep_world(p, p + d * kProbe_mm, r);
        if (h.hit && h.t <= 0.0) {
          n = h.normal.dot(d) > 0.0 ? -h.normal : h.normal;
          break;
        }
      }
    }
    btVector3 seat = p;
    if (n.length2() > 0.5) {
      // Lower the sphere onto this world's surface along n from above: where it first touches.
      for (int i = 0; i < 4; ++i) {
        const double lift = (kReseatLift_m * kMm + r) * static_cast<double>(1 << i);
        const btVector3 q = p + n * lift;
        if (!finite_within(metres(q), limit)) break;
        const Impl::WorldHit h = impl_->sweep_world(q, p, r);
        if (!h.hit) break;  // nothing between: p itself is free
        if (h.t > 0.0) {
          seat = q + (p - q) * std::max(0.0, h.t - skin / lift);
          break;
        }
        // The lifted point overlaps something too: lift further.
      }
    }
    if ((seat - p).length2() > 0.0) ++moved;
    s.proxy_m = metres(seat);
    impl_->placed[f] = true;
  }
  impl_->contacts.count = 0;
  return moved;
}

}  // namespace hapticd::collision
