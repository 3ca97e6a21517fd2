// What the daemon tells of itself: hapticd/status (on change), the loop diagnostics each period
// (DDS, the debug log and the --status-file).
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "daemon_impl.hpp"
#include "hapticd/common/names.hpp"
#include "log.hpp"

namespace hapticd::daemon::detail {
namespace {

/// Writes `text` to `path` atomically: temp file, fsync, rename, fsync of the folder.
void write_file_atomically(const std::string& path, const std::string& text) {
  const std::filesystem::path p(path);
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(tmp + ": " + std::strerror(errno));
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) &&
                  ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  }
  const auto dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
}

// Index-ordered like DeviceHealth; literals, so .data() is NUL-terminated.
constexpr std::array<std::string_view, 4> kHealthNames = {"absent", "connecting", "ok", "error"};
static_assert(kHealthNames.size() == static_cast<std::size_t>(DeviceHealth::kError) + 1);
}  // namespace

const char* health_name(DeviceHealth h) {
  return common::name_at(kHealthNames, h, "?").data();
}

void Daemon::publish_status(const char* state) {
  if (!dds_) return;
  dds::DaemonStatus ds;
  ds.state = state;
  ds.version = HAPTICD_VERSION;  // the CMake project's version
  // Two hands: calibrated when both are, stale while either is (docs/DDS.md, "Two hands").
  ds.calibrated = status_.calibrated && (!other_ || other_->status.calibrated);
  ds.calibration_file = cfg_.glove.calibration_file;
  ds.scene_file = scene_in_force_;
  ds.forces_enabled = status_.forces_enabled;
  ds.stale = status_.stale || (other_ && other_->status.stale);
  ds.glove_sensor_count = modules_.glove_sensor_count;
  ds.uptime_ns = monotonic_ns() - start_ns_;
  ds.glove_hand = glove_id_.hand;
  ds.glove_info = glove_id_.info;
  ds.glove_version = glove_id_.version;
  ds.announcement = announcement_;
  if (!dds_->publish_status(ds)) log_line(LogLevel::kWarning, "status: DDS write failed");
  published_ = status_;
  if (other_) other_->published = other_->status;
  published_calibration_file_ = cfg_.glove.calibration_file;
  status_published_ = true;
}

void Daemon::publish_scene(const dds::SceneDescription& scene) {
  if (!dds_) return;
  std::size_t triangles = 0;
  for (const auto& o : scene.objects)
    triangles += o.triangles.size() / 3;
  if (!dds_->publish_scene(scene)) {
    log_line(LogLevel::kWarning, "scene: DDS write failed");
    return;
  }
  log_line(LogLevel::kInfo, "scene published: %zu objects, %zu display triangles",
           scene.objects.size(), triangles);
}

void Daemon::publish_faults() {
  FaultEpisode e;
  while (servo_->take_fault(e)) {
    dds::FaultEvent ev = to_fault_event(e, servo_->faults_dropped());
    // Two hands: the hand whose force stage latched it (one hand: nothing added, "" on the wire).
    if (other_ && e.hand < cfg_.hands.size()) ev.hand = hand::side_name(cfg_.hands[e.hand].side);
    const std::string hand = ev.hand.empty() ? std::string() : " (" + ev.hand + " hand)";
    log_line(ev.within_bound ? LogLevel::kNotice : LogLevel::kWarning,
             "fault %llu%s %s: last good %s to zero force %.2f ms (bound %.0f ms), latch to zero "
             "%.2f ms, force before %.3f N%s",
             static_cast<unsigned long long>(ev.seq), hand.c_str(), ev.reason.c_str(),
             ev.input.c_str(), ev.last_record_to_zero_ms, ev.bound_ms, ev.latch_to_zero_ms,
             ev.force_before_n, ev.within_bound ? "" : ": OVER THE BOUND");
    if (dds_ && !dds_->publish_fault(ev)) log_line(LogLevel::kWarning, "fault: DDS write failed");
  }
}

