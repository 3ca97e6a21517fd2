#include "hapticd/calibration/opposition.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "hapticd/hand_model/joints.hpp"

namespace hapticd::calib {
namespace {

using hand::Finger;
using hand::Sensor;

constexpr std::size_t idx(Sensor s) {
  return static_cast<std::size_t>(s);
}

constexpr std::array<Sensor, 4> kThumbSensors = {Sensor::kThumbRotation, Sensor::kThumbMp,
                                                 Sensor::kThumbIp, Sensor::kThumbIndexAbduction};
// MP, PIP, DIP of index, middle, ring, little.
constexpr std::array<std::array<Sensor, 3>, 4> kFlexion = {{
    {Sensor::kIndexMp, Sensor::kIndexPip, Sensor::kIndexDip},
    {Sensor::kMiddleMp, Sensor::kMiddlePip, Sensor::kMiddleDip},
    {Sensor::kRingMp, Sensor::kRingPip, Sensor::kRingDip},
    {Sensor::kLittleMp, Sensor::kLittlePip, Sensor::kLittleDip},
}};

// One refined sensor: angle = a * raw + c.
struct Param {
  std::size_t sensor;
  double a;
  double c;
};

struct Problem {
  const hand::HandGeometry* geometry;
  const hand::SensorLayout* layout;
  int sensor_count;
  double dip_per_pip;
  std::vector<Param> params;                     // current values
  std::vector<hand::SensorAngles> contact_base;  // angles of every contact under the weighted fit
  std::vector<hand::SensorAngles> contact_raw;
  std::vector<Finger> contact_finger;
  // Prior rows: (a_j raw + c_j - angle) / sd for sensor param j, and the gain priors.
  struct Target {
    std::size_t param;
    double raw;
    double angle;
    double sd;
  };
  std::vector<Target> targets;
  std::vector<double> g0;     // factory gain per param
  std::vector<double> g0_sd;  // prior sd per param
  double contact_sd;
};

double contact_gap(const Problem& pb, const std::vector<Param>& x, std::size_t c) {
  hand::SensorAngles a = pb.contact_base[c];
  for (const Param& p : x)
    a[p.sensor] = p.a * pb.contact_raw[c][p.sensor] + p.c;
  if (pb.sensor_count == 18) hand::derive_missing_dips(18, a, pb.dip_per_pip);
  return opposition_gap_m(*pb.geometry, a, pb.contact_finger[c]);
}

// Residuals in a fixed order: targets, gain priors, contacts.
void residuals(const Problem& pb, const std::vector<Param>& x, Eigen::VectorXd& r) {
  const auto n_t = pb.targets.size();
  const auto n_p = x.size();
  r.resize(static_cast<Eigen::Index>(n_t + n_p + pb.contact_raw.size()));
  Eigen::Index k = 0;
  for (const auto& t : pb.targets)
    r[k++] = (x[t.param].a * t.raw + x[t.param].c - t.angle) / t.sd;
  for (std::size_t j = 0; j < n_p; ++j)
    r[k++] = (x[j].a - pb.g0[j]) / pb.g0_sd[j];
  for (std::size_t c = 0; c < pb.contact_raw.size(); ++c)
    r[k++] = contact_gap(pb, x, c) / pb.contact_sd;
}

void jacobian(const Problem& pb, const std::vector<Param>& x, const Eigen::VectorXd& r0,
              Eigen::MatrixXd& jac) {
  const auto n_t = pb.targets.size();
  const auto n_p = x.size();
  const auto rows = static_cast<Eigen::Index>(n_t + n_p + pb.contact_raw.size());
  jac.setZero(rows, static_cast<Eigen::Index>(2 * n_p));
  Eigen::Index k = 0;
  for (const auto& t : pb.targets) {
    jac(k, static_cast<Eigen::Index>(2 * t.param)) = t.raw / t.sd;
    jac(k, static_cast<Eigen::Index>(2 * t.param + 1)) = 1.0 / t.sd;
    ++k;
  }
  for (std::size_t j = 0; j < n_p; ++j) {
    jac(k, static_cast<Eigen::Index>(2 * j)) = 1.0 / pb.g0_sd[j];
    ++k;
  }
  // Contacts: forward differences (the kinematics is smooth; steps of about 1e-5 rad).
  std::vector<Param> xp = x;
  for (std::size_t j = 0; j < n_p; ++j) {
    for (int which = 0; which < 2; ++which) {
      const double h =
          which == 0 ? 1e-5 / std::max(1.0, std::abs(pb.contact_raw[0][x[j].sensor])) : 1e-5;
      double& v = which == 0 ? xp[j].a : xp[j].c;
      const double saved = v;
      v += h;
      for (std::size_t c = 0; c < pb.contact_raw.size(); ++c) {
        const auto row = static_cast<Eigen::Index>(n_t + n_p + c);
        jac(row, static_cast<Eigen::Index>(2 * j + static_cast<std::size_t>(which))) =
            (contact_gap(pb, xp, c) / pb.contact_sd - r0[row]) / h;
      }
      v = saved;
    }
  }
}

// Levenberg-Marquardt on the MAP cost of `pb`, from its parameters: at most `max_iterations`
// steps, each taken only when it lowers the cost.
std::vector<Param> levenberg_marquardt(const Problem& pb, int max_iterations) {
  std::vector<Param> x = pb.params;
  Eigen::VectorXd r;
  Eigen::MatrixXd jac;
  residuals(pb, x, r);
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  for (int it = 0; it < max_iterations; ++it) {
    jacobian(pb, x, r, jac);
    const Eigen::MatrixXd h = jac.transpose() * jac;
    const Eigen::VectorXd g = jac.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::MatrixXd hl = h;
      for (Eigen::Index d = 0; d < hl.rows(); ++d)
        hl(d, d) += lambda * std::max(h(d, d), 1e-12);
      const Eigen::VectorXd dx = hl.ldlt().solve(-g);
      if (!dx.allFinite()) break;
      std::vector<Param> xn = x;
      for (std::size_t j = 0; j < xn.size(); ++j) {
        xn[j].a += dx[static_cast<Eigen::Index>(2 * j)];
        xn[j].c += dx[static_cast<Eigen::Index>(2 * j + 1)];
      }
      Eigen::VectorXd rn;
      residuals(pb, xn, rn);
      const double cn = rn.squaredNorm();
      if (std::isfinite(cn) && cn < cost) {
        const bool converged = cost - cn < 1e-10 * cost;
        x = std::move(xn);
        r = std::move(rn);
        cost = cn;
        lambda = std::max(lambda / 3.0, 1e-9);
        improved = true;
        if (converged) it = max_iterations;
      } else {
        lambda *= 4.0;
      }
    }
    if (!improved) break;
  }
  return x;
}

}  // namespace

