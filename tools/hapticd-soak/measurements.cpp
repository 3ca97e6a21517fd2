// What the soak measures after a fault: recovery to a fresh calibrated hand state, the stale
// episodes and their force going to zero, the last good sample to zero force.
#include <algorithm>
#include <optional>
#include <thread>

#include "hapticd/force_control/fault_bounds.hpp"
#include "report_text.hpp"
#include "soak_run.hpp"

namespace hapticd::soak {

bool devices_behind_bridges(const std::string& force_via) noexcept {
  return force_via == "udp" || force_via == "udp-netns";
}

bool over_the_bound(double daemon_ms, bool zeroed, double daemon_bound_ms, bool daemon_within,
                    double judged_ms, double slack_ms) noexcept {
  const double ms = zeroed ? daemon_ms : 1e9;
  const bool own_bound = judged_ms > daemon_bound_ms;  // the soak's, wider than the daemon's
  const bool daemon_over = slack_ms > 0.0 ? ms > daemon_bound_ms + slack_ms : !daemon_within;
  return (!own_bound && daemon_over) || ms > judged_ms + slack_ms;
}

double judged_bound_ms(const std::string& force_via, const std::string& reason,
                       double daemon_bound_ms, std::uint64_t bridge_period_ns,
                       std::uint64_t wrist_stale_ns) {
  const bool wrist = reason == force::fault_name(force::FaultReason::kWristDeviceError);
  const bool fingers = reason == force::fault_name(force::FaultReason::kFingerDeviceError);
  if (!wrist && !fingers) return daemon_bound_ms;
  force::DeviceFaultTiming t;
  t.link =
      devices_behind_bridges(force_via) ? force::DeviceLink::kUdp : force::DeviceLink::kInProcess;
  t.wrist = wrist;
  t.bridge_period_ns = bridge_period_ns;
  t.wrist_stale_ns = wrist_stale_ns;
  return std::max(daemon_bound_ms, static_cast<double>(force::device_fault_bound_ns(t)) * 1e-6);
}

}  // namespace hapticd::soak

namespace hapticd::soak::detail {
using namespace std::chrono_literals;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::llround(q * static_cast<double>(v.size() - 1)));
  return v[i];
}

void add_note(std::string& note, const std::string& text) {
  note += (note.empty() ? "" : "; ") + text;
}

void add_note(FaultRecord& f, const std::string& text) {
  add_note(f.note, text);
}

void Soak::finish_fault(FaultRecord& f, std::uint64_t start_ns, std::uint64_t end_ns,
                        double wait_s) {
  const std::uint64_t stale_since_ns = fault_stale_since_ns_;
  // Recovered: a fresh (non-stale, calibrated) state computed from a record sampled after the
  // fault ended.
  {
    std::lock_guard lk(obs_.mu);
    fobs().watch_after_ns = end_ns;
    fobs().watch_hit_tick_ns = 0;
  }
  const auto deadline = end_ns + static_cast<std::uint64_t>(wait_s * 1e9);
  std::uint64_t hit = 0;
  while (now_ns() < deadline && !dead_) {
    {
      std::lock_guard lk(obs_.mu);
      hit = fobs().watch_hit_tick_ns;
    }
    if (hit != 0) break;
    std::this_thread::sleep_for(5ms);
    watch_daemon();
  }
  f.recovered = hit != 0;
  if (f.recovered) f.recovery_s = static_cast<double>(hit - end_ns) * 1e-9;
  recovered_tick_ns_ = f.recovered ? hit : end_ns;
  {
    std::lock_guard lk(obs_.mu);
    for (const auto& e : fobs().episodes) {
      if (e.start_tick_ns >= start_ns && (hit == 0 || e.start_tick_ns <= hit)) {
        f.stale_seen = true;
        f.detect_s = static_cast<double>(e.start_tick_ns - start_ns) * 1e-9;
        break;
      }
    }
  }
  // A hand already stale when the fault came (the episode began before it) was stale during
  // it too: that counts as seen, and the note says since when, because it means the previous
  // fault's recovery did not last.
  if (!f.stale_seen && f.stale_at_start) {
    f.stale_seen = true;
    f.detect_s = -static_cast<double>(start_ns - std::min(start_ns, stale_since_ns)) * 1e-9;
    f.note += (f.note.empty() ? "" : "; ") +
              printf_text("already stale at injection (since %.0f ms before)", -f.detect_s * 1e3);
  }
  if (!f.recovered) {
    f.ok = false;
    f.note += (f.note.empty() ? "" : "; ") + std::string("no fresh hand state within ") +
              std::to_string(wait_s) + " s";
  } else if (f.recovery_s > opt_.recovery_goal_s) {
    f.ok = false;
    f.note += (f.note.empty() ? "" : "; ") + std::string("recovery over the goal");
  }
  evaluate_stale_episodes();
}

