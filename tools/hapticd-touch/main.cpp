// hapticd-touch: moves one fingertip proxy through a scene along a path and prints, per step, the
// proxy position, the force and the contact. Researchers check scenes with it; tests use it too.
//   hapticd-touch --scene S --path P.csv [--json] [--radius-m R]
//   hapticd-touch --scene S --describe
// Meshes are imported by hapticd-mesh-import (next to this program, or --mesh-importer) in a
// process of its own, killed after --mesh-import-timeout-s (default 20).
// P.csv: header "t,x,y,z", then one sample per line: seconds, metres, world frame.
// Force: hapticd::force::ideal_force (spring to the proxy with the touched object's k, damping
// along the normal on the tracked velocity from the path).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "hapticd/collision/scene.hpp"
#include "hapticd/collision/touch_world.hpp"
#include "hapticd/common/text.hpp"
#include "hapticd/force_control/ideal.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/mesh_importer.hpp"

namespace hc = hapticd::collision;

namespace {

struct Sample {
  double t_s;
  Eigen::Vector3d p_m;
};

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using hapticd::common::trim;

std::vector<Sample> read_path(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw UsageError(file + ": cannot open");
  std::vector<Sample> out;
  std::string line;
  int line_no = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string where = file + ":" + std::to_string(line_no) + ": ";
    if (line.size() > 1024) throw UsageError(where + "line too long");
    std::string_view v = trim(line);
    if (v.empty() || v.front() == '#') continue;
    if (!header) {
      std::string h;
      for (char c : v) {
        if (c != ' ' && c != '\t') h += c;
      }
      if (h != "t,x,y,z") throw UsageError(where + "expected the header 't,x,y,z'");
      header = true;
      continue;
    }
    double f[4];
    std::string_view rest = v;
    for (int i = 0; i < 4; ++i) {
      const std::size_t comma = rest.find(',');
      const std::string field(trim(rest.substr(0, comma)));
      if (field.empty()) throw UsageError(where + "expected 4 comma-separated numbers 't,x,y,z'");
      const auto parsed = hapticd::common::parse_double(field);
      if (!parsed) {
        throw UsageError(where + "field " + std::to_string(i + 1) + " '" + field +
                         "': not a finite number");
      }
      f[i] = *parsed;
      if (comma == std::string_view::npos) {
        if (i != 3) throw UsageError(where + "expected 4 comma-separated numbers 't,x,y,z'");
        rest = {};
      } else {
        if (i == 3) throw UsageError(where + "more than 4 fields");
        rest = rest.substr(comma + 1);
      }
    }
    const Sample s{f[0], Eigen::Vector3d(f[1], f[2], f[3])};
    if (s.p_m.cwiseAbs().maxCoeff() > 100.0) throw UsageError(where + "position beyond 100 m");
    if (!out.empty() && !(s.t_s > out.back().t_s)) {
      throw UsageError(where + "t must increase (previous " + std::to_string(out.back().t_s) + ")");
    }
    out.push_back(s);
    if (out.size() > 10'000'000) throw UsageError(where + "more than 10 million samples");
  }
  if (!header) throw UsageError(file + ": empty (expected the header 't,x,y,z')");
  return out;
}

using Json = nlohmann::ordered_json;

Json vec_json(const Eigen::Vector3d& v) {
  return Json::array({v.x(), v.y(), v.z()});
}

void print_json(const Json& j) {
  std::printf("%s\n", j.dump(-1, ' ', false, Json::error_handler_t::replace).c_str());
}

std::string vec(const Eigen::Vector3d& v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "(%.6f, %.6f, %.6f)", v.x(), v.y(), v.z());
  return buf;
}

