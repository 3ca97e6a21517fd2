#include "coverage.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numbers>
#include <stdexcept>
#include <unordered_map>

namespace hapticd::tools::explore {
namespace {

using Eigen::Vector3d;

Vector3d unit_normal(const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0 ? Vector3d(n / len) : Vector3d::Zero();
}

/// A contact kept for the coverage test (thinned: see analyse).
struct Touch {
  Vector3d p;
  Vector3d n;
};

/// Cell of a uniform grid (edge `cell`), packed into 64 bits (21 bits a coordinate: the scene is
/// within 100 m of the origin and cells are at least 0.5 mm, so 2^20 cells each way suffice).
std::uint64_t cell_key(long x, long y, long z) {
  constexpr long kOff = 1L << 20;
  auto u = [](long v) { return static_cast<std::uint64_t>(v + kOff) & ((1u << 21) - 1); };
  return (u(x) << 42) | (u(y) << 21) | u(z);
}

class TouchGrid {
 public:
  TouchGrid(const std::vector<Touch>& touches, double radius_m, double cos_max)
      : touches_(touches), cell_(radius_m), r2_(radius_m * radius_m), cos_max_(cos_max) {
    for (std::uint32_t i = 0; i < touches_.size(); ++i) {
      const auto c = cell_of(touches_[i].p);
      cells_[cell_key(c[0], c[1], c[2])].push_back(i);
    }
  }
  /// Whether a touch lies within the radius of `q` with a normal within the angle of `n`.
  [[nodiscard]] bool covers(const Vector3d& q, const Vector3d& n) const {
    const auto c = cell_of(q);
    for (long dx = -1; dx <= 1; ++dx) {
      for (long dy = -1; dy <= 1; ++dy) {
        for (long dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(cell_key(c[0] + dx, c[1] + dy, c[2] + dz));
          if (it == cells_.end()) continue;
          for (const std::uint32_t i : it->second) {
            const Touch& t = touches_[i];
            if ((t.p - q).squaredNorm() <= r2_ && std::abs(t.n.dot(n)) >= cos_max_) return true;
          }
        }
      }
    }
    return false;
  }