void Soak::evaluate_stale_episodes() {
  std::lock_guard lk(obs_.mu);
  for (std::size_t i = 0; i < hands_.size(); ++i)
    evaluate_stale_episodes(obs_.hand[i]);
}

void Soak::evaluate_stale_episodes(HandObservations& o) {
  for (auto& e : o.episodes) {
    if (e.evaluated) continue;
    // The force just before the episode, and the first zero at or after its first stale tick.
    double before = 0.0;
    std::optional<std::uint64_t> zero_at;
    bool have_after = false;
    for (const auto& p : o.forces) {
      if (p.tick_ns < e.start_tick_ns) {
        before = p.magnitude_n;
      } else {
        have_after = true;
        if (p.magnitude_n == 0.0) {
          zero_at = p.tick_ns;
          break;
        }
      }
    }
    if (!have_after) continue;  // the force samples have not arrived yet
    if (!zero_at && o.forces.back().tick_ns < e.start_tick_ns + 200'000'000ULL) continue;
    e.evaluated = true;
    ++report_.stale_episodes;
    if (before > 0.0) {
      ++report_.stale_with_force;
      if (zero_at) {
        stale_to_zero_s_.push_back(static_cast<double>(*zero_at - e.start_tick_ns) * 1e-9);
      } else {
        stale_to_zero_s_.push_back(1e9);
        ++report_.forced_while_stale;
      }
    }
  }
}

void Soak::measure_fault_to_zero(FaultRecord& f, std::uint64_t start_ns) {
  // The fault's stale episode, the force just before it and the first zero force from its first
  // stale tick (both the daemon's tick times).
  std::lock_guard lk(obs_.mu);
  const StaleEpisode* ep = nullptr;
  for (const auto& e : fobs().episodes) {
    if (e.start_tick_ns >= start_ns) {
      ep = &e;
      break;
    }
  }
  if (ep == nullptr) return;
  double before = 0.0;
  std::optional<std::uint64_t> zero_at;
  for (const auto& p : fobs().forces) {
    if (p.tick_ns < ep->start_tick_ns) {
      before = p.magnitude_n;
    } else if (p.magnitude_n == 0.0) {
      zero_at = p.tick_ns;
      break;
    }
  }
  f.force_before_n = before;
  if (zero_at) f.to_zero_s = static_cast<double>(*zero_at - ep->start_tick_ns) * 1e-9;
  if (before > 0.0) {
    ++report_.device_faults_with_force;
    report_.device_fault_to_zero_max_s =
        std::max(report_.device_fault_to_zero_max_s, zero_at ? f.to_zero_s : 1e9);
    if (!zero_at || f.to_zero_s > opt_.stale_to_zero_goal_s) {
      f.ok = false;
      f.note += "; force did not reach zero within the goal";
    }
  }
}

