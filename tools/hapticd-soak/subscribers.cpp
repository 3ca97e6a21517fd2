#include "subscribers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace hapticd::soak::detail {
using namespace std::chrono_literals;

namespace {

template <std::size_t N>
bool finite_all(const double (&v)[N]) {
  for (double x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

bool finite3(const hapticd_msg_Vector3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace

Subscribers::Subscribers(const dds::Participant& p, Observations& obs, double wrist_limit_n,
                         double finger_limit_n)
    : obs_(obs),
      wrist_limit_n_(wrist_limit_n),
      finger_limit_n_(finger_limit_n),
      hand_topic_(dds::make_topic<dds::HandStateMsg>(p, dds::kHandStateTopic)),
      force_topic_(dds::make_topic<dds::ForceCommandMsg>(p, dds::kForceCommandTopic)),
      glove_topic_(dds::make_topic<dds::GloveRawMsg>(p, dds::kGloveRawTopic)),
      diag_topic_(dds::make_topic<dds::LoopDiagnosticsMsg>(p, dds::kDiagnosticsTopic)),
      status_topic_(dds::make_topic<dds::DaemonStatusMsg>(p, dds::kStatusTopic)),
      fault_topic_(dds::make_topic<dds::FaultEventMsg>(p, dds::kFaultTopic)),
      // Best-effort like the writers, but a deep history so that a busy soak process does not
      // lose samples in its own reader (gaps then mean the daemon or the network lost them).
      hand_(p, hand_topic_, dds::qos::state().keep_last(2048)),
      force_(p, force_topic_, dds::qos::state().keep_last(2048)),
      glove_(p, glove_topic_, dds::qos::state().keep_last(512)),
      diag_(p, diag_topic_, dds::qos::latched().keep_last(16)),
      status_(p, status_topic_, dds::qos::latched()),
      fault_(p, fault_topic_, dds::qos_for_topic(dds::kFaultTopic)) {
  threads_.emplace_back([this] { loop_hand(); });
  threads_.emplace_back([this] { loop_force(); });
  threads_.emplace_back([this] { loop_other(); });
}

void Subscribers::stop() {
  stop_.store(true);
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
}

void Subscribers::loop_hand() {
  while (!stop_.load()) {
    if (!hand_.wait(20ms)) continue;
    hand_.take(
        [this](const dds::HandStateMsg& m, const dds_sample_info_t& info) {
          const std::uint64_t t = now_ns();
          std::lock_guard lk(obs_.mu);
          if (obs_.hand_writer == 0) obs_.hand_writer = info.publication_handle;
          if (info.publication_handle != obs_.hand_writer) {
            ++obs_.foreign_hand_samples;
            return;
          }
          obs_.hand_seq.see(m.seq);
          obs_.last_hand_arrival_ns = t;
          bool finite = finite_all(m.sensor_angles_rad) && finite_all(m.projected_angles_rad) &&
                        finite_all(m.joint_angles_rad) &&
                        std::isfinite(m.projection_distance_rad) &&
                        finite3(m.wrist_pose.position_m);
          for (const auto& c : m.phalanges)
            finite = finite && finite3(c.a_m) && finite3(c.b_m) && std::isfinite(c.radius_m);
          for (const auto& f : m.fingertips_m)
            finite = finite && finite3(f);
          if (!finite) ++obs_.nan_samples;
          if (m.stale && !obs_.stale) obs_.episodes.push_back({m.tick_time_ns, false});
          obs_.hands.push_back({m.tick_time_ns, m.sample_time_ns, m.stale});
          while (obs_.hands.size() > kForceHistory)
            obs_.hands.pop_front();
          obs_.stale = m.stale;
          obs_.calibrated = m.calibrated;
          if (!m.calibrated) obs_.uncalibrated_since_ns = t;
          if (obs_.watch_after_ns != 0 && obs_.watch_hit_tick_ns == 0 && !m.stale && m.calibrated &&
              m.sample_time_ns > obs_.watch_after_ns && m.tick_time_ns > obs_.watch_after_ns) {
            obs_.watch_hit_tick_ns = m.tick_time_ns;
          }
        },
        64);
  }
}

void Subscribers::loop_force() {
  while (!stop_.load()) {
    if (!force_.wait(20ms)) continue;
    force_.take(
        [this](const dds::ForceCommandMsg& m, const dds_sample_info_t&) {
          std::lock_guard lk(obs_.mu);
          obs_.force_seq.see(m.seq);
          const auto& w = m.wrist_force_n;
          const double wrist = std::sqrt(w.x * w.x + w.y * w.y + w.z * w.z);
          double finger = 0.0;
          bool finite = finite3(w) && std::isfinite(m.ramp);
          bool negative = false;
          for (double f : m.finger_tension_n) {
            finite = finite && std::isfinite(f);
            finger = std::max(finger, f);
            negative = negative || f < 0.0;
          }
          if (!finite) {
            ++obs_.nan_samples;
            if (obs_.first_violation.empty())
              obs_.first_violation = "force_command seq " + std::to_string(m.seq) + ": NaN";
            obs_.forces.push_back({m.tick_time_ns, 1e9});
          } else {
            obs_.max_wrist_n = std::max(obs_.max_wrist_n, wrist);
            obs_.max_finger_n = std::max(obs_.max_finger_n, finger);
            const double kTol = 1e-9;
            if (wrist > wrist_limit_n_ + kTol || finger > finger_limit_n_ + kTol || negative) {
              ++obs_.force_over_limit;
              if (obs_.first_violation.empty()) {
                char buf[160];
                std::snprintf(buf, sizeof buf,
                              "force_command seq %llu: wrist %.3f N, max finger %.3f N%s",
                              static_cast<unsigned long long>(m.seq), wrist, finger,
                              negative ? ", negative tension" : "");
                obs_.first_violation = buf;
              }
            }
            const double mag = std::max(wrist, finger);
            if (mag > 0.0) ++obs_.nonzero;
            obs_.forces.push_back({m.tick_time_ns, mag});
          }
          while (obs_.forces.size() > kForceHistory)
            obs_.forces.pop_front();
        },
        64);
  }
}

void Subscribers::loop_other() {
  while (!stop_.load()) {
    (void)glove_.wait(20ms);
    glove_.take(
        [this](const dds::GloveRawMsg& m, const dds_sample_info_t&) {
          std::lock_guard lk(obs_.mu);
          obs_.glove_seq.see(m.seq);
          obs_.dropped_frames = m.dropped_frames;
          obs_.resyncs = m.resyncs;
          obs_.reconnects = m.reconnects;
        },
        64);
    diag_.take([this](const dds::LoopDiagnosticsMsg& m, const dds_sample_info_t&) {
      std::lock_guard lk(obs_.mu);
      obs_.diag_seq.see(m.seq);
      obs_.ticks_total = m.ticks_total;
      obs_.overruns_total = m.overruns_total;
      obs_.publish_drops = m.publish_drops;
      obs_.wakeup_p99_max_us =
          std::max(obs_.wakeup_p99_max_us, static_cast<double>(m.wakeup_latency.p99_ns) * 1e-3);
      // The longest a tick came late: a servo (or a whole CPU) that stopped for tens of ms shows
      // here even when it happens once an hour and leaves the p99 untouched.
      obs_.wakeup_max_us =
          std::max(obs_.wakeup_max_us, static_cast<double>(m.wakeup_latency.max_ns) * 1e-3);
    });
    fault_.take([this](const dds::FaultEventMsg& m, const dds_sample_info_t&) {
      DaemonFault f;
      f.seq = m.seq;
      f.reason = m.reason != nullptr ? m.reason : "";
      f.input = m.input != nullptr ? m.input : "";
      f.last_input_ns = m.last_input_time_ns;
      f.latch_ns = m.latch_tick_ns;
      f.zero_ns = m.zero_tick_ns;
      f.last_record_to_zero_ms = m.last_record_to_zero_ms;
      f.latch_to_zero_ms = m.latch_to_zero_ms;
      f.bound_ms = m.bound_ms;
      f.within_bound = m.within_bound;
      f.force_before_n = m.force_before_n;
      f.dropped = m.dropped;
      std::lock_guard lk(obs_.mu);
      obs_.daemon_faults.push_back(std::move(f));
    });
    status_.take([this](const dds::DaemonStatusMsg& m, const dds_sample_info_t&) {
      std::lock_guard lk(obs_.mu);
      obs_.status_seen = true;
      obs_.status_calibrated = m.calibrated;
      obs_.status_forces = m.forces_enabled;
      obs_.status_state = m.state != nullptr ? m.state : "";
    });
  }
}

ExtraSubscriber::ExtraSubscriber(const dds::ParticipantConfig& cfg, int index)
    : participant_([&] {
        auto c = cfg;
        c.name = "hapticd-soak-extra-" + std::to_string(index);
        return c;
      }()),
      hand_topic_(dds::make_topic<dds::HandStateMsg>(participant_, dds::kHandStateTopic)),
      force_topic_(dds::make_topic<dds::ForceCommandMsg>(participant_, dds::kForceCommandTopic)),
      status_topic_(dds::make_topic<dds::DaemonStatusMsg>(participant_, dds::kStatusTopic)),
      hand_(participant_, hand_topic_, dds::qos::state()),
      force_(participant_, force_topic_, dds::qos::state()),
      status_(participant_, status_topic_, dds::qos::latched()) {}

int ExtraSubscriber::take_one() {
  int n = 0;
  n += std::max(0, hand_.take([](const auto&, const auto&) {}, 1));
  n += std::max(0, force_.take([](const auto&, const auto&) {}, 1));
  n += std::max(0, status_.take([](const auto&, const auto&) {}, 1));
  return n;
}

}  // namespace hapticd::soak::detail
