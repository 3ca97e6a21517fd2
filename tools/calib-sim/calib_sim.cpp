#include "calib_sim.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "hapticd/calibration/opposition.hpp"
#include "hapticd/hand_model/joints.hpp"

namespace hapticd::calib_sim {
namespace {

using hand::Sensor;
constexpr double kDeg = std::numbers::pi / 180.0;

constexpr std::size_t idx(Sensor s) {
  return static_cast<std::size_t>(s);
}

constexpr std::array<Sensor, 4> kMp = {Sensor::kIndexMp, Sensor::kMiddleMp, Sensor::kRingMp,
                                       Sensor::kLittleMp};
constexpr std::array<Sensor, 4> kPip = {Sensor::kIndexPip, Sensor::kMiddlePip, Sensor::kRingPip,
                                        Sensor::kLittlePip};
constexpr std::array<Sensor, 4> kDip = {Sensor::kIndexDip, Sensor::kMiddleDip, Sensor::kRingDip,
                                        Sensor::kLittleDip};
// Spreads and, per constraint 10, the finger of the pair farther from the middle finger.
constexpr std::array<Sensor, 3> kSpread = {
    Sensor::kMiddleIndexAbduction, Sensor::kRingMiddleAbduction, Sensor::kLittleRingAbduction};
constexpr std::array<Sensor, 3> kSpreadOuterMp = {Sensor::kIndexMp, Sensor::kRingMp,
                                                  Sensor::kLittleMp};

// Constraints 11-14 as lo <= MP_k <= hi given the others (degrees).
void mp_bounds(const std::array<double, 4>& mp, std::size_t k, double& lo, double& hi) {
  const double m2 = mp[0], m3 = mp[1], m4 = mp[2], m5 = mp[3];
  switch (k) {
    case 0:
      lo = std::max(m3 - 54.0, 0.0);
      hi = std::min(m3 + 25.0, 90.0);
      break;
    case 1:
      lo = std::max({m2 - 25.0, m4 - 45.0, 0.0});
      hi = std::min({m2 + 54.0, m4 + 20.0, 90.0});
      break;
    case 2:
      lo = std::max({m3 - 20.0, m5 - 44.0, 0.0});
      hi = std::min({m3 + 45.0, m5 + 48.0, 90.0});
      break;
    default:
      lo = std::max(m4 - 48.0, 0.0);
      hi = std::min(m4 + 44.0, 90.0);
      break;
  }
}

std::array<double, 4> mps_deg(const hand::SensorAngles& a) {
  std::array<double, 4> mp{};
  for (std::size_t k = 0; k < 4; ++k)
    mp[k] = a[idx(kMp[k])] / kDeg;
  return mp;
}

}  // namespace

PoseTruth::PoseTruth(const std::vector<const calib::PoseProfile*>& profiles) {
  for (const auto* p : profiles) {
    for (const auto& pose : p->poses) {
      if (poses_.count(pose.id) != 0) continue;
      auto& row = poses_[pose.id];
      for (const auto& t : pose.targets)
        row[idx(t.sensor)] = t.angle_rad;
    }
  }
}

std::optional<double> PoseTruth::nominal(const std::string& pose, hand::Sensor s) const {
  const auto it = poses_.find(pose);
  if (it == poses_.end()) return std::nullopt;
  return it->second[idx(s)];
}

FeasibleSampler::FeasibleSampler(const hand::ConstraintSet& set, const calib::GloveProfile& glove,
                                 Mode mode)
    : projector_(set), mode_(mode), dip_per_pip_(set.dip_per_pip()) {
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    const auto [lo, hi] = set.sensor_bounds_rad(static_cast<Sensor>(i));
    lo_[i] = std::isfinite(lo) ? lo : glove.sensors[i].range_lo_rad;
    hi_[i] = std::isfinite(hi) ? hi : glove.sensors[i].range_hi_rad;
  }
}

void FeasibleSampler::sample(std::mt19937_64& rng, hand::SensorAngles& out) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> dip_noise(0.0, 10.0 * kDeg);
  ++samples_;
  for (int tries = 0; tries < 10000; ++tries) {
    ++draws_;
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
      out[i] = lo_[i] + (hi_[i] - lo_[i]) * u01(rng);
    for (std::size_t f = 0; f < 4; ++f) {
      const std::size_t d = idx(kDip[f]);
      out[d] = std::clamp(dip_per_pip_ * out[idx(kPip[f])] + dip_noise(rng), lo_[d], hi_[d]);
    }
    if (mode_ == Mode::kProjected) break;
    if (projector_.max_violation_rad(out) <= hand::Projector::kFeasTolRad) return;
  }
  if (mode_ == Mode::kUniform) ++fallbacks_;
  hand::ProjectionReport rep;
  projector_.project(out, out, rep);
}