void Daemon::diagnostics(std::uint64_t now_ns) {
  // The glove's identity changes only at a connect: looked at once a period, republished on change.
  if (acquisition_) {
    GloveIdentity id = acquisition_->identity();
    if (id != glove_id_) {
      glove_id_ = std::move(id);
      publish_status(status_.stale ? "stale" : "running");
    }
    // Why the glove fails (a wrong glove's identity, a missing tty...), once per new reason.
    std::string why = acquisition_->glove_error();
    if (why != glove_error_) {
      if (!why.empty()) log_line(LogLevel::kWarning, "glove: %s", why.c_str());
      glove_error_ = std::move(why);
    }
  }
  // What a force device's plug-in did wrong, or why it is in error, naming the plug-in.
  if (modules_.wrist) {
    if (const std::string r = modules_.wrist->take_report(); !r.empty()) {
      log_line(LogLevel::kWarning, "%s", r.c_str());
    }
  }
  if (modules_.fingers) {
    if (const std::string r = modules_.fingers->take_report(); !r.empty()) {
      log_line(LogLevel::kWarning, "%s", r.c_str());
    }
  }
  if (other_) {
    // The second hand's glove failures, once per new reason, naming its side.
    if (other_->acquisition) {
      std::string why = other_->acquisition->glove_error();
      if (why != other_->glove_error) {
        if (!why.empty()) {
          log_line(LogLevel::kWarning, "glove (%s hand): %s",
                   std::string(hand::side_name(cfg_.hands[1].side)).c_str(), why.c_str());
        }
        other_->glove_error = std::move(why);
      }
    }
    if (modules_.other->wrist) {
      if (const std::string r = modules_.other->wrist->take_report(); !r.empty())
        log_line(LogLevel::kWarning, "%s", r.c_str());
    }
    if (modules_.other->fingers) {
      if (const std::string r = modules_.other->fingers->take_report(); !r.empty())
        log_line(LogLevel::kWarning, "%s", r.c_str());
    }
  }
  const auto& st = servo_->stats();
  const std::uint64_t ticks = st.ticks.load(std::memory_order_relaxed);
  const double window_s = static_cast<double>(now_ns - window_start_ns_) * 1e-9;
  const double rate = window_s > 0 ? static_cast<double>(ticks - window_ticks_) / window_s : 0.0;
  const std::uint64_t overruns = st.overruns.load(std::memory_order_relaxed);
  if (dds_) {
    auto d = make_diagnostics(st, grant_, cfg_.realtime.policy == RtPolicy::kEnforce,
                              now_ns - window_start_ns_, ticks - window_ticks_,
                              overruns - window_overruns_);
    d.seq = ++diagnostics_seq_;  // numbered from 1, so a subscriber can count what it lost
    dds_->publish(d);
  }
  window_start_ns_ = now_ns;
  window_ticks_ = ticks;
  window_overruns_ = overruns;
  double max_tension = 0.0;
  for (double t : status_.finger_tension_n)
    max_tension = std::max(max_tension, t);
  const auto& w = status_.wrist_force_n;
  const double wrist_n = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  char line[768];
  std::snprintf(
      line, sizeof line,
      "rate_hz=%.1f ticks=%llu overruns=%llu skipped=%llu wakeup_p50_us=%.1f "
      "wakeup_p99_us=%.1f compute_p50_us=%.1f stale=%d calibrated=%d glove=%s "
      "glove_records=%llu forces=%d force_fault=%s wrist_force_n=%.2f max_finger_n=%.2f "
      "contacts=%u guide_ramp=%.2f guide_mm=%.1f guide_inside=%d guide_arc_m=%.3f "
      "guide_length_m=%.3f "
      "rt=\"%s\"",
      rate, static_cast<unsigned long long>(ticks),
      static_cast<unsigned long long>(st.overruns.load()),
      static_cast<unsigned long long>(st.skipped_periods.load()),
      st.wakeup_latency.quantile_ns(0.5) * 1e-3, st.wakeup_latency.quantile_ns(0.99) * 1e-3,
      st.compute.quantile_ns(0.5) * 1e-3, status_.stale ? 1 : 0, status_.calibrated ? 1 : 0,
      health_name(status_.glove), static_cast<unsigned long long>(status_.glove_records),
      status_.forces_enabled ? 1 : 0, status_.force_fault, wrist_n, max_tension, status_.contacts,
      status_.guide_ramp, status_.guide_distance_m * 1e3, status_.guide_inside ? 1 : 0,
      status_.guide_arc_m, status_.guide_length_m, grant_.describe().c_str());
  log_line(LogLevel::kDebug, "%s", line);
  if (!opts_.status_file.empty()) {
    try {
      write_file_atomically(opts_.status_file, std::string(line) + "\n");
    } catch (const std::exception& e) {
      log_line(LogLevel::kWarning, "status file: %s", e.what());
    }
  }
}

}  // namespace hapticd::daemon::detail
