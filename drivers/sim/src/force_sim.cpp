#include "hapticd/drivers/sim/force_sim.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "hapticd/common/ini.hpp"
#include "hapticd/drivers/glove_session.hpp"

namespace hapticd::sim {

using drivers::DeviceState;
using drivers::Status;

namespace {
constexpr std::uint64_t kMaxStepNs = 1'000'000;   // integrate in steps of at most 1 ms
constexpr std::uint64_t kMaxGapNs = 100'000'000;  // a longer gap is not integrated (paused)
ClockNs default_clock(ClockNs c) {
  return c ? std::move(c) : ClockNs(&drivers::monotonic_ns);
}

enum class Io { kRead, kWrite };

/// Whether a simulated unit in `life`'s state may serve a read (any configured state) or a write
/// (active only): kOk, kFault in the error state, else kNotActive.
Status io_status(const drivers::Lifecycle& life, Io io) noexcept {
  if (life.state() == DeviceState::kError) return Status::kFault;
  const bool allowed = io == Io::kRead ? life.state() != DeviceState::kUnconfigured : life.active();
  return allowed ? Status::kOk : Status::kNotActive;
}
}  // namespace

WristPath waypoint_path(std::vector<std::pair<double, Eigen::Vector3d>> wp) {
  if (wp.empty()) throw std::invalid_argument("waypoint_path: no waypoints");
  for (std::size_t i = 1; i < wp.size(); ++i) {
    if (!(wp[i].first > wp[i - 1].first)) {
      throw std::invalid_argument("waypoint_path: times must increase");
    }
  }
  return [wp = std::move(wp)](double t) -> Eigen::Vector3d {
    const double t0 = wp.front().first;
    const double span = wp.back().first - t0;
    if (span <= 0.0 || !std::isfinite(t)) return wp.front().second;
    t = t0 + std::fmod(std::max(0.0, t - t0), span);
    for (std::size_t i = 1; i < wp.size(); ++i) {
      if (t <= wp[i].first) {
        const double a = (t - wp[i - 1].first) / (wp[i].first - wp[i - 1].first);
        return wp[i - 1].second + a * (wp[i].second - wp[i - 1].second);
      }
    }
    return wp.back().second;
  };
}

WristMotion load_wrist_motion(const std::string& path, const drivers::ForceDeviceProfile& profile) {
  const auto ini = common::IniFile::load(path);
  WristMotion motion;
  std::vector<WristWaypoint>& out = motion.waypoints;
  const common::IniEntry* prev_entry = nullptr;
  for (const auto& sec : ini.sections()) {
    const std::string& section = sec.name;
    if (section == "motion") {
      // The simulated user's grip for this motion (the profile's [sim] hand_stiffness_n_per_m
      // otherwise): a guided tour's user lets the arm lead.
      motion.hand_stiffness_n_per_m =
          ini.opt_double(section, "hand_stiffness_n_per_m", 1.0, kMaxSimHandStiffness_n_per_m);
      if (ini.find(section, "orientation_rpy_deg") == nullptr) continue;
      const auto rpy = ini.get_doubles(section, "orientation_rpy_deg", 3);
      for (double a : rpy) {
        if (std::abs(a) > 360.0) {
          ini.fail(*ini.find(section, "orientation_rpy_deg"), "angles must be in [-360, 360]");
        }
      }
      constexpr double kDeg = 3.14159265358979323846 / 180.0;
      motion.orientation = Eigen::AngleAxisd(rpy[2] * kDeg, Eigen::Vector3d::UnitZ()) *
                           Eigen::AngleAxisd(rpy[1] * kDeg, Eigen::Vector3d::UnitY()) *
                           Eigen::AngleAxisd(rpy[0] * kDeg, Eigen::Vector3d::UnitX());
      continue;
    }
    constexpr std::string_view kPrefix = "waypoint.";
    if (!section.starts_with(kPrefix) || section.size() == kPrefix.size()) {
      const common::IniEntry* first = sec.entries.empty() ? nullptr : &sec.entries.front();
      const std::string what =
          "unknown section [" + section + "] (expected [motion] or [waypoint.NAME])";
      if (first != nullptr) ini.fail(*first, what);
      throw std::runtime_error(path + ": " + what);
    }
    WristWaypoint w;
    w.name = section.substr(kPrefix.size());
    w.t_s = ini.get_double(section, "t_s", 0.0, 86400.0);
    const auto p = ini.get_doubles(section, "position_m", 3);
    w.position_m = {p[0], p[1], p[2]};
    const auto* pos_entry = ini.find(section, "position_m");
    const auto* t_entry = ini.find(section, "t_s");
    for (std::size_t i = 0; i < 3; ++i) {
      if (p[i] < profile.workspace_min_m[i] || p[i] > profile.workspace_max_m[i]) {
        ini.fail(*pos_entry, "outside the workspace of " + profile.file + " (axis " +
                                 std::string(1, static_cast<char>('x' + i)) + ")");
      }
    }
    if (out.empty()) {
      if (w.t_s != 0.0) ini.fail(*t_entry, "the first waypoint must be at t_s = 0");
    } else {
      const auto& last = out.back();
      if (!(w.t_s > last.t_s)) {
        ini.fail(*t_entry, "not after the previous waypoint '" + last.name + "'");
      }
      const double speed = (w.position_m - last.position_m).norm() / (w.t_s - last.t_s);
      if (speed > kMaxWristMotionSpeed_m_s) {
        ini.fail(*pos_entry, "reached from '" + last.name + "' at " + std::to_string(speed) +
                                 " m/s, faster than " + std::to_string(kMaxWristMotionSpeed_m_s));
      }
    }
    out.push_back(std::move(w));
    prev_entry = pos_entry;
  }
  ini.reject_unused();
  if (out.size() < 2) throw std::runtime_error(path + ": at least two [waypoint.NAME] sections");
  if ((out.back().position_m - out.front().position_m).norm() > 1e-9) {
    ini.fail(*prev_entry,
             "the last waypoint must be at the first one's position (the motion "
             "loops)");
  }
  return motion;
}

WristPath wrist_motion_path(const std::vector<WristWaypoint>& waypoints) {
  std::vector<std::pair<double, Eigen::Vector3d>> wp;
  wp.reserve(waypoints.size());
  for (const auto& w : waypoints)
    wp.emplace_back(w.t_s, w.position_m);
  return waypoint_path(std::move(wp));
}

// ---- CyberForce
// -------------------------------------------------------------------------------------

SimCyberForce::SimCyberForce(drivers::ForceDeviceProfile profile, WristPath path, ClockNs clock)
    : profile_(std::move(profile)),
      path_(std::move(path)),
      clock_(default_clock(std::move(clock))) {
  if (profile_.kind != drivers::ForceDeviceKind::kWrist) {
    throw std::invalid_argument(profile_.file + ": not a wrist device profile");
  }
  if (!path_) throw std::invalid_argument("SimCyberForce: no path");
}

Status SimCyberForce::configure() noexcept {
  const Status s = life_.to_configured();
  if (s != Status::kOk) return s;
  force_n_.setZero();
  if (configured_once_) {
    // Again after a fault: the arm is where the user's hand holds it, the script runs on.
    advance(clock_());
    return s;
  }
  configured_once_ = true;
  start_ns_ = last_ns_ = clock_();
  pos_m_ = path_(0.0);
  vel_m_s_.setZero();
  return s;
}

Status SimCyberForce::activate() noexcept {
  return life_.to_active();
}

Status SimCyberForce::deactivate() noexcept {
  force_n_.setZero();
  return life_.to_inactive();
}

Status SimCyberForce::reset() noexcept {
  force_n_.setZero();
  const std::uint64_t now = clock_();
  take_fault_request(now);
  if (life_.state() == DeviceState::kError && fault_request_.holds(now)) return Status::kFault;
  return life_.reset();
}

void SimCyberForce::inject_fault() noexcept {
  force_n_.setZero();
  life_.fail();
}

void SimCyberForce::request_fault(std::uint64_t duration_ns) noexcept {
  fault_request_.request(duration_ns);
}

void SimCyberForce::take_fault_request(std::uint64_t now_ns) noexcept {
  if (!fault_request_.take(now_ns)) return;
  advance(now_ns);  // the arm moved until now; it does not move in the state while faulted
  inject_fault();
}

void SimCyberForce::advance(std::uint64_t now_ns) noexcept {
  if (now_ns <= last_ns_) return;
  std::uint64_t gap = now_ns - last_ns_;
  if (gap > kMaxGapNs) gap = kMaxGapNs;
  const double m = profile_.sim_mass_kg;
  const double b = profile_.sim_damping_n_s_per_m;
  const double k = profile_.sim_hand_stiffness_n_per_m;
  std::uint64_t t = now_ns - gap;
  while (t < now_ns) {
    const std::uint64_t step = std::min(kMaxStepNs, now_ns - t);
    t += step;
    const double dt = static_cast<double>(step) * 1e-9;
    const Eigen::Vector3d target = path_(static_cast<double>(t - start_ns_) * 1e-9);
    const Eigen::Vector3d f = k * (target - pos_m_) - b * vel_m_s_ + force_n_;
    vel_m_s_ += dt * f / m;  // semi-implicit Euler
    pos_m_ += dt * vel_m_s_;
    for (int i = 0; i < 3; ++i) {  // hard stops at the workspace limits
      const double lo = profile_.workspace_min_m[static_cast<std::size_t>(i)];
      const double hi = profile_.workspace_max_m[static_cast<std::size_t>(i)];
      if (pos_m_[i] < lo || pos_m_[i] > hi) {
        pos_m_[i] = std::clamp(pos_m_[i], lo, hi);
        vel_m_s_[i] = 0.0;
      }
    }
  }
  last_ns_ = now_ns;
}

Status SimCyberForce::read(drivers::WristState& out) noexcept {
  const std::uint64_t now = clock_();
  take_fault_request(now);
  if (const Status s = io_status(life_, Io::kRead); s != Status::kOk) return s;
  advance(now);
  out.host_time_ns = now;
  out.position_m = pos_m_;
  out.orientation = orientation_;
  out.velocity_m_s = vel_m_s_;
  out.applied_force_n = force_n_;
  return Status::kOk;
}

Status SimCyberForce::write(const Eigen::Vector3d& force_n) noexcept {
  const std::uint64_t now = clock_();
  take_fault_request(now);
  if (const Status s = io_status(life_, Io::kWrite); s != Status::kOk) return s;
  advance(now);  // the old force acted until now
  if (!force_n.allFinite()) {
    force_n_.setZero();
    return Status::kInvalidArgument;
  }
  force_n_ = force_n;
  drivers::clamp_wrist_force(profile_, force_n_);
  return Status::kOk;
}

// ---- CyberGrasp
// ---------------------------------------------------------------------------------------

SimCyberGrasp::SimCyberGrasp(drivers::ForceDeviceProfile profile, ClockNs clock)
    : profile_(std::move(profile)), clock_(default_clock(std::move(clock))) {
  if (profile_.kind != drivers::ForceDeviceKind::kFinger) {
    throw std::invalid_argument(profile_.file + ": not a finger device profile");
  }
}

Status SimCyberGrasp::configure() noexcept {
  const Status s = life_.to_configured();
  if (s == Status::kOk) {
    last_ns_ = clock_();
    cmd_n_.fill(0.0);
    actual_n_.fill(0.0);
  }
  return s;
}
Status SimCyberGrasp::activate() noexcept {
  return life_.to_active();
}
Status SimCyberGrasp::deactivate() noexcept {
  cmd_n_.fill(0.0);
  return life_.to_inactive();
}
Status SimCyberGrasp::reset() noexcept {
  cmd_n_.fill(0.0);
  actual_n_.fill(0.0);
  const std::uint64_t now = clock_();
  take_fault_request(now);
  if (life_.state() == DeviceState::kError && fault_request_.holds(now)) return Status::kFault;
  return life_.reset();
}
void SimCyberGrasp::request_fault(std::uint64_t duration_ns) noexcept {
  fault_request_.request(duration_ns);
}
void SimCyberGrasp::take_fault_request(std::uint64_t now_ns) noexcept {
  if (!fault_request_.take(now_ns)) return;
  inject_fault();
}
void SimCyberGrasp::inject_fault() noexcept {
  cmd_n_.fill(0.0);
  actual_n_.fill(0.0);  // the unit drops tension at once on a fault
  life_.fail();
}

void SimCyberGrasp::advance(std::uint64_t now_ns) noexcept {
  if (now_ns <= last_ns_) return;
  const double dt = static_cast<double>(now_ns - last_ns_) * 1e-9;
  const double a = 1.0 - std::exp(-dt / profile_.sim_time_constant_s);  // exact, any dt
  for (std::size_t i = 0; i < 5; ++i) {
    actual_n_[i] += a * (cmd_n_[i] - actual_n_[i]);
    actual_n_[i] = std::clamp(actual_n_[i], 0.0, profile_.max_force_n);
  }
  last_ns_ = now_ns;
}

Status SimCyberGrasp::read(drivers::FingerState& out) noexcept {
  const std::uint64_t now = clock_();
  take_fault_request(now);
  if (const Status s = io_status(life_, Io::kRead); s != Status::kOk) return s;
  advance(now);
  out.host_time_ns = now;
  out.tension_n = actual_n_;
  return Status::kOk;
}

Status SimCyberGrasp::write(const std::array<double, 5>& tension_n) noexcept {
  const std::uint64_t now = clock_();
  take_fault_request(now);
  if (const Status s = io_status(life_, Io::kWrite); s != Status::kOk) return s;
  advance(now);
  std::array<double, 5> t = tension_n;
  for (double x : t) {
    if (!std::isfinite(x)) {
      cmd_n_.fill(0.0);
      return Status::kInvalidArgument;
    }
  }
  drivers::clamp_finger_tensions(profile_, t);
  cmd_n_ = t;
  return Status::kOk;
}

}  // namespace hapticd::sim
