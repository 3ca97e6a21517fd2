// hapticd-explore analyse BAG --scene SCENE [--json] [--radius-m R]: how a recorded session
// explored a scene. Per object and per face (triangles grouped by normal), the fraction of the
// surface the fingertip contacts came within the contact radius of; per object the contact time
// and the time to first touch (definitions: docs/EXPLORATION.md, "Analysing a session").
// BAG is a bag hapticd-record (or the daemon's [record]) wrote with /hapticd/contacts in it; SCENE
// the scene file the session touched. Meshes are imported by hapticd-mesh-import (next to this
// program, or --mesh-importer), as in the daemon.
//
// hapticd-explore path BAG... --out PATH.csv [--finger N] [--spacing-m S] [--smooth-m W]
//   [--radius-m R]: a guide path from recorded sessions (docs/EXPLORATION.md, "Guide paths from
//   sessions"): the fingertip's track through the bags, joined in the order given, resampled
//   every S, smoothed over W either side, written (atomically) in the format the daemon's
//   `guide` loads, after loading it back with the daemon's own parser.
// Exit status: 0 done, 1 a bag or scene that cannot be read (the message names it), 2 usage.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "coverage.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/collision/scene.hpp"
#include "hapticd/daemon/bag/contacts.hpp"
#include "hapticd/force_control/guidance.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/mesh_importer.hpp"
#include "path.hpp"

