// make-demo-scene: writes the demo scene's meshes (binary PLY, millimetres), deterministically.
//   sculpture: a closed, star-shaped "bust" of about 100k triangles (a cube-sphere with a smooth
//              radial relief), so no self-intersection is possible;
//   shell:     a thin open wave-shaped sheet (zero thickness), the pop-through test object.
// The build runs it (see CMakeLists.txt) so the repository ships no large mesh.
#include <fcntl.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "hapticd/tools/cli.hpp"

namespace {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices_mm;
  std::vector<std::array<std::int32_t, 3>> triangles;
};

/// Radius of the sculpture's surface in direction d (unit), millimetres.
double sculpture_radius_mm(const Eigen::Vector3d& d) {
  const double theta = std::acos(std::clamp(d.z(), -1.0, 1.0));
  const double phi = std::atan2(d.y(), d.x());
  double r = 90.0;
  r *= 1.0 + 0.22 * std::exp(-std::pow((theta - 0.55) / 0.35, 2));         // a head
  r *= 1.0 - 0.18 * std::exp(-std::pow((theta - 1.05) / 0.18, 2));         // a neck
  r *= 1.0 + 0.06 * std::sin(3.0 * phi) * std::sin(2.0 * theta);           // shoulders and folds
  r *= 1.0 + 0.025 * std::sin(9.0 * phi + 2.0 * theta) * std::sin(theta);  // drapery ridges
  r *= 1.0 + 0.012 * std::sin(23.0 * theta) * std::cos(17.0 * phi);        // fine texture
  return r;
}

/// Cube-sphere with n x n cells per face, displaced to the sculpture's surface: 12 n^2 triangles.
Mesh sculpture(int n) {
  Mesh m;
  // Shared vertices across cube faces: key vertices by their integer lattice point.
  const int s = n;
  std::vector<std::int32_t> index(static_cast<std::size_t>((s + 1) * (s + 1) * (s + 1)), -1);
  auto vertex = [&](int i, int j, int k) {
    const std::size_t key = static_cast<std::size_t>((i * (s + 1) + j) * (s + 1) + k);
    if (index[key] >= 0) return index[key];
    Eigen::Vector3d c(2.0 * i / s - 1.0, 2.0 * j / s - 1.0, 2.0 * k / s - 1.0);
    // Equal-angle warp: more uniform triangles on the sphere than the plain cube projection.
    for (int a = 0; a < 3; ++a)
      c[a] = std::tan(c[a] * std::numbers::pi / 4.0);
    const Eigen::Vector3d d = c.normalized();
    const Eigen::Vector3d p = d * sculpture_radius_mm(d);
    index[key] = static_cast<std::int32_t>(m.vertices_mm.size());
    m.vertices_mm.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(1.35 * p.z()));
    return index[key];
  };
  // Each cube face: a fixed axis at 0 or s, the other two running; outward winding.
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      for (int u = 0; u < s; ++u) {
        for (int v = 0; v < s; ++v) {
          auto at = [&](int uu, int vv) {
            std::array<int, 3> ijk{};
            ijk[axis] = side * s;
            ijk[(axis + 1) % 3] = uu;
            ijk[(axis + 2) % 3] = vv;
            return vertex(ijk[0], ijk[1], ijk[2]);
          };
          const std::int32_t a = at(u, v), b = at(u + 1, v), c = at(u + 1, v + 1), d = at(u, v + 1);
          if (side == 1) {
            m.triangles.push_back({a, b, c});
            m.triangles.push_back({a, c, d});
          } else {
            m.triangles.push_back({a, c, b});
            m.triangles.push_back({a, d, c});
          }
        }
      }
    }
  }
  return m;
}

/// A wave-shaped open sheet, 200 x 150 mm, zero thickness.
Mesh shell(int nx, int ny) {
  Mesh m;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const double x = -100.0 + 200.0 * i / nx;
      const double y = -75.0 + 150.0 * j / ny;
      const double z = 18.0 * std::sin(x / 35.0) * std::cos(y / 50.0) + 0.002 * x * x;
      m.vertices_mm.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                 static_cast<float>(z));
    }
  }
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const std::int32_t a = j * (nx + 1) + i, b = a + 1, c = a + nx + 2, d = a + nx + 1;
      m.triangles.push_back({a, b, c});
      m.triangles.push_back({a, c, d});
    }
  }
  return m;
}

/// Writes binary little-endian PLY atomically: temp file, fsync, rename, fsync of the folder.
void write_ply(const std::filesystem::path& path, const Mesh& m) {
  std::string data = "ply\nformat binary_little_endian 1.0\ncomment hapticd make-demo-scene, mm\n";
  data += "element vertex " + std::to_string(m.vertices_mm.size()) +
          "\nproperty float x\nproperty float y\nproperty float z\n";
  data += "element face " + std::to_string(m.triangles.size()) +
          "\nproperty list uchar int vertex_indices\nend_header\n";
  const std::size_t header = data.size();
  data.resize(header + m.vertices_mm.size() * 12 + m.triangles.size() * 13);
  char* out = data.data() + header;
  for (const auto& v : m.vertices_mm) {
    std::memcpy(out, v.data(), 12);
    out += 12;
  }
  for (const auto& t : m.triangles) {
    *out++ = 3;
    std::memcpy(out, t.data(), 12);
    out += 12;
  }
  const std::filesystem::path tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(tmp.string() + ": cannot create: " + std::strerror(errno));
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      throw std::runtime_error(tmp.string() + ": write failed: " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    throw std::runtime_error(tmp.string() + ": fsync/close failed: " + std::strerror(errno));
  }
  std::filesystem::rename(tmp, path);
  const int dir = ::open(path.parent_path().c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    (void)::fsync(dir);
    ::close(dir);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Writes the demo scene's meshes (binary PLY, millimetres) into a folder."};
  std::filesystem::path out_dir;
  int cells = 91;
  app.add_option("--out", out_dir, "folder to write demo-sculpture.ply and demo-shell.ply into")
      ->required();
  app.add_option("--cells", cells, "sculpture cells per cube face (12 n^2 triangles)")
      ->check(CLI::Range(4, 400));
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  try {
    std::filesystem::create_directories(out_dir);
    const Mesh s = sculpture(cells);
    write_ply(out_dir / "demo-sculpture.ply", s);
    const Mesh sh = shell(60, 45);
    write_ply(out_dir / "demo-shell.ply", sh);
    std::printf("%s: sculpture %zu triangles, shell %zu triangles\n", out_dir.c_str(),
                s.triangles.size(), sh.triangles.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make-demo-scene: %s\n", e.what());
    return 1;
  }
  return 0;
}