std::array<double, hand::kFingerCount> fingertip_error_mm(const hand::HandGeometry& geometry,
                                                          const hand::SensorAngles& truth,
                                                          const hand::SensorAngles& estimate) {
  hand::JointAngles q{};
  hand::HandPose a;
  hand::HandPose b;
  hand::joints_from_sensor_angles(truth, q);
  hand::forward_kinematics(geometry, q, Eigen::Isometry3d::Identity(), a);
  hand::joints_from_sensor_angles(estimate, q);
  hand::forward_kinematics(geometry, q, Eigen::Isometry3d::Identity(), b);
  std::array<double, hand::kFingerCount> e{};
  for (std::size_t f = 0; f < hand::kFingerCount; ++f)
    e[f] = 1000.0 * (a.fingertips_wrist_m[f] - b.fingertips_wrist_m[f]).norm();
  return e;
}

OppositionPoser::OppositionPoser(const hand::ConstraintSet& set, const calib::GloveProfile& glove)
    : projector_(set), dip_per_pip_(glove.dip_per_pip) {
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    const auto [lo, hi] = set.sensor_bounds_rad(static_cast<Sensor>(i));
    lo_[i] = std::isfinite(lo) ? lo : glove.sensors[i].range_lo_rad;
    hi_[i] = std::isfinite(hi) ? hi : glove.sensors[i].range_hi_rad;
  }
}

bool OppositionPoser::find(const hand::HandGeometry& geometry, hand::Finger finger,
                           std::mt19937_64& rng, const hand::SensorAngles& start,
                           hand::SensorAngles& out, double tol_m, int tries) {
  const auto f = static_cast<std::size_t>(finger);
  if (f == 0 || f >= hand::kFingerCount) return false;
  const std::array<std::size_t, 8> vars = {idx(Sensor::kThumbRotation),
                                           idx(Sensor::kThumbMp),
                                           idx(Sensor::kThumbIp),
                                           idx(Sensor::kThumbIndexAbduction),
                                           idx(kMp[f - 1]),
                                           idx(kPip[f - 1]),
                                           idx(kDip[f - 1]),
                                           idx(Sensor::kPalmArch)};
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> dip_noise(0.0, 10.0 * kDeg);
  auto uni = [&](double lo_deg, double hi_deg) {
    return (lo_deg + (hi_deg - lo_deg) * u01(rng)) * kDeg;
  };
  hand::ProjectionReport rep;
  for (int attempt = 0; attempt < tries; ++attempt) {
    ++seeds_;
    out = start;
    out[vars[0]] = uni(10, 30);
    out[vars[1]] = uni(5, 40);
    out[vars[2]] = uni(0, 50);
    out[vars[3]] = uni(20, 80);
    out[vars[4]] = uni(15, 70);
    out[vars[5]] = uni(15, 80);
    out[vars[6]] = dip_per_pip_ * out[vars[5]] + dip_noise(rng);
    out[vars[7]] = uni(0, 25);
    auto clamp_project = [&] {
      for (const std::size_t v : vars)
        out[v] = std::clamp(out[v], lo_[v], hi_[v]);
      projector_.project(out, out, rep);
    };
    clamp_project();
    double prev = std::numeric_limits<double>::infinity();
    int stalled = 0;
    for (int it = 0; it < 60 && stalled < 5; ++it) {
      const double gap = calib::opposition_gap_m(geometry, out, finger);
      if (std::abs(gap) < tol_m && projector_.max_violation_rad(out) <= 1e-9) {
        ++found_;
        return true;
      }
      // Against a limit the walk stops getting closer: another seed.
      stalled = std::abs(gap) > 0.99 * prev ? stalled + 1 : 0;
      prev = std::min(prev, std::abs(gap));
      // Minimum-norm Gauss-Newton step on the scalar gap: dx = -J gap / |J|^2.
      std::array<double, vars.size()> jac{};
      double jj = 0.0;
      for (std::size_t v = 0; v < vars.size(); ++v) {
        hand::SensorAngles p = out;
        p[vars[v]] += 1e-6;
        jac[v] = (calib::opposition_gap_m(geometry, p, finger) - gap) / 1e-6;
        jj += jac[v] * jac[v];
      }
      if (!(jj > 1e-12)) break;
      for (std::size_t v = 0; v < vars.size(); ++v)
        out[vars[v]] -= jac[v] * gap / jj;
      clamp_project();
    }
  }
  return false;
}