namespace {

namespace hc = hapticd::collision;
namespace ex = hapticd::tools::explore;

nlohmann::json to_json(const ex::SessionCoverage& s, const std::string& bag,
                       const std::string& scene, const ex::CoverageOptions& o) {
  nlohmann::json j;
  j["bag"] = bag;
  j["scene"] = scene;
  j["contact_radius_m"] = o.contact_radius_m;
  j["sample_spacing_m"] = s.sample_spacing_m;
  j["messages"] = s.messages;
  j["duration_s"] = s.duration_s;
  j["objects"] = nlohmann::json::array();
  for (const auto& obj : s.objects) {
    nlohmann::json jo;
    jo["name"] = obj.name;
    jo["area_m2"] = obj.area_m2;
    jo["covered_m2"] = obj.covered_m2;
    jo["coverage"] = obj.fraction();
    jo["contact_points"] = obj.contact_points;
    jo["contact_time_s"] = obj.contact_time_s;
    jo["first_touch_s"] =
        obj.first_touch_s < 0 ? nlohmann::json() : nlohmann::json(obj.first_touch_s);
    jo["faces"] = nlohmann::json::array();
    for (const auto& f : obj.faces) {
      jo["faces"].push_back({{"triangles", f.triangles},
                             {"area_m2", f.area_m2},
                             {"covered_m2", f.covered_m2},
                             {"coverage", f.fraction()},
                             {"normal", {f.normal[0], f.normal[1], f.normal[2]}},
                             {"centre_m", {f.centre_m[0], f.centre_m[1], f.centre_m[2]}}});
    }
    j["objects"].push_back(std::move(jo));
  }
  return j;
}

void print_text(const ex::SessionCoverage& s, const ex::CoverageOptions& o) {
  std::printf(
      "session: %.3f s, %zu contacts messages; contact radius %.4f m, sampled every %.5f m\n",
      s.duration_s, s.messages, o.contact_radius_m, s.sample_spacing_m);
  for (const auto& obj : s.objects) {
    std::printf("object %s: coverage %.2f %% of %.6f m2, contact %.3f s, first touch ",
                obj.name.c_str(), 100.0 * obj.fraction(), obj.area_m2, obj.contact_time_s);
    if (obj.first_touch_s < 0) {
      std::printf("never\n");
    } else {
      std::printf("%.3f s\n", obj.first_touch_s);
    }
    for (std::size_t i = 0; i < obj.faces.size(); ++i) {
      const auto& f = obj.faces[i];
      std::printf(
          "  face %zu: coverage %6.2f %% of %.6f m2 (%zu triangles, normal %+.2f %+.2f %+.2f, "
          "centre %.4f %.4f %.4f)\n",
          i, 100.0 * f.fraction(), f.area_m2, f.triangles, f.normal[0], f.normal[1], f.normal[2],
          f.centre_m[0], f.centre_m[1], f.centre_m[2]);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hapticd-explore: how a recorded session explored its scene"};
  app.require_subcommand(1);
  auto* analyse = app.add_subcommand("analyse", "coverage of the scene's objects and faces");
  std::string bag_dir, scene_path;
  bool json = false;
  ex::CoverageOptions options;
  hc::MeshLimits limits;
  std::string importer;
  analyse->add_option("BAG", bag_dir, "bag folder (with /hapticd/contacts)")->required();
  analyse->add_option("--scene", scene_path, "the scene file the session touched")->required();
  analyse->add_flag("--json", json, "one JSON object");
  analyse->add_option("--radius-m", options.contact_radius_m, "contact radius (m)")
      ->check(CLI::Range(0.0005, 0.05));
  hapticd::tools::add_mesh_importer_option(*analyse, importer);
  auto* path = app.add_subcommand("path", "a guide path from the fingertip's track in sessions");
  std::vector<std::string> path_bags;
  std::string out_path;
  ex::PathOptions path_options;
  path->add_option("BAG", path_bags, "bag folders (with /hapticd/contacts), joined in this order")
      ->required();
  path->add_option("--out", out_path, "the guide path file to write (CSV)")->required();
  path->add_option("--finger", path_options.finger, "0 thumb .. 4 little (default 1, the index)")
      ->check(CLI::Range(0, 4));
  path->add_option("--spacing-m", path_options.spacing_m, "between points (m, default 0.01)")
      ->check(CLI::Range(0.001, 0.1));
  path->add_option("--smooth-m", path_options.smooth_m,
                   "moving average half-width along the track (m, default 0.02; 0: none)")
      ->check(CLI::Range(0.0, 0.5));
  path->add_option("--radius-m", path_options.corridor_radius_m,
                   "the corridor radius written (m, default 0.02)")
      ->check(
          CLI::Range(hapticd::force::kMinCorridorRadius_m, hapticd::force::kMaxCorridorRadius_m));
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  if (path->parsed()) {
    try {
      std::vector<std::vector<Eigen::Vector3d>> tracks;
      std::vector<std::string> comment{"A guide path made by hapticd-explore path from the " +
                                       std::to_string(path_bags.size()) + " session(s):"};
      for (const auto& b : path_bags) {
        tracks.push_back(
            ex::fingertip_track(hapticd::daemon::bag::read_contacts(b), b, path_options));
        comment.push_back("  " + b + " (" + std::to_string(tracks.back().size()) + " samples)");
      }
      char how[160];
      std::snprintf(how, sizeof how,
                    "finger %zu's proxy, joined in that order, every %g m, smoothed over %g m "
                    "either side",
                    path_options.finger, path_options.spacing_m, path_options.smooth_m);
      comment.emplace_back(how);
      const auto points = ex::guide_path_points(tracks, path_options);
      const std::string csv = ex::guide_path_csv(points, path_options.corridor_radius_m, comment);
      // What the daemon will read: loaded back with its parser before it is written.
      const auto loaded = hapticd::force::parse_guide_path(csv, out_path);
      hapticd::calib::write_file_atomically(out_path, csv);
      std::printf("%s: %zu points, %.3f m, corridor %.3f m\n", out_path.c_str(),
                  loaded.points_m().size(), loaded.length_m(), loaded.corridor_radius_m());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "hapticd-explore: %s\n", e.what());
      return 1;
    }
    return 0;
  }
  if (!hapticd::tools::use_mesh_importer("hapticd-explore", importer, limits)) return 2;
  try {
    const auto contacts = hapticd::daemon::bag::read_contacts(bag_dir);
    const hc::Scene scene = hc::load_scene(scene_path, limits);
    const auto result = ex::analyse(scene, contacts, options);
    if (json) {
      std::printf("%s\n", to_json(result, bag_dir, scene_path, options).dump().c_str());
    } else {
      print_text(result, options);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-explore: %s\n", e.what());
    return 1;
  }
  return 0;
}
