// hapticd-calib-eval: how good is each calibration method, measured on a simulated population.
//
// Each simulated hand wears a glove with hidden per-sensor gain/offset (spans of 60..230 counts),
// +/-2 counts of noise, 8-bit quantisation and optional abduction/flexion cross-coupling, and does
// every pose with a per-pose, per-joint execution error. For each method the hand is calibrated
// from simulated captures (through calib::PoseCapture) and the joint-angle error is measured on
// held-out random feasible poses of the hand model's constraint set (the same poses and raw
// samples for every method).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "calib_sim.hpp"
#include "hapticd/calibration/opposition.hpp"
#include "hapticd/calibration/profiles.hpp"
#include "hapticd/calibration/solver.hpp"
#include "hapticd/tools/cli.hpp"

namespace {

using namespace hapticd;
using hand::Sensor;
constexpr double kDeg = std::numbers::pi / 180.0;

enum class Group : std::size_t { kFlexion, kSpread, kThumb, kPalm, kCount };
constexpr const char* kGroupNames[] = {"flexion", "spread", "thumb", "palm_arch"};
constexpr const char* kFingerNames[] = {"thumb", "index", "middle", "ring", "little"};

int group_of(Sensor s) {
  switch (s) {
    case Sensor::kThumbRotation:
    case Sensor::kThumbMp:
    case Sensor::kThumbIp:
    case Sensor::kThumbIndexAbduction:
      return static_cast<int>(Group::kThumb);
    case Sensor::kMiddleIndexAbduction:
    case Sensor::kRingMiddleAbduction:
    case Sensor::kLittleRingAbduction:
      return static_cast<int>(Group::kSpread);
    case Sensor::kPalmArch:
      return static_cast<int>(Group::kPalm);
    case Sensor::kWristPitch:
    case Sensor::kWristYaw:
      return -1;  // tracked by the CyberForce, not calibrated by any method
    default:
      return static_cast<int>(Group::kFlexion);
  }
}

struct MethodSpec {
  std::string name;
  const calib::PoseProfile* profile;  // nullptr: factory defaults
  calib::Method method;
  bool opposition = false;  // the weighted captures plus the opposition step
};

struct Errors {
  std::vector<double> all;
  std::array<std::vector<double>, static_cast<std::size_t>(Group::kCount)> groups;
  int solve_issues = 0;  // unresolved after the repeats: those sensors keep factory values
  int repeated_poses = 0;
  int capture_failures = 0;
  // Fingertip position error (mm) of the held-out poses, all fingers and per finger; pinch gap
  // |calib::opposition_gap_m| (mm) of the held-out opposition poses, per finger touched.
  std::vector<double> tip_all;
  std::array<std::vector<double>, hand::kFingerCount> tip;
  std::vector<double> pinch_all;
  std::array<std::vector<double>, hand::kFingerCount> pinch;
};

double rms(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (double x : v)
    s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

double p95(std::vector<double> v) {
  if (v.empty()) return 0.0;
  for (double& x : v)
    x = std::abs(x);
  const auto k = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "hapticd-calib-eval: joint-angle error of each calibration method on simulated hands"};
  int hands = 200;
  int test_poses = 50;
  std::uint64_t seed = 1;
  double execution_error_deg = 5.0;
  int noise = 2;
  double coupling = 0.0;
  int sensors = 22;
  bool json = false;
  int repeats = 2;
  std::string config_dir = HAPTICD_DEFAULT_CONFIG_DIR;
  std::string test_sampler = "uniform";
  int opposition_poses = 5;
  app.add_option("--hands", hands, "simulated hands (people with gloves)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--test-poses", test_poses, "held-out random feasible poses per hand")
      ->check(CLI::Range(1, 100000));
  app.add_option("--seed", seed, "seed of the population");
  app.add_option("--execution-error-deg", execution_error_deg,
                 "sd of the per-pose, per-joint execution error (degrees)")
      ->check(CLI::Range(0.0, 45.0));
  app.add_option("--noise", noise, "raw noise, uniform +/- counts")->check(CLI::Range(0, 20));
  app.add_option("--coupling", coupling,
                 "spread sensors read + coupling x (MP flexion of the outer finger)")
      ->check(CLI::Range(-1.0, 1.0));
  app.add_option("--sensors", sensors, "glove sensor count (18 or 22)")
      ->check(CLI::IsMember({18, 22}));
  app.add_option("--repeats", repeats,
                 "times a pose named by a validation error is done again (as the guided tool does)")
      ->check(CLI::Range(0, 10));
  app.add_option("--test-sampler", test_sampler,
                 "held-out poses: uniform over the constraint polytope (rejection) or projected "
                 "(uniform box projected onto it: limit poses over-represented)")
      ->check(CLI::IsMember({"uniform", "projected"}));
  app.add_option("--opposition-poses", opposition_poses,
                 "held-out opposition poses (thumb tip on a fingertip) per finger and hand")
      ->check(CLI::Range(1, 1000));
  app.add_flag("--json", json, "print a JSON result instead of the table");
  app.add_option("--config-dir", config_dir, "directory of hapticd's data files");
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;

  calib::GloveProfile glove;
  calib::PoseProfile paper;
  calib::PoseProfile dflt;
  calib::PoseProfile vendor;
  std::optional<hand::ConstraintSet> constraints;
  std::optional<calib_sim::FeasibleSampler> sampler_storage;
  std::optional<calib_sim::OppositionPoser> poser_storage;
  std::optional<hand::Projector> projector_storage;
  try {
    glove = calib::load_glove_profile(config_dir + "/calibration/cyberglove.ini");
    paper = calib::load_pose_profile(config_dir + "/poses/paper-strict.ini");
    dflt = calib::load_pose_profile(config_dir + "/poses/default-seven.ini");
    vendor = calib::load_pose_profile(config_dir + "/poses/vendor-two-pose.ini");
    constraints = hand::ConstraintSet::load(config_dir + "/hand/constraints.ini");
    sampler_storage.emplace(*constraints, glove,
                            test_sampler == "projected"
                                ? calib_sim::FeasibleSampler::Mode::kProjected
                                : calib_sim::FeasibleSampler::Mode::kUniform);
    poser_storage.emplace(*constraints, glove);
    projector_storage.emplace(*constraints);
  } catch (const std::exception& e) {
    std::cerr << "hapticd-calib-eval: " << e.what() << "\n";
    return 2;
  }
  // What people actually do in each pose: the default profile's targets (paper pairs and what
  // the poses imply), the vendor profile for its OK sign; everything else is left free.
  const calib_sim::PoseTruth truth({&dflt, &vendor});
  calib_sim::FeasibleSampler& sampler = *sampler_storage;
  calib_sim::OppositionPoser& poser = *poser_storage;
  const hand::Projector& projector = *projector_storage;
  int opposition_unreached = 0;  // opposition poses the poser found no touching solution for

  const std::vector<MethodSpec> methods = {
      {"factory", nullptr, calib::Method::kTwoPoint},
      {"vendor-two-pose", &vendor, calib::Method::kTwoPoint},
      {"paper-seven-pose", &paper, calib::Method::kTwoPoint},
      {"seven-pose-default", &dflt, calib::Method::kTwoPoint},
      {"least-squares", &dflt, calib::Method::kLeastSquares},
      {"weighted", &dflt, calib::Method::kWeighted},
      {"opposition", &dflt, calib::Method::kWeighted, true},
  };
  std::vector<Errors> errors(methods.size());
  const calib::CaptureSettings capture = glove.capture.scaled(8);

  calib_sim::SimOptions opt;
  opt.sensor_count = sensors;
  opt.noise_counts = noise;
  opt.execution_error_deg = execution_error_deg;
  opt.coupling = coupling;

  for (int h = 0; h < hands; ++h) {
    const std::uint64_t hand_seed = seed * 1000003ULL + static_cast<std::uint64_t>(h);
    calib_sim::SimHand person(hand_seed, glove, truth, opt);
    // The person's hand (streams of their own, so the joint-angle figures do not depend on them):
    // length 0.165-0.205 m, breadth 0.447 of it +/- 5 %, the model's proportions.
    std::mt19937_64 geo_rng(hand_seed ^ 0x6a09e667f3bcc908ULL);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const double length_m = 0.165 + 0.04 * u01(geo_rng);
    const hand::HandGeometry geometry = hand::HandGeometry::from_hand_size(
        length_m, length_m * 0.447 * (0.95 + 0.1 * u01(geo_rng)));
    std::mt19937_64 opp_rng(hand_seed ^ 0xbb67ae8584caa73bULL);
    std::vector<calib::PoseRaw> weighted_caps;  // the seven poses as `weighted` ended with them
    int weighted_repeats = 0;
    std::vector<calib::Calibration> cals;
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const MethodSpec& spec = methods[m];
      if (spec.profile == nullptr) {
        cals.push_back(glove.factory(sensors, 8));
        continue;
      }
      std::uint64_t t_ns = 0;
      if (spec.opposition) {
        // After the seven poses (those of `weighted`), the opposition step: thumb tip on the
        // index, middle and ring fingertips in turn, a feasible touching pose of this hand,
        // captured like a pose. Not the little finger: the hand model mostly cannot reach it
        // (docs/CALIBRATION.md), so a real user's contact there would be one the model cannot
        // meet, and the tool does not ask for it either.
        std::vector<calib::OppositionRaw> contacts;
        hand::SensorAngles from = person.executed("g1");
        for (std::size_t f = 1; f <= 3; ++f) {
          hand::SensorAngles start{};
          sampler.sample(opp_rng, start);
          hand::SensorAngles to{};
          if (!poser.find(geometry, static_cast<hand::Finger>(f), opp_rng, start, to)) {
            ++opposition_unreached;
            continue;
          }
          std::optional<hand::SensorAngles> est;
          for (int attempt = 0; attempt < 3 && !est; ++attempt) {
            est = calib_sim::simulate_capture(person, from, to, capture, t_ns, 0.6, 10'000'000,
                                              &opp_rng);
            if (!est) ++errors[m].capture_failures;
          }
          from = to;
          if (est) contacts.push_back(calib::OppositionRaw{static_cast<hand::Finger>(f), *est});
        }
        errors[m].repeated_poses += weighted_repeats;  // the same user's seven poses
        auto res = calib::solve_opposition(*spec.profile, glove, weighted_caps, contacts, geometry,
                                           sensors, 8);
        errors[m].solve_issues += static_cast<int>(res.issues.size());
        cals.push_back(std::move(res.calibration));
        continue;
      }
      std::vector<calib::PoseRaw> caps;
      const int weighted_repeats_before = errors[m].repeated_poses;
      hand::SensorAngles from = person.executed("a1");
      auto capture_pose = [&](const std::string& id, const hand::SensorAngles& to) {
        std::optional<hand::SensorAngles> est;
        for (int attempt = 0; attempt < 3 && !est; ++attempt) {
          est = calib_sim::simulate_capture(person, from, to, capture, t_ns);
          if (!est) ++errors[m].capture_failures;
        }
        from = to;
        std::erase_if(caps, [&](const calib::PoseRaw& c) { return c.pose == id; });
        if (est) caps.push_back(calib::PoseRaw{id, *est});
      };
      for (const auto& pose : spec.profile->poses)
        capture_pose(pose.id, person.executed(pose.id));
      auto res = calib::solve(*spec.profile, glove, caps, spec.method, sensors, 8);
      // Like hapticd-calibrate: a pose named by an issue is done again (at most twice).
      for (int round = 0; round < repeats && !res.ok(); ++round) {
        errors[m].repeated_poses += static_cast<int>(res.issues.size());
        std::vector<std::string> again;
        for (const auto& is : res.issues) {
          if (std::find(again.begin(), again.end(), is.repeat_pose) == again.end()) {
            again.push_back(is.repeat_pose);
          }
        }
        for (const auto& id : again)
          capture_pose(id, person.redo(id));
        res = calib::solve(*spec.profile, glove, caps, spec.method, sensors, 8);
      }
      errors[m].solve_issues += static_cast<int>(res.issues.size());
      if (spec.method == calib::Method::kWeighted) {
        weighted_caps = caps;
        weighted_repeats = errors[m].repeated_poses - weighted_repeats_before;
      }
      cals.push_back(std::move(res.calibration));
    }
    // Held-out poses: the same true angles and raw samples for every method.
    std::mt19937_64 test_rng(hand_seed ^ 0x5deece66dULL);
    hand::SensorAngles truth_angles{};
    hand::RawCounts raw{};
    hand::SensorAngles out{};
    hand::ProjectionReport rep;
    for (int k = 0; k < test_poses; ++k) {
      sampler.sample(test_rng, truth_angles);
      person.raw(truth_angles, raw);
      for (std::size_t m = 0; m < methods.size(); ++m) {
        cals[m].apply(raw, out);
        for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
          const auto s = static_cast<Sensor>(i);
          const int g = group_of(s);
          if (g < 0) continue;
          const double e = (out[i] - truth_angles[i]) / kDeg;
          errors[m].all.push_back(e);
          errors[m].groups[static_cast<std::size_t>(g)].push_back(e);
        }
        // Where the user feels it: the daemon's path, projection then forward kinematics.
        projector.project(out, out, rep);
        const auto tip = calib_sim::fingertip_error_mm(geometry, truth_angles, out);
        for (std::size_t f = 0; f < hand::kFingerCount; ++f) {
          errors[m].tip_all.push_back(tip[f]);
          errors[m].tip[f].push_back(tip[f]);
        }
      }
    }
    // Held-out opposition poses: thumb tip on each fingertip, the same for every method.
    std::mt19937_64 pinch_rng(hand_seed ^ 0x3c6ef372fe94f82bULL);
    for (std::size_t f = 1; f < hand::kFingerCount; ++f) {
      for (int k = 0; k < opposition_poses; ++k) {
        hand::SensorAngles start{};
        sampler.sample(pinch_rng, start);
        if (!poser.find(geometry, static_cast<hand::Finger>(f), pinch_rng, start, truth_angles)) {
          ++opposition_unreached;
          continue;
        }
        person.raw(truth_angles, raw, pinch_rng);
        for (std::size_t m = 0; m < methods.size(); ++m) {
          cals[m].apply(raw, out);
          projector.project(out, out, rep);
          const double gap_mm = 1000.0 * std::abs(calib::opposition_gap_m(
                                             geometry, out, static_cast<hand::Finger>(f)));
          errors[m].pinch_all.push_back(gap_mm);
          errors[m].pinch[f].push_back(gap_mm);
        }
      }
    }
  }

  if (json) {
    nlohmann::ordered_json out;
    out["config"] = {{"hands", hands},
                     {"test_poses", test_poses},
                     {"seed", seed},
                     {"execution_error_deg", execution_error_deg},
                     {"noise_counts", noise},
                     {"coupling", coupling},
                     {"sensors", sensors},
                     {"repeats", repeats},
                     {"test_sampler", test_sampler},
                     {"opposition_poses", opposition_poses},
                     {"opposition_unreached", opposition_unreached}};
    nlohmann::ordered_json by_method = nlohmann::ordered_json::object();
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const Errors& e = errors[m];
      nlohmann::ordered_json groups = nlohmann::ordered_json::object();
      for (std::size_t g = 0; g < e.groups.size(); ++g) {
        groups[kGroupNames[g]] = {{"rms_deg", rms(e.groups[g])}, {"p95_deg", p95(e.groups[g])}};
      }
      by_method[methods[m].name] = {{"rms_deg", rms(e.all)},
                                    {"p95_deg", p95(e.all)},
                                    {"solve_issues", e.solve_issues},
                                    {"repeated_poses", e.repeated_poses},
                                    {"capture_failures", e.capture_failures},
                                    {"groups", std::move(groups)}};
      nlohmann::ordered_json tips = nlohmann::ordered_json::object();
      nlohmann::ordered_json pinches = nlohmann::ordered_json::object();
      for (std::size_t f = 0; f < hand::kFingerCount; ++f) {
        tips[kFingerNames[f]] = {{"rms_mm", rms(e.tip[f])}, {"p95_mm", p95(e.tip[f])}};
        if (f > 0) {
          pinches[kFingerNames[f]] = {{"rms_mm", rms(e.pinch[f])},
                                      {"p95_mm", p95(e.pinch[f])},
                                      {"poses", e.pinch[f].size()}};
        }
      }
      by_method[methods[m].name]["fingertip"] = {
          {"rms_mm", rms(e.tip_all)}, {"p95_mm", p95(e.tip_all)}, {"fingers", std::move(tips)}};
      by_method[methods[m].name]["pinch"] = {{"rms_mm", rms(e.pinch_all)},
                                             {"p95_mm", p95(e.pinch_all)},
                                             {"poses", e.pinch_all.size()},
                                             {"fingers", std::move(pinches)}};
    }
    out["methods"] = std::move(by_method);
    std::printf("%s\n", out.dump(1).c_str());
    return 0;
  }
  std::printf(
      "hapticd-calib-eval: %d hands x %d held-out poses, seed %llu, %d sensors, "
      "execution error %g deg, noise +/-%d, coupling %g, repeats %d\n"
      "held-out poses: %s over %s (%llu draws for %llu poses)\n",
      hands, test_poses, static_cast<unsigned long long>(seed), sensors, execution_error_deg, noise,
      coupling, repeats, test_sampler.c_str(), constraints->origin().c_str(),
      static_cast<unsigned long long>(sampler.draws()),
      static_cast<unsigned long long>(sampler.samples()));
  std::printf("joint-angle error in degrees: RMS and 95th percentile of |error|\n\n");
  std::printf("%-20s %7s %7s | %15s %15s %15s %15s | %8s %8s\n", "method", "rms", "p95",
              "flexion rms/p95", "spread rms/p95", "thumb rms/p95", "palm rms/p95", "repeated",
              "unsolved");
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const Errors& e = errors[m];
    std::printf("%-20s %7.2f %7.2f |", methods[m].name.c_str(), rms(e.all), p95(e.all));
    for (const auto& g : e.groups)
      std::printf(" %7.2f/%-7.2f", rms(g), p95(g));
    std::printf(" | %8d %8d\n", e.repeated_poses, e.solve_issues);
  }
  const auto& pinch0 = errors.front().pinch;
  std::printf(
      "\nfingertip position error in mm (projected, forward kinematics, wrist frame): RMS and "
      "95th percentile;\npinch gap in mm: |surface gap of the thumb's and the finger's tips| in "
      "held-out opposition poses\n(thumb tip on each fingertip; poses: index %zu, middle %zu, "
      "ring %zu, little %zu; %d out of the hand model's reach)\n\n",
      pinch0[1].size(), pinch0[2].size(), pinch0[3].size(), pinch0[4].size(), opposition_unreached);
  std::printf("%-20s %7s %7s | %6s %6s %6s %6s %6s | %7s %7s | %6s %6s %6s %6s\n", "method",
              "tip rms", "tip p95", "thumb", "index", "middle", "ring", "little", "pinch", "pinch",
              "index", "middle", "ring", "little");
  std::printf("%-20s %7s %7s | %34s | %7s %7s | %27s\n", "", "", "", "rms per finger", "rms", "p95",
              "pinch p95 per finger");
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const Errors& e = errors[m];
    std::printf("%-20s %7.2f %7.2f |", methods[m].name.c_str(), rms(e.tip_all), p95(e.tip_all));
    for (const auto& t : e.tip)
      std::printf(" %6.2f", rms(t));
    std::printf(" | %7.2f %7.2f |", rms(e.pinch_all), p95(e.pinch_all));
    for (std::size_t f = 1; f < hand::kFingerCount; ++f)
      std::printf(" %6.2f", p95(e.pinch[f]));
    std::printf("\n");
  }
  return 0;
}