 private:
  [[nodiscard]] std::array<long, 3> cell_of(const Vector3d& p) const {
    return {static_cast<long>(std::floor(p.x() / cell_)),
            static_cast<long>(std::floor(p.y() / cell_)),
            static_cast<long>(std::floor(p.z() / cell_))};
  }
  const std::vector<Touch>& touches_;
  double cell_, r2_, cos_max_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

/// The area of triangle (a, b, c) whose sub-triangle centres (n^2 equal sub-triangles) `covered`
/// accepts.
template <class Covered>
double covered_area(const Vector3d& a, const Vector3d& b, const Vector3d& c, long n,
                    const Covered& covered) {
  const Vector3d u = (b - a) / static_cast<double>(n), v = (c - a) / static_cast<double>(n);
  long hits = 0;
  for (long i = 0; i < n; ++i) {
    for (long j = 0; i + j < n; ++j) {
      // The sub-triangle (i, j), (i+1, j), (i, j+1), and the one below it, (i+1, j), (i, j+1),
      // (i+1, j+1), when it is inside.
      if (covered(a + (i + 1.0 / 3) * u + (j + 1.0 / 3) * v)) ++hits;
      if (i + j < n - 1 && covered(a + (i + 2.0 / 3) * u + (j + 2.0 / 3) * v)) ++hits;
    }
  }
  return 0.5 * (b - a).cross(c - a).norm() * static_cast<double>(hits) / static_cast<double>(n * n);
}

long subdivisions(const Vector3d& a, const Vector3d& b, const Vector3d& c, double spacing_m) {
  const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
  return std::max(1L, static_cast<long>(std::ceil(longest / spacing_m)));
}

struct CellHash {
  std::size_t operator()(const std::array<long, 3>& c) const noexcept {
    auto h = static_cast<std::uint64_t>(c[0]) * 0x9E3779B97F4A7C15ULL;
    h ^= static_cast<std::uint64_t>(c[1]) * 0xC2B2AE3D27D4EB4FULL + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(c[2]) * 0x165667B19E3779F9ULL + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

std::string where(const bag::ContactsRecord& r, std::size_t finger) {
  return "contacts message id " + std::to_string(r.row_id) + " (seq " + std::to_string(r.seq) +
         "), finger " + std::to_string(finger);
}

}  // namespace

std::vector<std::size_t> group_faces(const collision::Mesh& mesh, double face_angle_deg) {
  const std::size_t nt = mesh.triangles.size();
  // Weld vertices at the same position (1 um): a mesh file may repeat a vertex per face.
  std::unordered_map<std::array<long, 3>, std::uint32_t, CellHash> weld;
  std::vector<std::uint32_t> welded(mesh.vertices_m.size());
  for (std::size_t i = 0; i < mesh.vertices_m.size(); ++i) {
    const Vector3d& p = mesh.vertices_m[i];
    const std::array<long, 3> key{std::lround(p.x() * 1e6), std::lround(p.y() * 1e6),
                                  std::lround(p.z() * 1e6)};
    welded[i] = weld.emplace(key, static_cast<std::uint32_t>(weld.size())).first->second;
  }
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> edges;
  auto edge_key = [](std::uint32_t x, std::uint32_t y) {
    if (x > y) std::swap(x, y);
    return (static_cast<std::uint64_t>(x) << 32) | y;
  };
  std::vector<Vector3d> normals(nt);
  for (std::uint32_t t = 0; t < nt; ++t) {
    const auto& tri = mesh.triangles[t];
    normals[t] =
        unit_normal(mesh.vertices_m[tri[0]], mesh.vertices_m[tri[1]], mesh.vertices_m[tri[2]]);
    for (int k = 0; k < 3; ++k) {
      edges[edge_key(welded[tri[k]], welded[tri[(k + 1) % 3]])].push_back(t);
    }
  }
  const double cos_max = std::cos(face_angle_deg * std::numbers::pi / 180.0);
  constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  std::vector<std::size_t> face(nt, kNone);
  std::size_t faces = 0;
  std::deque<std::uint32_t> queue;
  for (std::uint32_t seed = 0; seed < nt; ++seed) {
    if (face[seed] != kNone) continue;
    const Vector3d n0 = normals[seed];
    face[seed] = faces;
    queue.push_back(seed);
    while (!queue.empty()) {
      const std::uint32_t t = queue.front();
      queue.pop_front();
      const auto& tri = mesh.triangles[t];
      for (int k = 0; k < 3; ++k) {
        for (const std::uint32_t o : edges[edge_key(welded[tri[k]], welded[tri[(k + 1) % 3]])]) {
          if (face[o] != kNone || std::abs(normals[o].dot(n0)) < cos_max) continue;
          face[o] = faces;
          queue.push_back(o);
        }
      }
    }
    ++faces;
  }
  return face;
}

SessionCoverage analyse(const collision::Scene& scene,
                        const std::vector<bag::ContactsRecord>& contacts,
                        const CoverageOptions& options) {
  const double r = options.contact_radius_m;
  if (!(r > 0) || !std::isfinite(r)) throw std::invalid_argument("contact radius must be > 0");
  SessionCoverage out;
  out.messages = contacts.size();
  const std::size_t n_objects = scene.objects.size();
  out.objects.resize(n_objects);
  for (std::size_t k = 0; k < n_objects; ++k)
    out.objects[k].name = scene.objects[k].spec.name;
  if (!contacts.empty()) {
    out.duration_s =
        static_cast<double>(contacts.back().tick_time_ns - contacts.front().tick_time_ns) * 1e-9;
  }

  // The contacts, checked, timed and thinned: per object and finger, a contact within 1 % of the
  // radius of the last one kept (and facing within about 2 degrees of it) adds nothing the test
  // below can see to within that 1 %, and a fingertip resting for seconds gives thousands.
  std::vector<std::vector<Touch>> touches(n_objects);
  std::vector<std::array<Touch, 5>> last(n_objects);
  std::vector<std::array<bool, 5>> has_last(n_objects, std::array<bool, 5>{});
  const double thin2 = (0.01 * r) * (0.01 * r);
  const double cos_thin = std::cos(2.0 * std::numbers::pi / 180.0);
  double previous_dt = 0.0;
  std::vector<char> touched(n_objects);
  for (std::size_t m = 0; m < contacts.size(); ++m) {
    const auto& rec = contacts[m];
    double dt = previous_dt;
    if (m + 1 < contacts.size()) {
      const auto t0 = rec.tick_time_ns, t1 = contacts[m + 1].tick_time_ns;
      dt = std::min(t1 > t0 ? static_cast<double>(t1 - t0) * 1e-9 : 0.0, options.max_gap_s);
    }
    previous_dt = dt;
    std::fill(touched.begin(), touched.end(), 0);
    for (std::size_t f = 0; f < rec.fingers.size(); ++f) {
      const auto& c = rec.fingers[f];
      if (!c.in_contact) continue;
      if (c.object_index < 0 || static_cast<std::size_t>(c.object_index) >= n_objects) {
        throw std::runtime_error(where(rec, f) + ": touches object " +
                                 std::to_string(c.object_index) + ", but the scene " +
                                 scene.source + " has " + std::to_string(n_objects) +
                                 " objects (was the session recorded with another scene?)");
      }
      const Vector3d p(c.point_m[0], c.point_m[1], c.point_m[2]);
      const Vector3d n(c.normal[0], c.normal[1], c.normal[2]);
      if (!p.allFinite()) throw std::runtime_error(where(rec, f) + ": contact point not finite");
      if (!n.allFinite() || std::abs(n.norm() - 1.0) > 1e-3) {
        throw std::runtime_error(where(rec, f) + ": contact normal (" + std::to_string(n.x()) +
                                 ", " + std::to_string(n.y()) + ", " + std::to_string(n.z()) +
                                 ") not a unit vector");
      }
      const auto k = static_cast<std::size_t>(c.object_index);
      auto& obj = out.objects[k];
      ++obj.contact_points;
      if (!touched[k]) {
        touched[k] = 1;
        obj.contact_time_s += dt;
        if (obj.first_touch_s < 0) {
          obj.first_touch_s =
              static_cast<double>(rec.tick_time_ns - contacts.front().tick_time_ns) * 1e-9;
        }
      }
      if (has_last[k][f] && (last[k][f].p - p).squaredNorm() <= thin2 &&
          last[k][f].n.dot(n) >= cos_thin) {
        continue;
      }
      has_last[k][f] = true;
      last[k][f] = Touch{p, n};
      touches[k].push_back(Touch{p, n});
    }
  }

  // Surface samples: spacing a fraction of the radius, coarser if the scene is too large.
  std::vector<std::vector<std::array<Vector3d, 3>>> world(n_objects);
  double spacing = options.sample_spacing_fraction * r;
  for (std::size_t k = 0; k < n_objects; ++k) {
    const auto& o = scene.objects[k];
    world[k].reserve(o.mesh.triangles.size());
    for (const auto& tri : o.mesh.triangles) {
      world[k].push_back({o.spec.pose_in_world * o.mesh.vertices_m[tri[0]],
                          o.spec.pose_in_world * o.mesh.vertices_m[tri[1]],
                          o.spec.pose_in_world * o.mesh.vertices_m[tri[2]]});
    }
  }
  for (int pass = 0; pass < 8; ++pass) {
    double samples = 0;
    for (const auto& tris : world) {
      for (const auto& t : tris) {
        const auto n = static_cast<double>(subdivisions(t[0], t[1], t[2], spacing));
        samples += n * n;
      }
    }
    if (samples <= static_cast<double>(options.max_samples)) break;
    spacing *= std::sqrt(samples / static_cast<double>(options.max_samples)) * 1.05;
  }
  out.sample_spacing_m = spacing;

  const double cos_max = std::cos(options.max_normal_angle_deg * std::numbers::pi / 180.0);
  for (std::size_t k = 0; k < n_objects; ++k) {
    const auto& mesh = scene.objects[k].mesh;
    const auto face_of = group_faces(mesh, options.face_angle_deg);
    auto& obj = out.objects[k];
    const TouchGrid grid(touches[k], r, cos_max);
    for (std::size_t t = 0; t < world[k].size(); ++t) {
      const auto& [a, b, c] = world[k][t];
      const std::size_t fi = face_of[t];
      if (fi >= obj.faces.size()) {
        obj.faces.resize(fi + 1);
        const Vector3d n = unit_normal(a, b, c);
        for (int d = 0; d < 3; ++d)
          obj.faces[fi].normal[d] = n[d];
      }
      auto& face = obj.faces[fi];
      const double area = 0.5 * (b - a).cross(c - a).norm();
      const Vector3d centre = (a + b + c) / 3.0;
      for (int d = 0; d < 3; ++d)
        face.centre_m[d] += area * centre[d];
      ++face.triangles;
      face.area_m2 += area;
      if (!touches[k].empty()) {
        const Vector3d n = unit_normal(a, b, c);
        face.covered_m2 += covered_area(a, b, c, subdivisions(a, b, c, spacing),
                                        [&](const Vector3d& q) { return grid.covers(q, n); });
      }
    }
    for (auto& face : obj.faces) {
      for (double& x : face.centre_m)
        x /= face.area_m2;
      obj.area_m2 += face.area_m2;
      obj.covered_m2 += face.covered_m2;
    }
  }
  return out;
}

}  // namespace hapticd::tools::explore