void Soak::measure_last_record_to_zero(FaultRecord& f, std::uint64_t start_ns, bool glove,
                                       double detection_ms) {
  constexpr double kSlackMs = 10.0;  // zero force within detection time + 10 ms
  // 1. The cross-check from the soak's own best-effort samples (a lost one moves an end).
  bool force_before = false;
  {
    std::lock_guard lk(obs_.mu);
    double before = 0.0;
    std::optional<std::uint64_t> zero_at;
    for (const auto& p : fobs().forces) {
      if (p.tick_ns < start_ns) {
        before = p.magnitude_n;
      } else if (p.magnitude_n == 0.0) {
        zero_at = p.tick_ns;
        break;
      }
    }
    force_before = before > 0.0;
    if (force_before) {
      std::optional<std::uint64_t> last_good;
      if (zero_at) {
        if (glove) {
          for (const auto& h : fobs().hands) {
            if (h.tick_ns > *zero_at) break;
            // A sample time of 0 is "no record" (the glove link between a loss and its next
            // record), not a record at the clock's origin: the last real record stays.
            if (h.sample_ns != 0) last_good = h.sample_ns;
          }
        } else {
          std::uint64_t first_stale = *zero_at;
          for (const auto& e : fobs().episodes) {
            if (e.start_tick_ns >= start_ns) {
              first_stale = std::min(first_stale, e.start_tick_ns);
              break;
            }
          }
          for (const auto& h : fobs().hands) {
            if (h.tick_ns >= first_stale) break;
            if (!h.stale) last_good = h.tick_ns;
          }
          // The device was healthy until the fault was injected (start_ns, before the daemon
          // can have acted on it): its last good tick is no earlier.
          if (!last_good || *last_good < start_ns) last_good = start_ns;
        }
      }
      f.dds_last_record_to_zero_ms = zero_at && last_good && *zero_at >= *last_good
                                         ? static_cast<double>(*zero_at - *last_good) * 1e-6
                                         : 1e9;
      ++report_.dds_last_record_to_zero_count;
      report_.dds_last_record_to_zero_ms_max =
          std::max(report_.dds_last_record_to_zero_ms_max, f.dds_last_record_to_zero_ms);
      if (f.dds_last_record_to_zero_ms > detection_ms + kSlackMs) {
        ++report_.dds_last_record_over_bound;
      }
    }
  }
  // 2. The verdict: the daemon's own timing of the episode that zeroed the force after the
  // injection: the first latched after it, or one latched just before it (the hand went stale
  // under load between the wait for a force and the injection) whose zero came after it.
  // Reliable, so it arrives; the wait covers a loaded machine.
  // Two hands: the faulted hand's episode (the daemon's log names the hand of each); the other
  // hand's own episodes, and the loop's that latch both, are passed over.
  std::optional<DaemonFault> ev;
  const std::uint64_t wait_end = now_ns() + (force_before ? 3'000'000'000ULL : 0);
  for (;;) {
    std::vector<std::pair<std::size_t, DaemonFault>> candidates;
    {
      std::lock_guard lk(obs_.mu);
      for (std::size_t i = next_event_; i < obs_.daemon_faults.size(); ++i) {
        const DaemonFault& d = obs_.daemon_faults[i];
        if (d.latch_ns >= start_ns || d.zero_ns >= start_ns) candidates.emplace_back(i, d);
      }
    }
    for (const auto& [i, d] : candidates) {
      if (hands_.size() == 2 && (episode_hands(d, 1.0) & (1U << fh_)) == 0) continue;
      ev = d;
      next_event_ = i + 1;
      break;
    }
    if (ev || now_ns() >= wait_end || dead_) break;
    pause(0.02);
  }
  if (!ev) {
    if (force_before) {
      ++report_.events_missing;
      f.ok = false;
      add_note(f, "force present but no hapticd/fault event from the daemon");
    }
    return;
  }
  ++report_.last_record_to_zero_count;
  f.daemon_event = ev->seq;
  f.daemon_reason = ev->reason;
  f.last_record_to_zero_ms = ev->zero_ns != 0 ? ev->last_record_to_zero_ms : 1e9;
  // The daemon times a device error against the in-process bound; behind a bridge the link's
  // detection time is in the interval too (force::device_fault_bound_ns).
  f.last_record_bound_ms =
      judged_bound_ms(opt_.force_via, ev->reason, ev->bound_ms, bridge_period_ns_, wrist_stale_ns_);
  const bool own_bound = f.last_record_bound_ms > ev->bound_ms;
  f.latch_to_zero_ms = ev->latch_to_zero_ms;
  report_.last_record_to_zero_ms_max =
      std::max(report_.last_record_to_zero_ms_max, f.last_record_to_zero_ms);
  const std::string through =
      own_bound ? printf_text(" through the link, the daemon's %.0f ms", ev->bound_ms) : "";
  add_note(f, printf_text("daemon: %s, last good %s to zero force %.2f ms (bound %.0f ms%s), "
                          "latch to zero %.2f ms; soak's samples: %.1f ms",
                          ev->reason.c_str(), ev->input.c_str(), f.last_record_to_zero_ms,
                          f.last_record_bound_ms, through.c_str(), ev->latch_to_zero_ms,
                          f.dds_last_record_to_zero_ms));
  if (over_the_bound(ev->last_record_to_zero_ms, ev->zero_ns != 0, ev->bound_ms, ev->within_bound,
                     f.last_record_bound_ms, opt_.fault_bound_slack_s * 1e3)) {
    ++report_.last_record_over_bound;
    f.ok = false;
    f.note += ": over the bound";
  }
}

void Soak::wait_for_force() {
  const auto wait_end = now_ns() + 10'000'000'000ULL;
  auto forced_now = [&] {
    std::lock_guard lk(obs_.mu);
    return !fobs().forces.empty() && fobs().forces.back().magnitude_n > 0.0 &&
           other_hand_forces_on();
  };
  while (!forced_now() && now_ns() < wait_end && !dead_)
    pause(0.02);
}

bool Soak::other_hand_forces_on() const {
  if (hands_.size() != 2) return true;
  // On, and not going down (as judge_other_hand takes it).
  const auto& forces = obs_.hand[1 - fh_].forces;
  if (forces.size() < 2) return false;
  const ForcePoint& last = forces.back();
  const ForcePoint& before = forces[forces.size() - 2];
  const double before_ramp = before.enabled ? before.ramp : 0.0;
  return last.enabled && last.ramp > 0.0 && last.ramp >= before_ramp;
}

void Soak::wait_for_other_hand_forces_on() {
  const auto wait_end = now_ns() + 10'000'000'000ULL;
  auto full = [&] {
    std::lock_guard lk(obs_.mu);
    return other_hand_forces_on();
  };
  while (!full() && now_ns() < wait_end && !dead_)
    pause(0.02);
}

void Soak::note_stale_at_start(FaultRecord& f) {
  std::lock_guard lk(obs_.mu);
  f.stale_at_start = fobs().stale && !fobs().episodes.empty();
  fault_stale_since_ns_ = f.stale_at_start ? fobs().episodes.back().start_tick_ns : 0;
}

}  // namespace hapticd::soak::detail
