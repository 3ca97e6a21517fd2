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

// ---- What both units share
// ------------------------------------------------------------------------

template <class Unit, class Device, class State>
SimUnit<Unit, Device, State>::SimUnit(drivers::ForceDeviceProfile profile,
                                      drivers::ForceDeviceKind kind, ClockNs clock)
    : profile_(std::move(profile)), clock_(default_clock(std::move(clock))) {
  if (profile_.kind != kind) {
    throw std::invalid_argument(profile_.file + ": not a " +
                                (kind == drivers::ForceDeviceKind::kWrist ? "wrist" : "finger") +
                                " device profile");
  }
}

template <class Unit, class Device, class State>
Status SimUnit<Unit, Device, State>::configure() noexcept {
  const Status s = life_.to_configured();
  if (s == Status::kOk) unit().on_configured(clock_());
  return s;
}

template <class Unit, class Device, class State>
Status SimUnit<Unit, Device, State>::deactivate() noexcept {
  unit().zero_command();
  return life_.to_inactive();
}

template <class Unit, class Device, class State>
Status SimUnit<Unit, Device, State>::reset() noexcept {
  unit().zero_outputs();
  const std::uint64_t now = clock_();
  take_fault_request(now);
  if (life_.state() == DeviceState::kError && fault_request_.holds(now)) return Status::kFault;
  return life_.reset();
}

template <class Unit, class Device, class State>
void SimUnit<Unit, Device, State>::inject_fault() noexcept {
  unit().zero_outputs();
  life_.fail();
}

template <class Unit, class Device, class State>
void SimUnit<Unit, Device, State>::take_fault_request(std::uint64_t now_ns) noexcept {
  if (!fault_request_.take(now_ns)) return;
  // The unit moved until now; it does not move in the state while faulted. (For the grasp the
  // step is undone at once: the fault drops its tension, and configure() restarts its time.)
  advance(now_ns);
  inject_fault();
}

template <class Unit, class Device, class State>
Status SimUnit<Unit, Device, State>::begin_io(Io io, std::uint64_t& now_ns) noexcept {
  now_ns = clock_();
  take_fault_request(now_ns);
  if (life_.state() == DeviceState::kError) return Status::kFault;
  const bool allowed =
      io == Io::kRead ? life_.state() != DeviceState::kUnconfigured : life_.active();
  if (!allowed) return Status::kNotActive;
  advance(now_ns);
  return Status::kOk;
}

template <class Unit, class Device, class State>
Status SimUnit<Unit, Device, State>::read(State& out) noexcept {
  std::uint64_t now = 0;
  if (const Status s = begin_io(Io::kRead, now); s != Status::kOk) return s;
  out.host_time_ns = now;
  unit().report(out);
  return Status::kOk;
}

template class SimUnit<SimCyberForce, drivers::WristDevice, drivers::WristState>;
template class SimUnit<SimCyberGrasp, drivers::FingerDevice, drivers::FingerState>;

// ---- CyberForce
// -------------------------------------------------------------------------------------

SimCyberForce::SimCyberForce(drivers::ForceDeviceProfile profile, WristPath path, ClockNs clock)
    : SimUnit(std::move(profile), drivers::ForceDeviceKind::kWrist, std::move(clock)),
      path_(std::move(path)) {
  if (!path_) throw std::invalid_argument("SimCyberForce: no path");
}

void SimCyberForce::on_configured(std::uint64_t now_ns) noexcept {
  force_n_.setZero();
  if (configured_once_) {
    // Again after a fault: the arm is where the user's hand holds it, the script runs on.
    advance(now_ns);
    return;
  }
  configured_once_ = true;
  start_ns_ = now_ns;
  restart_time(now_ns);
  pos_m_ = path_(0.0);
  vel_m_s_.setZero();
}

void SimCyberForce::step(std::uint64_t from_ns, std::uint64_t to_ns) noexcept {
  const std::uint64_t gap = std::min(to_ns - from_ns, kMaxGapNs);
  const auto& p = profile();
  const double m = p.sim_mass_kg;
  const double b = p.sim_damping_n_s_per_m;
  const double k = p.sim_hand_stiffness_n_per_m;
  std::uint64_t t = to_ns - gap;
  while (t < to_ns) {
    const std::uint64_t dt_ns = std::min(kMaxStepNs, to_ns - t);
    t += dt_ns;
    const double dt = static_cast<double>(dt_ns) * 1e-9;
    const Eigen::Vector3d target = path_(static_cast<double>(t - start_ns_) * 1e-9);
    const Eigen::Vector3d f = k * (target - pos_m_) - b * vel_m_s_ + force_n_;
    vel_m_s_ += dt * f / m;  // semi-implicit Euler
    pos_m_ += dt * vel_m_s_;
    for (int i = 0; i < 3; ++i) {  // hard stops at the workspace limits
      const double lo = p.workspace_min_m[static_cast<std::size_t>(i)];
      const double hi = p.workspace_max_m[static_cast<std::size_t>(i)];
      if (pos_m_[i] < lo || pos_m_[i] > hi) {
        pos_m_[i] = std::clamp(pos_m_[i], lo, hi);
        vel_m_s_[i] = 0.0;
      }
    }
  }
}

void SimCyberForce::report(drivers::WristState& out) const noexcept {
  out.position_m = pos_m_;
  out.orientation = orientation_;
  out.velocity_m_s = vel_m_s_;
  out.applied_force_n = force_n_;
}

Status SimCyberForce::write(const Eigen::Vector3d& force_n) noexcept {
  std::uint64_t now = 0;
  // begin_io advanced the arm under the old force, which acted until now.
  if (const Status s = begin_io(Io::kWrite, now); s != Status::kOk) return s;
  if (!force_n.allFinite()) {
    force_n_.setZero();
    return Status::kInvalidArgument;
  }
  force_n_ = force_n;
  drivers::clamp_wrist_force(profile(), force_n_);
  return Status::kOk;
}

// ---- CyberGrasp
// ---------------------------------------------------------------------------------------

SimCyberGrasp::SimCyberGrasp(drivers::ForceDeviceProfile profile, ClockNs clock)
    : SimUnit(std::move(profile), drivers::ForceDeviceKind::kFinger, std::move(clock)) {}

void SimCyberGrasp::on_configured(std::uint64_t now_ns) noexcept {
  restart_time(now_ns);
  zero_outputs();
}

void SimCyberGrasp::zero_outputs() noexcept {
  cmd_n_.fill(0.0);
  actual_n_.fill(0.0);  // the unit drops tension at once on a fault
}

void SimCyberGrasp::step(std::uint64_t from_ns, std::uint64_t to_ns) noexcept {
  const double dt = static_cast<double>(to_ns - from_ns) * 1e-9;
  const double a = 1.0 - std::exp(-dt / profile().sim_time_constant_s);  // exact, any dt
  for (std::size_t i = 0; i < 5; ++i) {
    actual_n_[i] += a * (cmd_n_[i] - actual_n_[i]);
    actual_n_[i] = std::clamp(actual_n_[i], 0.0, profile().max_force_n);
  }
}

Status SimCyberGrasp::write(const std::array<double, 5>& tension_n) noexcept {
  std::uint64_t now = 0;
  if (const Status s = begin_io(Io::kWrite, now); s != Status::kOk) return s;
  std::array<double, 5> t = tension_n;
  for (double x : t) {
    if (!std::isfinite(x)) {
      cmd_n_.fill(0.0);
      return Status::kInvalidArgument;
    }
  }
  drivers::clamp_finger_tensions(profile(), t);
  cmd_n_ = t;
  return Status::kOk;
}

}  // namespace hapticd::sim
