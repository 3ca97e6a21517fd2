// hapticd-hand: inspect the hand model from the command line.
//   hapticd-hand joints    the 23 joints in model order with unit and range
//   hapticd-hand project   CSV of sensor angles (deg) on stdin -> projected rows + distance moved
//   hapticd-hand fk        CSV of sensor angles (deg) on stdin -> fingertip positions (m)
#include <CLI/CLI.hpp>
#include <array>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "hapticd/common/text.hpp"
#include "hapticd/hand_model/constraints.hpp"
#include "hapticd/hand_model/joints.hpp"
#include "hapticd/hand_model/kinematics.hpp"
#include "hapticd/hand_model/side.hpp"
#include "hapticd/tools/cli.hpp"

namespace {

using namespace hapticd::hand;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;
constexpr int kExitBadRow = 1;
constexpr int kExitUsage = 2;

using hapticd::common::trim;

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (true) {
    const auto c = line.find(',', pos);
    out.push_back(
        trim(line.substr(pos, c == std::string_view::npos ? std::string_view::npos : c - pos)));
    if (c == std::string_view::npos) break;
    pos = c + 1;
  }
  return out;
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string mask_list(std::uint32_t mask) {
  std::string s;
  for (int k = 1; k <= kMaxConstraintNumber; ++k)
    if ((mask >> (k - 1)) & 1U) s += (s.empty() ? "" : " ") + std::to_string(k);
  return s;
}

/// The columns of the input: which sensor each column holds. All 22 sensor names, or the 18 of
/// a glove without DIP sensors (the DIPs are then derived by constraint 9).
struct Header {
  std::vector<Sensor> columns;
  int sensor_count = 22;
};

std::optional<Header> parse_header(std::string_view line, std::string& error) {
  Header h;
  std::array<bool, kMaxSensors> seen{};
  for (std::string_view name : split(line)) {
    const auto s = sensor_from_name(name);
    if (!s) {
      error = "unknown column '" + std::string(name) + "' (hapticd-hand project --help lists them)";
      return std::nullopt;
    }
    if (seen[static_cast<std::size_t>(*s)]) {
      error = "column '" + std::string(name) + "' given twice";
      return std::nullopt;
    }
    seen[static_cast<std::size_t>(*s)] = true;
    h.columns.push_back(*s);
  }
  const Sensor dips[] = {Sensor::kIndexDip, Sensor::kMiddleDip, Sensor::kRingDip,
                         Sensor::kLittleDip};
  int dip_count = 0;
  for (Sensor d : dips)
    dip_count += seen[static_cast<std::size_t>(d)] ? 1 : 0;
  if (dip_count != 0 && dip_count != 4) {
    error = "give all four DIP columns or none (18-sensor data: DIPs derived from PIPs)";
    return std::nullopt;
  }
  h.sensor_count = dip_count == 4 ? 22 : 18;
  for (std::size_t i = 0; i < kMaxSensors; ++i) {
    const auto s = static_cast<Sensor>(i);
    const bool is_dip = s == Sensor::kIndexDip || s == Sensor::kMiddleDip ||
                        s == Sensor::kRingDip || s == Sensor::kLittleDip;
    if (!seen[i] && !(is_dip && h.sensor_count == 18)) {
      error = "missing column '" + std::string(sensor_name(s)) + "'";
      return std::nullopt;
    }
  }
  return h;
}

/// Reads one data row into sensor angles (radians); false with a message for a bad row.
bool parse_row(std::string_view line, const Header& h, double dip_per_pip, SensorAngles& out,
               std::string& error) {
  const auto cells = split(line);
  if (cells.size() != h.columns.size()) {
    error = "expected " + std::to_string(h.columns.size()) + " columns, got " +
            std::to_string(cells.size());
    return false;
  }
  out.fill(0.0);
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const std::string_view cell = cells[c];
    const auto parsed = hapticd::common::parse_double(cell);
    if (!parsed) {
      error = "column '" + std::string(sensor_name(h.columns[c])) + "': '" + std::string(cell) +
              "' is not a finite number";
      return false;
    }
    const double v = *parsed;
    if (std::abs(v) > 1e4) {
      error = "column '" + std::string(sensor_name(h.columns[c])) + "': '" + std::string(cell) +
              "' is not a finite angle in degrees (|value| <= 10000)";
      return false;
    }
    out[static_cast<std::size_t>(h.columns[c])] = v / kDegPerRad;
  }
  derive_missing_dips(h.sensor_count, out, dip_per_pip);
  return true;
}