double opposition_gap_m(const hand::HandGeometry& geometry, const hand::SensorAngles& angles,
                        hand::Finger finger) noexcept {
  if (finger == Finger::kThumb) return std::numeric_limits<double>::quiet_NaN();
  hand::JointAngles q{};
  hand::joints_from_sensor_angles(angles, q);
  hand::HandPose pose;
  hand::forward_kinematics(geometry, q, Eigen::Isometry3d::Identity(), pose);
  const auto f = static_cast<std::size_t>(finger);
  return (pose.fingertips_wrist_m[0] - pose.fingertips_wrist_m[f]).norm() -
         geometry.radius_m[0][2] - geometry.radius_m[f][2];
}

SolveResult solve_opposition(const PoseProfile& profile, const GloveProfile& glove,
                             const std::vector<PoseRaw>& captures,
                             const std::vector<OppositionRaw>& contacts,
                             const hand::HandGeometry& geometry, int sensor_count, int bits,
                             const OppositionSettings& settings) {
  for (const auto& c : contacts) {
    if (c.finger == Finger::kThumb || static_cast<std::size_t>(c.finger) >= hand::kFingerCount) {
      throw std::invalid_argument("opposition contact: the thumb cannot touch itself");
    }
  }
  if (!(settings.contact_sd_m > 0.0) || settings.max_iterations < 0) {
    throw std::invalid_argument("opposition settings: contact_sd_m must be > 0");
  }
  SolveResult res = solve(profile, glove, captures, Method::kWeighted, sensor_count, bits);
  res.calibration.meta.method = "opposition";
  if (!res.ok() || contacts.empty()) return res;
  Calibration& cal = res.calibration;
  const Calibration factory = glove.factory(sensor_count, bits);

  Problem pb;
  pb.geometry = &geometry;
  pb.layout = hand::layout_for(sensor_count);
  pb.sensor_count = sensor_count;
  pb.dip_per_pip = cal.dip_per_pip;
  pb.contact_sd = settings.contact_sd_m;

  // The sensors refined: the thumb's, and the flexions of every finger touched.
  std::array<bool, hand::kMaxSensors> refine{};
  for (Sensor s : kThumbSensors)
    refine[idx(s)] = true;
  for (const auto& c : contacts) {
    for (Sensor s : kFlexion[static_cast<std::size_t>(c.finger) - 1])
      refine[idx(s)] = pb.layout->has(s);
  }
  for (std::size_t i = 0; i < hand::kMaxSensors; ++i) {
    if (!refine[i] || cal.source[i] != SensorSource::kFitted) continue;
    pb.params.push_back(
        Param{i, cal.gain_rad_per_count[i], -cal.gain_rad_per_count[i] * cal.offset_counts[i]});
    pb.g0.push_back(factory.gain_rad_per_count[i]);
    pb.g0_sd.push_back(glove.gain_prior_sd_ratio * std::abs(factory.gain_rad_per_count[i]));
  }
  if (pb.params.empty()) return res;
  // The prior: every target of the profile on the refined sensors, as the weighted fit uses them.
  for (std::size_t j = 0; j < pb.params.size(); ++j) {
    const auto s = static_cast<Sensor>(pb.params[j].sensor);
    for (const auto& pose : profile.poses) {
      const PoseTarget* t = pose.target(s);
      if (t == nullptr) continue;
      for (const auto& c : captures) {
        if (c.pose == pose.id) {
          pb.targets.push_back({j, c.raw[pb.params[j].sensor], t->angle_rad, t->sd_rad});
        }
      }
    }
  }
  for (const auto& c : contacts) {
    hand::SensorAngles a{};
    for (std::size_t i = 0; i < hand::kMaxSensors; ++i)
      a[i] = cal.gain_rad_per_count[i] * (c.raw[i] - cal.offset_counts[i]);
    if (sensor_count == 18) hand::derive_missing_dips(18, a, cal.dip_per_pip);
    pb.contact_base.push_back(a);
    pb.contact_raw.push_back(c.raw);
    pb.contact_finger.push_back(c.finger);
  }

  const std::vector<Param> x = levenberg_marquardt(pb, settings.max_iterations);

  for (std::size_t j = 0; j < x.size(); ++j) {
    const std::size_t i = x[j].sensor;
    const double ratio = x[j].a / factory.gain_rad_per_count[i];
    if (!(ratio >= glove.gain_ratio_min && ratio <= glove.gain_ratio_max)) continue;
    cal.gain_rad_per_count[i] = x[j].a;
    cal.offset_counts[i] = -x[j].c / x[j].a;
    double ss = 0.0;
    int n = 0;
    for (const auto& t : pb.targets) {
      if (t.param != j) continue;
      const double e = x[j].a * t.raw + x[j].c - t.angle;
      ss += e * e;
      ++n;
    }
    if (n > 0) cal.residual_rad[i] = std::sqrt(ss / n);
  }
  return res;
}

}  // namespace hapticd::calib