void clamp_feasible(const calib::GloveProfile& glove, hand::SensorAngles& a) {
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    a[i] = std::clamp(a[i], glove.sensors[i].range_lo_rad, glove.sensors[i].range_hi_rad);
  }
  for (int sweep = 0; sweep < 20; ++sweep) {
    auto mp = mps_deg(a);
    bool changed = false;
    for (std::size_t k = 0; k < 4; ++k) {
      double lo = 0.0;
      double hi = 0.0;
      mp_bounds(mp, k, lo, hi);
      if (lo > hi) continue;
      const double c = std::clamp(mp[k], lo, hi);
      if (c != mp[k]) {
        // Move half way first so that neighbours share the correction.
        mp[k] = sweep < 10 ? 0.5 * (mp[k] + c) : c;
        changed = true;
      }
    }
    for (std::size_t k = 0; k < 4; ++k)
      a[idx(kMp[k])] = mp[k] * kDeg;
    if (!changed) break;
  }
  for (std::size_t k = 0; k < 3; ++k) {
    const double kk = 1.0 - a[idx(kSpreadOuterMp[k])] / (90.0 * kDeg);
    a[idx(kSpread[k])] = std::clamp(a[idx(kSpread[k])], 0.0, 15.0 * kDeg * kk);
  }
}

SimHand::SimHand(std::uint64_t seed, const calib::GloveProfile& glove, const PoseTruth& truth,
                 const SimOptions& options)
    : glove_(glove),
      truth_(truth),
      options_(options),
      model_(sim::GloveSensorModel::random_glove(seed, options.sensor_count, options.bits)),
      rng_(seed ^ 0x9e3779b97f4a7c15ULL) {
  model_.noise_counts = options.noise_counts;
}

const hand::SensorAngles& SimHand::executed(const std::string& pose) {
  const auto it = executed_.find(pose);
  if (it != executed_.end()) return it->second;
  hand::SensorAngles a{};
  std::normal_distribution<double> err(0.0, options_.execution_error_deg * kDeg);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    const auto& sp = glove_.sensors[i];
    const auto nominal = truth_.nominal(pose, static_cast<Sensor>(i));
    if (nominal) {
      a[i] = *nominal + (options_.execution_error_deg > 0.0 ? err(rng_) : 0.0);
    } else {
      a[i] = sp.range_lo_rad + (sp.range_hi_rad - sp.range_lo_rad) * u01(rng_);
    }
  }
  clamp_feasible(glove_, a);
  return executed_.emplace(pose, a).first->second;
}

const hand::SensorAngles& SimHand::redo(const std::string& pose) {
  executed_.erase(pose);
  return executed(pose);
}

void SimHand::raw(const hand::SensorAngles& true_angles, hand::RawCounts& out) {
  raw(true_angles, out, rng_);
}

void SimHand::raw(const hand::SensorAngles& true_angles, hand::RawCounts& out,
                  std::mt19937_64& noise_rng) {
  hand::SensorAngles seen = true_angles;
  if (options_.coupling != 0.0) {
    for (std::size_t k = 0; k < 3; ++k) {
      seen[idx(kSpread[k])] += options_.coupling * true_angles[idx(kSpreadOuterMp[k])];
    }
  }
  model_.sample(seen, noise_rng, out);
}

std::optional<hand::SensorAngles> simulate_capture(SimHand& hand, const hand::SensorAngles& from,
                                                   const hand::SensorAngles& to,
                                                   const calib::CaptureSettings& settings,
                                                   std::uint64_t& t_ns, double move_s,
                                                   std::uint64_t period_ns,
                                                   std::mt19937_64* noise_rng) {
  calib::PoseCapture cap(settings, hand.options().sensor_count);
  cap.start(t_ns);
  const std::uint64_t t0 = t_ns;
  hand::SensorAngles now{};
  hand::RawCounts raw{};
  for (;;) {
    t_ns += period_ns;
    const double s = static_cast<double>(t_ns - t0) / 1e9;
    const double f = move_s > 0.0 ? std::clamp(s / move_s, 0.0, 1.0) : 1.0;
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
      now[i] = from[i] + f * (to[i] - from[i]);
    if (noise_rng != nullptr) {
      hand.raw(now, raw, *noise_rng);
    } else {
      hand.raw(now, raw);
    }
    const auto st = cap.feed(t_ns, raw);
    if (st == calib::CaptureStatus::kDone) return cap.estimate();
    if (st == calib::CaptureStatus::kMoved || st == calib::CaptureStatus::kNotSettled) {
      return std::nullopt;
    }
  }
}

}  // namespace hapticd::calib_sim