void describe(const hc::Scene& scene) {
  Json objects = Json::array();
  for (const hc::SceneObject& o : scene.objects) {
    objects.push_back(
        {{"name", o.spec.name},
         {"mesh", o.spec.mesh_path.string()},
         {"triangles", o.mesh.triangles.size()},
         {"vertices", o.mesh.vertices_m.size()},
         {"stiffness_n_per_m", o.spec.stiffness_n_per_m},
         {"damping_ns_per_m", o.spec.damping_n_s_per_m},
         {"bounds_m",
          {{"min", vec_json(o.world_bounds_m.min())}, {"max", vec_json(o.world_bounds_m.max())}}}});
  }
  print_json({{"scene", scene.name}, {"source", scene.source}, {"objects", std::move(objects)}});
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Moves one fingertip proxy through a scene along a path (hapticd touch stage)."};
  std::string scene_path;
  std::string path_csv;
  bool json = false;
  bool describe_only = false;
  double radius_m = 0.008;
  // Meshes are imported by hapticd-mesh-import in a bounded process, as in the daemon.
  hc::MeshLimits limits;
  std::string importer;
  hapticd::tools::add_mesh_importer_option(app, importer);
  app.add_option("--mesh-import-timeout-s", limits.import_timeout_s,
                 "per mesh; then the importer is killed")
      ->check(CLI::Range(hc::kMinImportTimeoutS, hc::kMaxImportTimeoutS));
  app.add_option("--scene", scene_path, "scene file (config/scenes/*.ini)")->required();
  auto* path_opt = app.add_option("--path", path_csv, "CSV path 't,x,y,z' (s, m, world frame)");
  app.add_flag("--json", json, "one JSON object per line per step");
  auto* describe_opt =
      app.add_flag("--describe", describe_only, "print the scene's objects and bounds as JSON");
  app.add_option("--radius-m", radius_m, "fingertip proxy radius (m)")
      ->check(CLI::Range(0.0005, 0.05));
  path_opt->excludes(describe_opt);
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  if (!describe_only && path_csv.empty()) {
    std::fprintf(stderr, "hapticd-touch: --path or --describe is required\n");
    return 2;
  }
  if (!hapticd::tools::use_mesh_importer("hapticd-touch", importer, limits)) return 2;
  try {
    const hc::Scene scene = hc::load_scene(scene_path, limits);
    if (describe_only) {
      describe(scene);
      return 0;
    }
    const std::vector<Sample> samples = read_path(path_csv);
    hc::TouchWorld world(scene);
    constexpr std::size_t kFinger = 1;  // the index finger
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const Sample& s = samples[i];
      const hc::TouchStatus st = world.update_fingertip(kFinger, s.p_m, radius_m);
      if (st == hc::TouchStatus::kBadInput) {
        std::fprintf(stderr, "hapticd-touch: %s: sample %zu rejected as bad input\n",
                     path_csv.c_str(), i + 1);
        return 1;
      }
      const hc::ProxyState& p = world.proxies()[kFinger];
      // The force the finger would feel: force_control's ideal force (spring from the tracked
      // point to the proxy with the touched object's stiffness, damping along the normal).
      hapticd::force::FingertipInput in;
      in.proxy_m = p.proxy_m;
      in.tracked_m = p.tracked_m;
      if (i > 0) {
        in.tracked_velocity_m_s = (s.p_m - samples[i - 1].p_m) / (s.t_s - samples[i - 1].t_s);
      }
      in.stiffness_n_per_m = p.stiffness_n_per_m;
      in.damping_n_s_per_m = p.damping_n_s_per_m;
      in.in_contact = p.in_contact;
      const Eigen::Vector3d f = hapticd::force::ideal_force(in);
      if (json) {
        Json step{{"t", s.t_s}, {"proxy", vec_json(p.proxy_m)}, {"force", vec_json(f)}};
        step["contact"] = p.in_contact ? Json{{"object", world.object_name(p.contact.object)},
                                              {"point", vec_json(p.contact.point_m)},
                                              {"normal", vec_json(p.contact.normal)}}
                                       : Json(nullptr);
        print_json(step);
      } else {
        std::printf("t=%.6f proxy=%s force=%s", s.t_s, vec(p.proxy_m).c_str(), vec(f).c_str());
        if (p.in_contact) {
          std::printf(" contact=%s point=%s normal=%s\n",
                      world.object_name(p.contact.object).c_str(), vec(p.contact.point_m).c_str(),
                      vec(p.contact.normal).c_str());
        } else {
          std::printf(" contact=none\n");
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-touch: %s\n", e.what());
    return 2;
  }
  return 0;
}