struct Options {
  std::string constraints = HAPTICD_DEFAULT_CONSTRAINTS;
  bool strict = false;
  double hand_length_m = 0.19;
  double hand_breadth_m = 0.085;
  std::string side = "right";  ///< --side (--left: the same as --side left)
  bool left = false;
  bool no_project = false;
};

/// Runs a per-row command over stdin. `row` writes the output line for good input.
template <class RowFn>
int run_rows(const Options& opt, const std::string& header_out, RowFn&& row) {
  const ConstraintSet set = ConstraintSet::load(opt.constraints);
  std::string line;
  int line_no = 0;
  std::optional<Header> header;
  int bad = 0;
  while (std::getline(std::cin, line)) {
    ++line_no;
    const std::string_view l = trim(line);
    if (l.empty() || l.front() == '#') continue;
    std::string error;
    if (!header) {
      header = parse_header(l, error);
      if (!header) {
        std::cerr << "hapticd-hand: stdin:" << line_no << ": header: " << error << "\n";
        return kExitUsage;
      }
      std::cout << header_out << "\n";
      continue;
    }
    SensorAngles s;
    if (!parse_row(l, *header, set.dip_per_pip(), s, error) || !row(s, error)) {
      std::cerr << "hapticd-hand: stdin:" << line_no << ": " << error << "\n";
      ++bad;
      if (opt.strict) return kExitBadRow;
    }
  }
  if (!header) {
    std::cerr << "hapticd-hand: stdin: no header row\n";
    return kExitUsage;
  }
  if (bad > 0) std::cerr << "hapticd-hand: " << bad << " bad row(s) skipped\n";
  return 0;
}

int cmd_joints(const Options& opt) {
  const ConstraintSet set = ConstraintSet::load(opt.constraints);
  for (std::size_t i = 0; i < kJointCount; ++i) {
    const auto j = static_cast<Joint>(i);
    const auto [lo, hi] = set.joint_range_rad(j);
    std::cout << joint_name(j) << " rad ";
    if (std::isinf(lo) && std::isinf(hi)) {
      std::cout << "unbounded\n";
      continue;
    }
    std::cout << "[" << fmt(lo) << ", " << fmt(hi) << "] = [" << fmt(lo * kDegPerRad) << ", "
              << fmt(hi * kDegPerRad) << "] deg\n";
  }
  return 0;
}

std::string sensor_header() {
  std::string h;
  for (std::size_t i = 0; i < kMaxSensors; ++i)
    h += std::string(i ? "," : "") + std::string(sensor_name(static_cast<Sensor>(i)));
  return h;
}

int cmd_project(const Options& opt) {
  const Projector proj(ConstraintSet::load(opt.constraints));
  return run_rows(opt, sensor_header() + ",distance_deg,violated",
                  [&](const SensorAngles& in, std::string& error) {
                    SensorAngles out;
                    ProjectionReport rep;
                    proj.project(in, out, rep);
                    if (rep.status != ProjectionStatus::kOk) {
                      error = "projection: " + std::string(to_string(rep.status));
                      return false;
                    }
                    std::string l;
                    for (std::size_t i = 0; i < kMaxSensors; ++i)
                      l += fmt(out[i] * kDegPerRad) + ",";
                    std::cout << l << fmt(rep.distance_rad * kDegPerRad) << ","
                              << mask_list(rep.violated_mask) << "\n";
                    return true;
                  });
}

