#include "path.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "hapticd/force_control/guidance.hpp"

namespace hapticd::tools::explore {

std::vector<Eigen::Vector3d> fingertip_track(const std::vector<daemon::bag::ContactsRecord>& c,
                                             const std::string& source,
                                             const PathOptions& options) {
  if (options.finger >= 5) {
    throw std::invalid_argument("finger " + std::to_string(options.finger) + ": 0..4");
  }
  std::vector<Eigen::Vector3d> out;
  out.reserve(c.size());
  double reach_m = 0.0;
  for (const auto& r : c) {
    const auto& a = r.fingers[options.finger].proxy_m;
    const Eigen::Vector3d p(a[0], a[1], a[2]);
    const auto where = [&] {
      return source + ": message id " + std::to_string(r.row_id) + " (seq " +
             std::to_string(r.seq) + "): ";
    };
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > force::kMaxGuideCoordinate_m) {
      char v[96];
      std::snprintf(v, sizeof v, "%g %g %g", p.x(), p.y(), p.z());
      throw std::runtime_error(where() + "fingertip at " + v +
                               " m: not finite or beyond 5 m (not a hapticd session?)");
    }
    if (!out.empty() && (p - out.back()).norm() > options.max_jump_m) {
      char v[128];
      std::snprintf(v, sizeof v,
                    "the fingertip jumps %.3f m from the message before (more than %g m)",
                    (p - out.back()).norm(), options.max_jump_m);
      throw std::runtime_error(where() + v);
    }
    if (!out.empty()) reach_m = std::max(reach_m, (p - out.front()).norm());
    out.push_back(p);
  }
  if (out.empty()) throw std::runtime_error(source + ": no contacts messages");
  if (reach_m < options.spacing_m) {
    throw std::runtime_error(source + ": the fingertip never moved " +
                             std::to_string(options.spacing_m) + " m from where it started");
  }
  return out;
}

std::vector<Eigen::Vector3d> resample(const std::vector<Eigen::Vector3d>& p, double spacing_m) {
  std::vector<Eigen::Vector3d> out;
  if (p.empty()) return out;
  out.push_back(p.front());
  double carried = 0.0;  // arc length since the last point written
  for (std::size_t i = 1; i < p.size(); ++i) {
    const Eigen::Vector3d d = p[i] - p[i - 1];
    const double len = d.norm();
    double at = spacing_m - carried;  // along this step, where the next point falls
    while (at <= len) {
      out.push_back(p[i - 1] + d * (at / len));
      at += spacing_m;
    }
    carried = len - (at - spacing_m);
  }
  if (carried >= 0.5 * spacing_m || out.size() == 1) {
    out.push_back(p.back());
  } else {
    out.back() = p.back();
  }
  return out;
}

std::vector<Eigen::Vector3d> smooth(const std::vector<Eigen::Vector3d>& p, std::size_t half_width) {
  std::vector<Eigen::Vector3d> out(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    // Symmetric about i, as wide as the nearer end allows: the ends stay.
    const std::size_t k = std::min({half_width, i, p.size() - 1 - i});
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t j = i - k; j <= i + k; ++j)
      sum += p[j];
    out[i] = sum / static_cast<double>(2 * k + 1);
  }
  return out;
}

std::vector<Eigen::Vector3d> guide_path_points(const std::vector<std::vector<Eigen::Vector3d>>& t,
                                               const PathOptions& options) {
  std::vector<Eigen::Vector3d> joined;
  for (const auto& track : t)
    joined.insert(joined.end(), track.begin(), track.end());
  std::vector<Eigen::Vector3d> even = resample(joined, options.spacing_m);
  const auto half = static_cast<std::size_t>(std::lround(options.smooth_m / options.spacing_m));
  std::vector<Eigen::Vector3d> out = resample(smooth(even, half), options.spacing_m);
  if (out.size() > force::kMaxGuidePoints) {
    char what[160];
    std::snprintf(what, sizeof what,
                  "the path would have %zu points (%.2f m at %g m spacing), at most %zu: use a "
                  "larger --spacing-m",
                  out.size(), static_cast<double>(out.size() - 1) * options.spacing_m,
                  options.spacing_m, force::kMaxGuidePoints);
    throw std::runtime_error(what);
  }
  return out;
}

std::string guide_path_csv(const std::vector<Eigen::Vector3d>& points, double corridor_radius_m,
                           const std::vector<std::string>& comment) {
  std::string out;
  for (const auto& c : comment)
    out += "# " + c + "\n";
  char line[96];
  std::snprintf(line, sizeof line, "corridor_radius_m,%.4f\nx_m,y_m,z_m\n", corridor_radius_m);
  out += line;
  for (const Eigen::Vector3d& p : points) {
    std::snprintf(line, sizeof line, "%.7f,%.7f,%.7f\n", p.x(), p.y(), p.z());
    out += line;
  }
  return out;
}

}  // namespace hapticd::tools::explore
