#include "subscribers.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "report_text.hpp"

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

Subscribers::HandReaders::HandReaders(const dds::Participant& p, const std::string& side)
    : hand_topic(
          dds::make_topic<dds::HandStateMsg>(p, dds::side_topic(dds::kHandStateTopic, side))),
      force_topic(
          dds::make_topic<dds::ForceCommandMsg>(p, dds::side_topic(dds::kForceCommandTopic, side))),
      glove_topic(dds::make_topic<dds::GloveRawMsg>(p, dds::side_topic(dds::kGloveRawTopic, side))),
      // Best-effort like the writers, but a deep history so that a busy soak process does not
      // lose samples in its own reader (gaps then mean the daemon or the network lost them).
      hand(p, hand_topic, dds::qos::state().keep_last(2048)),
      force(p, force_topic, dds::qos::state().keep_last(2048)),
      glove(p, glove_topic, dds::qos::state().keep_last(512)) {}

Subscribers::Subscribers(const dds::Participant& p, Observations& obs,
                         const std::vector<std::string>& sides, double wrist_limit_n,
                         double finger_limit_n)
    : obs_(obs),
      wrist_limit_n_(wrist_limit_n),
      finger_limit_n_(finger_limit_n),
      diag_topic_(dds::make_topic<dds::LoopDiagnosticsMsg>(p, dds::kDiagnosticsTopic)),
      status_topic_(dds::make_topic<dds::DaemonStatusMsg>(p, dds::kStatusTopic)),
      fault_topic_(dds::make_topic<dds::FaultEventMsg>(p, dds::kFaultTopic)),
      diag_(p, diag_topic_, dds::qos::latched().keep_last(16)),
      status_(p, status_topic_, dds::qos::latched()),
      fault_(p, fault_topic_, dds::qos_for_topic(dds::kFaultTopic)) {
  if (sides.empty() || sides.size() > kMaxHands) {
    throw std::invalid_argument("Subscribers: 1 or 2 sides, not " + std::to_string(sides.size()));
  }
  for (const auto& side : sides)
    hands_.push_back(std::make_unique<HandReaders>(p, side));
  for (std::size_t i = 0; i < hands_.size(); ++i) {
    threads_.emplace_back([this, i] { loop_hand(i); });
    threads_.emplace_back([this, i] { loop_force(i); });
  }
  threads_.emplace_back([this] { loop_other(); });
}

void Subscribers::stop() {
  stop_.store(true);
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
}

void Subscribers::loop_hand(std::size_t i) {
  auto& reader = hands_[i]->hand;
  while (!stop_.load()) {
    if (!reader.wait(20ms)) continue;
    reader.take(
        [this, i](const dds::HandStateMsg& m, const dds_sample_info_t& info) {
          const std::uint64_t t = now_ns();
          std::lock_guard lk(obs_.mu);
          HandObservations& o = obs_.hand[i];
          if (o.hand_writer == 0) o.hand_writer = info.publication_handle;
          if (info.publication_handle != o.hand_writer) {
            ++o.foreign_hand_samples;
            return;
          }
          o.hand_seq.see(m.seq);
          o.last_hand_arrival_ns = t;
          bool finite = finite_all(m.sensor_angles_rad) && finite_all(m.projected_angles_rad) &&
                        finite_all(m.joint_angles_rad) &&
                        std::isfinite(m.projection_distance_rad) &&
                        finite3(m.wrist_pose.position_m);
          for (const auto& c : m.phalanges)
            finite = finite && finite3(c.a_m) && finite3(c.b_m) && std::isfinite(c.radius_m);
          for (const auto& f : m.fingertips_m)
            finite = finite && finite3(f);
          if (!finite) ++o.nan_samples;
          if (m.stale && !o.stale) o.episodes.push_back({m.tick_time_ns, false});
          o.hands.push_back({m.tick_time_ns, m.sample_time_ns, m.stale, m.seq});
          while (o.hands.size() > kForceHistory)
            o.hands.pop_front();
          o.stale = m.stale;
          o.calibrated = m.calibrated;
          if (!m.calibrated) o.uncalibrated_since_ns = t;
          if (o.watch_after_ns != 0 && o.watch_hit_tick_ns == 0 && !m.stale && m.calibrated &&
              m.sample_time_ns > o.watch_after_ns && m.tick_time_ns > o.watch_after_ns) {
            o.watch_hit_tick_ns = m.tick_time_ns;
          }
        },
        64);
  }
}

void Subscribers::loop_force(std::size_t i) {
  auto& reader = hands_[i]->force;
  while (!stop_.load()) {
    if (!reader.wait(20ms)) continue;
    reader.take(
        [this, i](const dds::ForceCommandMsg& m, const dds_sample_info_t&) {
          std::lock_guard lk(obs_.mu);
          HandObservations& o = obs_.hand[i];
          o.force_seq.see(m.seq);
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
            ++o.nan_samples;
            if (o.first_violation.empty())
              o.first_violation = "force_command seq " + std::to_string(m.seq) + ": NaN";
            o.forces.push_back({m.tick_time_ns, 1e9, m.seq, 0.0, m.enabled});
          } else {
            o.max_wrist_n = std::max(o.max_wrist_n, wrist);
            o.max_finger_n = std::max(o.max_finger_n, finger);
            const double kTol = 1e-9;
            if (wrist > wrist_limit_n_ + kTol || finger > finger_limit_n_ + kTol || negative) {
              ++o.force_over_limit;
              if (o.first_violation.empty()) {
                o.first_violation =
                    printf_text("force_command seq %llu: wrist %.3f N, max finger %.3f N%s",
                                ull(m.seq), wrist, finger, negative ? ", negative tension" : "");
              }
            }
            const double mag = std::max(wrist, finger);
            if (mag > 0.0) ++o.nonzero;
            o.forces.push_back({m.tick_time_ns, mag, m.seq, m.ramp, m.enabled});
          }
          while (o.forces.size() > kForceHistory)
            o.forces.pop_front();
        },
        64);
  }
}

void Subscribers::loop_other() {
  while (!stop_.load()) {
    (void)hands_[0]->glove.wait(20ms);
    for (std::size_t i = 0; i < hands_.size(); ++i) {
      hands_[i]->glove.take(
          [this, i](const dds::GloveRawMsg& m, const dds_sample_info_t&) {
            std::lock_guard lk(obs_.mu);
            HandObservations& o = obs_.hand[i];
            o.glove_seq.see(m.seq);
            o.dropped_frames = m.dropped_frames;
            o.resyncs = m.resyncs;
            o.reconnects = m.reconnects;
          },
          64);
    }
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

ExtraSubscriber::ExtraSubscriber(const dds::ParticipantConfig& cfg, int index,
                                 const std::string& side)
    : participant_([&] {
        auto c = cfg;
        c.name = "hapticd-soak-extra-" + std::to_string(index);
        return c;
      }()),
      hand_topic_(dds::make_topic<dds::HandStateMsg>(participant_,
                                                     dds::side_topic(dds::kHandStateTopic, side))),
      force_topic_(dds::make_topic<dds::ForceCommandMsg>(
          participant_, dds::side_topic(dds::kForceCommandTopic, side))),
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