int cmd_fk(const Options& opt) {
  const Projector proj(ConstraintSet::load(opt.constraints));
  // --side was checked against side_from_name when parsed.
  const Side side = opt.left ? Side::kLeft : side_from_name(opt.side).value_or(Side::kRight);
  const HandGeometry geo =
      HandGeometry::from_hand_size(opt.hand_length_m, opt.hand_breadth_m, side);
  const char* names[] = {"thumb", "index", "middle", "ring", "little"};
  std::string header;
  for (const char* n : names)
    for (const char* ax : {"x", "y", "z"})
      header += std::string(header.empty() ? "" : ",") + n + "_" + ax + "_m";
  HandPose pose;
  return run_rows(opt, header, [&](const SensorAngles& in, std::string& error) {
    SensorAngles s = in;
    if (!opt.no_project) {
      ProjectionReport rep;
      proj.project(in, s, rep);
      if (rep.status != ProjectionStatus::kOk) {
        error = "projection: " + std::string(to_string(rep.status));
        return false;
      }
    }
    JointAngles q;
    joints_from_sensor_angles(s, q);
    forward_kinematics(geo, q, Eigen::Isometry3d::Identity(), pose);
    std::string l;
    for (const auto& tip : pose.fingertips_wrist_m)
      for (int k = 0; k < 3; ++k)
        l += (l.empty() ? "" : ",") + fmt(tip[k]);
    std::cout << l << "\n";
    return true;
  });
}

int run(int argc, char** argv) {
  CLI::App app{
      "hapticd-hand: inspect the hapticd hand model (joints, constraint projection, "
      "forward kinematics)"};
  app.require_subcommand(1);
  Options opt;
  const std::string csv_help =
      "Reads CSV on stdin: a header row naming the columns, then one row per sample, angles in "
      "degrees. The columns are the 22 glove sensor angles (the projection space, where the "
      "constraints live; any order): " +
      sensor_header() +
      ". Without the four *_dip columns (18-sensor data) the DIPs are derived from the PIPs "
      "(constraint 9). A bad row (wrong column count, not a number, NaN/inf) is reported on "
      "stderr with its line number and skipped; --strict stops there with exit status 1.";

  auto* joints = app.add_subcommand("joints",
                                    "List the 23 joints in model order: name, unit, range "
                                    "(from the constraint file; 'unbounded' where none)");
  auto* project = app.add_subcommand(
      "project",
      "Project sensor angles onto the constraint polytope; writes the 22 projected "
      "angles (deg), distance_deg (distance moved) and violated (constraint numbers "
      "the input broke). " +
          csv_help);
  auto* fk = app.add_subcommand(
      "fk",
      "Fingertip positions (m, wrist frame: +y distal, +z palmar, +x radial on a right hand and "
      "ulnar on a left one) per row, after "
      "projection unless --no-project. " +
          csv_help);
  for (auto* sub : {joints, project, fk})
    sub->add_option("--constraints", opt.constraints, "Constraint file")
        ->capture_default_str()
        ->check(CLI::ExistingFile);
  for (auto* sub : {project, fk})
    sub->add_flag("--strict", opt.strict, "Stop at the first bad row with exit status 1");
  fk->add_option("--hand-length", opt.hand_length_m, "Hand length, wrist crease to middle tip (m)")
      ->capture_default_str();
  fk->add_option("--hand-breadth", opt.hand_breadth_m, "Hand breadth at the knuckles (m)")
      ->capture_default_str();
  auto* side_opt = fk->add_option("--side", opt.side,
                                  "right or left: which hand's model poses the angles (a left hand "
                                  "is the right one's mirror image as a model, docs/HAND_MODEL.md)")
                       ->capture_default_str()
                       ->check([](const std::string& v) {
                         return side_from_name(v) ? std::string() : "expected right or left";
                       });
  fk->add_flag("--left", opt.left, "The same as --side left")->excludes(side_opt);
  fk->add_flag("--no-project", opt.no_project, "Pose the raw angles, not their projection");

  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  try {
    if (*joints) return cmd_joints(opt);
    if (*project) return cmd_project(opt);
    if (*fk) return cmd_fk(opt);
  } catch (const std::exception& e) {
    std::cerr << "hapticd-hand: " << e.what() << "\n";
    return kExitUsage;
  }
  return kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  // Building the command line (its help text) allocates too: nothing may escape main.
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "hapticd-hand: " << e.what() << "\n";
    return kExitUsage;
  }
}
