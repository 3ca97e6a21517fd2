// Exact sphere/capsule vs triangle queries used as the proxies' and phalanges' narrow phase.
// All in one consistent length unit (the touch world's millimetres); btVector3 is double here.
#pragma once

#include <LinearMath/btVector3.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace hapticd::collision::detail {

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
inline btVector3 closest_point_on_triangle(const btVector3& p, const btVector3& a,
                                           const btVector3& b, const btVector3& c) noexcept {
  const btVector3 ab = b - a;
  const btVector3 ac = c - a;
  const btVector3 ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const btVector3 bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + ab * (d1 / (d1 - d3));
  const btVector3 cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

/// Closest points of segments p1-q1 and p2-q2 (Ericson 5.1.9); returns the squared distance.
inline double closest_points_segments(const btVector3& p1, const btVector3& q1, const btVector3& p2,
                                      const btVector3& q2, btVector3& c1, btVector3& c2) noexcept {
  const btVector3 d1 = q1 - p1;
  const btVector3 d2 = q2 - p2;
  const btVector3 r = p1 - p2;
  const double a = d1.length2();
  const double e = d2.length2();
  const double f = d2.dot(r);
  constexpr double kEps = 1e-18;
  double s = 0.0;
  double t = 0.0;
  if (a <= kEps && e <= kEps) {
    c1 = p1;
    c2 = p2;
    return (c1 - c2).length2();
  }
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > kEps * a * e ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  c1 = p1 + d1 * s;
  c2 = p2 + d2 * t;
  return (c1 - c2).length2();
}

/// Earliest t in [0, 1] at which a sphere of radius r moving from p along d touches triangle
/// (a, b, c), two-sided (a zero-thickness surface). A sphere already within r counts as a hit at
/// t = 0 only while it moves toward the triangle, so it can always leave but never enter.
/// `n` is the triangle's unit normal ((b - a) x (c - a), normalised).
inline bool sweep_sphere_triangle(const btVector3& p, const btVector3& d, double r,
                                  const btVector3& a, const btVector3& b, const btVector3& c,
                                  const btVector3& n, double t_max, double& t_out) noexcept {
  const double s0 = n.dot(p - a);
  const double nd = n.dot(d);
  // Face interior: the plane at distance r on the side the sphere comes from.
  if (std::abs(s0) > r && s0 * nd < 0.0) {
    const double side = s0 > 0.0 ? 1.0 : -1.0;
    const double t = (std::abs(s0) - r) / std::abs(nd);
    if (t > t_max) return false;  // the plane is not reached in time: nothing of it can be
    const btVector3 at = p + d * t - n * (side * r);
    const btVector3 q = closest_point_on_triangle(at, a, b, c);
    if ((q - at).length2() <= 1e-24 * (1.0 + at.length2())) {
      t_out = t;
      return true;
    }
  } else if (std::abs(s0) > r) {
    return false;  // outside the slab and moving away from (or parallel to) the plane
  }
  const double dd = d.length2();
  bool found = false;
  double best = t_max;
  // Already within r of the triangle: a hit now if moving toward it.
  const btVector3 q0 = closest_point_on_triangle(p, a, b, c);
  const btVector3 away = p - q0;
  // The distance to the triangle shrinks at most as fast as the centre moves: out of reach when
  // it exceeds r by more than the path's length (most neighbours of a contact end here).
  const double reach = r + std::sqrt(dd) * t_max;
  if (away.length2() > reach * reach) return false;
  if (away.length2() <= r * r) {
    // The distance to a convex set is convex along the path: if it does not decrease now it
    // never does, so moving away (or along) is free.
    const bool toward = away.length2() > 0.0 ? away.dot(d) < 0.0 : nd != 0.0;
    if (toward) t_out = 0.0;
    return toward;
  }
  // Edges as cylinders of radius r.
  const btVector3* v[3] = {&a, &b, &c};
  for (int i = 0; i < 3; ++i) {
    const btVector3& e0 = *v[i];
    const btVector3 e = *v[(i + 1) % 3] - e0;
    const double ee = e.length2();
    const btVector3 m = p - e0;
    const btVector3 m_perp = m - e * (m.dot(e) / ee);
    const btVector3 d_perp = d - e * (d.dot(e) / ee);
    const double qa = d_perp.length2();
    if (qa <= 1e-30 * dd) continue;
    const double qb = m_perp.dot(d_perp);
    const double qc = m_perp.length2() - r * r;
    const double disc = qb * qb - qa * qc;
    if (disc < 0.0) continue;
    const double t = (-qb - std::sqrt(disc)) / qa;
    if (t < 0.0 || t >= best) continue;
    const double u = (m + d * t).dot(e) / ee;
    if (u < 0.0 || u > 1.0) continue;
    best = t;
    found = true;
  }
  // Vertices as spheres of radius r.
  for (int i = 0; i < 3; ++i) {
    const btVector3 m = p - *v[i];
    const double qb = m.dot(d);
    const double qc = m.length2() - r * r;
    const double disc = qb * qb - dd * qc;
    if (qb >= 0.0 || disc < 0.0) continue;
    const double t = (-qb - std::sqrt(disc)) / dd;
    if (t < 0.0 || t >= best) continue;
    best = t;
    found = true;
  }
  if (found) t_out = best;
  return found;
}

/// The same with the normal computed here; false for a degenerate triangle.
inline bool sweep_sphere_triangle(const btVector3& p, const btVector3& d, double r,
                                  const btVector3& a, const btVector3& b, const btVector3& c,
                                  double t_max, double& t_out) noexcept {
  btVector3 n = (b - a).cross(c - a);
  const double n_len = n.length();
  if (!(n_len > 0.0)) return false;
  return sweep_sphere_triangle(p, d, r, a, b, c, n / n_len, t_max, t_out);
}

/// Squared distance from point x to segment a + s (b - a), s in [0, 1]; `inv_l2` is
/// 1 / |b - a|^2 (0 for a point segment).
inline double point_segment_distance2(const btVector3& x, const btVector3& a, const btVector3& ab,
                                      double inv_l2) noexcept {
  const double s = std::clamp((x - a).dot(ab) * inv_l2, 0.0, 1.0);
  return (a + ab * s - x).length2();
}

}  // namespace hapticd::collision::detail
