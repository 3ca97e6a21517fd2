#include "hapticd/calibration/solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "hapticd/common/names.hpp"

namespace hapticd::calib {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct Obs {
  double raw;
  double angle_rad;
  double sd_rad;
  bool primary;
  std::size_t pose_index;  // profile order
  const std::string* pose;
};

struct Line {
  double gain;
  double intercept;  // angle = gain * raw + intercept
};

// Weighted least squares for angle = g * raw + c, optional prior g ~ N(g0, sg^2).
// Returns false when the system is singular.
bool fit(const std::vector<Obs>& obs, bool weighted, double g0, double prior_sd, Line& out) {
  // Centre raw values for conditioning.
  double sw = 0.0;
  double sr = 0.0;
  for (const auto& o : obs) {
    const double w = weighted ? 1.0 / (o.sd_rad * o.sd_rad) : 1.0;
    sw += w;
    sr += w * o.raw;
  }
  if (sw <= 0.0) return false;
  const double rc = sr / sw;
  double s00 = 0.0;  // sum w x^2
  double s01 = 0.0;  // sum w x
  double s11 = 0.0;  // sum w
  double b0 = 0.0;
  double b1 = 0.0;
  for (const auto& o : obs) {
    const double w = weighted ? 1.0 / (o.sd_rad * o.sd_rad) : 1.0;
    const double x = o.raw - rc;
    s00 += w * x * x;
    s01 += w * x;
    s11 += w;
    b0 += w * x * o.angle_rad;
    b1 += w * o.angle_rad;
  }
  if (prior_sd > 0.0) {
    const double wp = 1.0 / (prior_sd * prior_sd);
    s00 += wp;
    b0 += wp * g0;
  }
  const double det = s00 * s11 - s01 * s01;
  if (!(std::abs(det) > 1e-300) || !std::isfinite(det)) return false;
  const double g = (b0 * s11 - s01 * b1) / det;
  const double cc = (s00 * b1 - s01 * b0) / det;  // intercept at raw = rc
  out.gain = g;
  out.intercept = cc - g * rc;
  return std::isfinite(out.gain) && std::isfinite(out.intercept);
}

std::string fmt(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

}  // namespace

constexpr std::array<common::Named<Method>, 3> kMethodNames{{
    {Method::kTwoPoint, "two-point"},
    {Method::kLeastSquares, "least-squares"},
    {Method::kWeighted, "weighted"},
}};
static_assert(common::names_each(kMethodNames, Method::kWeighted));

const char* method_name(Method m) noexcept {
  // The names are literals, so data() is NUL-terminated.
  return common::name_of(kMethodNames, m).data();
}

std::optional<Method> method_from_name(std::string_view name) noexcept {
  return common::from_name(kMethodNames, name);
}

namespace {

// The capture of each pose of the profile, in profile order (nullptr where none), and a
// kMissingPose issue for each pose that has none.
std::vector<const PoseRaw*> captures_in_profile_order(const PoseProfile& profile,
                                                      const std::vector<PoseRaw>& captures,
                                                      std::vector<SolveIssue>& issues) {
  std::vector<const PoseRaw*> raw_of(profile.poses.size(), nullptr);
  for (std::size_t p = 0; p < profile.poses.size(); ++p) {
    for (const auto& c : captures) {
      if (c.pose == profile.poses[p].id) raw_of[p] = &c;
    }
    if (raw_of[p] == nullptr) {
      SolveIssue is;
      is.kind = SolveIssue::Kind::kMissingPose;
      is.pose_a = profile.poses[p].id;
      is.repeat_pose = profile.poses[p].id;
      is.message = "pose " + profile.poses[p].id + " (" + profile.poses[p].name +
                   ") was not captured: do " + profile.poses[p].id;
      issues.push_back(is);
    }
  }
  return raw_of;
}

// The primary observations with the lowest and the highest target (nullptr when none).
struct Extremes {
  const Obs* lo = nullptr;
  const Obs* hi = nullptr;
};

Extremes primary_extremes(const std::vector<Obs>& obs) {
  Extremes e;
  for (const auto& o : obs) {
    if (!o.primary) continue;
    if (e.lo == nullptr || o.angle_rad < e.lo->angle_rad) e.lo = &o;
    if (e.hi == nullptr || o.angle_rad > e.hi->angle_rad) e.hi = &o;
  }
  return e;
}

// The least-squares fit `method` asks for: weighted with the gain prior, or unweighted.
bool fit_for(const std::vector<Obs>& obs, Method method, const GloveProfile& glove, double g0,
             Line& out) {
  return method == Method::kWeighted
             ? fit(obs, true, g0, glove.gain_prior_sd_ratio * std::abs(g0), out)
             : fit(obs, false, g0, 0.0, out);
}

// The line through `obs` by `method`: with one target angle only the factory gain `g0` and the
// mean offset, two points exactly for kTwoPoint, else least squares. False when no fit.
bool fit_line(const std::vector<Obs>& obs, Method method, const GloveProfile& glove, double g0,
              Line& line) {
  if (method == Method::kWeighted) return fit_for(obs, method, glove, g0, line);
  bool distinct = false;
  for (const auto& o : obs)
    distinct = distinct || o.angle_rad != obs.front().angle_rad;
  if (!distinct) {
    // One target angle only: keep the factory gain, take the offset (mean of raw - A/g).
    double sum = 0.0;
    for (const auto& o : obs)
      sum += o.raw - o.angle_rad / g0;
    line.gain = g0;
    line.intercept = -g0 * sum / static_cast<double>(obs.size());
    return true;
  }
  if (method == Method::kTwoPoint && obs.size() == 2) {
    const Obs& a = obs[0];
    const Obs& b = obs[1];
    line.gain = (b.angle_rad - a.angle_rad) / (b.raw - a.raw);
    const double offset = a.raw - a.angle_rad / line.gain;
    line.intercept = -line.gain * offset;
    return true;
  }
  return fit_for(obs, method, glove, g0, line);
}

bool plausible_gain(const GloveProfile& glove, double gain, double g0) {
  const double ratio = gain / g0;
  return ratio >= glove.gain_ratio_min && ratio <= glove.gain_ratio_max;
}

// The pose that is an outlier: the one whose removal leaves a plausible line that fits the
// others best (ties: the one farthest from that line); nullptr when no removal does. Its
// residual (radians) into `residual_rad`.
const Obs* find_outlier(const std::vector<Obs>& obs, Method method, const GloveProfile& glove,
                        double g0, double& residual_rad) {
  const Obs* culprit = nullptr;
  double best_cost = 0.0;
  double culprit_z = -1.0;
  std::vector<Obs> rest;
  for (std::size_t out_i = 0; out_i < obs.size(); ++out_i) {
    rest.clear();
    for (std::size_t j = 0; j < obs.size(); ++j) {
      if (j != out_i) rest.push_back(obs[j]);
    }
    Line l{g0, 0.0};
    if (!fit_for(rest, method, glove, g0, l) || !plausible_gain(glove, l.gain, g0)) continue;
    double cost = 0.0;
    for (const auto& o : rest) {
      const double z = (l.gain * o.raw + l.intercept - o.angle_rad) / o.sd_rad;
      cost += z * z;
    }
    const Obs& o = obs[out_i];
    const double r = l.gain * o.raw + l.intercept - o.angle_rad;
    const double z = std::abs(r) / o.sd_rad;
    const bool better = culprit == nullptr || cost < best_cost - 1e-9 ||
                        (std::abs(cost - best_cost) <= 1e-9 && z > culprit_z);
    if (better) {
      best_cost = cost;
      culprit_z = z;
      residual_rad = r;
      culprit = &o;
    }
  }
  return culprit;
}

}  // namespace

SolveResult solve(const PoseProfile& profile, const GloveProfile& glove,
                  const std::vector<PoseRaw>& captures, Method method, int sensor_count, int bits) {
  SolveResult res;
  res.calibration = glove.factory(sensor_count, bits);
  Calibration& cal = res.calibration;
  cal.meta.profile = profile.name;
  cal.meta.method = method_name(method);
  const hand::SensorLayout* layout = hand::layout_for(sensor_count);
  const double k = GloveProfile::counts_scale(bits);
  const std::vector<const PoseRaw*> raw_of =
      captures_in_profile_order(profile, captures, res.issues);

  std::vector<Obs> obs;
  for (std::size_t si = 0; si < hand::kMaxSensors; ++si) {
    const auto s = static_cast<hand::Sensor>(si);
    if (!layout->has(s)) continue;
    obs.clear();
    for (std::size_t p = 0; p < profile.poses.size(); ++p) {
      const PoseTarget* t = profile.poses[p].target(s);
      if (t == nullptr || raw_of[p] == nullptr) continue;
      if (method == Method::kTwoPoint && !t->primary) continue;
      obs.push_back(
          Obs{raw_of[p]->raw[si], t->angle_rad, t->sd_rad, t->primary, p, &profile.poses[p].id});
    }
    if (obs.empty()) continue;
    const SensorProfile& sp = glove.sensors[si];
    const double g0 = cal.gain_rad_per_count[si];

    // Span check over the primary poses with the lowest and highest target.
    const auto [lo, hi] = primary_extremes(obs);
    const bool has_pair = lo != nullptr && hi != nullptr && hi->angle_rad > lo->angle_rad;
    if (has_pair && std::abs(hi->raw - lo->raw) < glove.min_span_counts * k) {
      SolveIssue is;
      is.kind = SolveIssue::Kind::kDidNotMove;
      is.sensor = s;
      const bool lo_first = lo->pose_index < hi->pose_index;
      is.pose_a = lo_first ? *lo->pose : *hi->pose;
      is.pose_b = lo_first ? *hi->pose : *lo->pose;
      is.repeat_pose = std::abs(hi->angle_rad) >= std::abs(lo->angle_rad) ? *hi->pose : *lo->pose;
      is.message = sp.say + " did not move between " + is.pose_a + " and " + is.pose_b +
                   ": repeat " + is.repeat_pose;
      res.issues.push_back(is);
      continue;
    }

    Line line{g0, 0.0};
    if (!fit_line(obs, method, glove, g0, line)) continue;
    if (!plausible_gain(glove, line.gain, g0)) {
      const double ratio = line.gain / g0;
      SolveIssue is;
      is.kind = SolveIssue::Kind::kImplausibleGain;
      is.sensor = s;
      is.pose_a = lo != nullptr ? *lo->pose : *obs.front().pose;
      is.pose_b = hi != nullptr ? *hi->pose : *obs.back().pose;
      is.repeat_pose = is.pose_b;
      is.message = sp.say + " gave an implausible reading (" + fmt(line.gain / kDeg, 3) +
                   " degrees per count, " + (ratio < 0 ? "wrong direction" : "factory ") +
                   (ratio < 0 ? "" : fmt(g0 / kDeg, 3)) + "): repeat " + is.pose_a + " and " +
                   is.pose_b;
      res.issues.push_back(is);
      continue;
    }
    double ss = 0.0;
    double worst_z = 0.0;
    for (const auto& o : obs) {
      const double r = line.gain * o.raw + line.intercept - o.angle_rad;
      ss += r * r;
      worst_z = std::max(worst_z, std::abs(r) / o.sd_rad);
    }
    double culprit_r = 0.0;
    const Obs* culprit = obs.size() > 2 && worst_z > glove.outlier_sd
                             ? find_outlier(obs, method, glove, g0, culprit_r)
                             : nullptr;
    if (culprit != nullptr) {
      SolveIssue is;
      is.kind = SolveIssue::Kind::kOutlier;
      is.sensor = s;
      is.pose_a = *culprit->pose;
      is.pose_b = *culprit->pose;
      is.repeat_pose = *culprit->pose;
      is.message = sp.say + " was " + fmt(std::abs(culprit_r) / kDeg, 0) +
                   " degrees from where pose " + *culprit->pose + " puts it: repeat " +
                   *culprit->pose;
      res.issues.push_back(is);
      continue;
    }
    cal.gain_rad_per_count[si] = line.gain;
    cal.offset_counts[si] = -line.intercept / line.gain;
    cal.residual_rad[si] = std::sqrt(ss / static_cast<double>(obs.size()));
    cal.source[si] = SensorSource::kFitted;
  }
  return res;
}

}  // namespace hapticd::calib
