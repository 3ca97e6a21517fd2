// Two hands: what the hand a fault was not injected into did meanwhile (OtherHandRecord in
// soak.hpp), and the hand of each of the daemon's fault episodes, from its log.
#include <fstream>
#include <optional>
#include <thread>

#include "report_text.hpp"
#include "soak_run.hpp"

namespace hapticd::soak::detail {
using namespace std::chrono_literals;

namespace {

/// One line of the daemon's publish_faults ("fault 12 (left hand) stale_input: last good glove
/// to zero force 55.13 ms ..."): the episode's number (each hand's force stage numbers its own),
/// its hand's side, its reason and its last-good-to-zero time as logged.
struct EpisodeLine {
  std::uint64_t seq = 0;
  std::string side, reason, to_zero_ms;
};

std::optional<EpisodeLine> episode_line(const std::string& line) {
  for (std::size_t at = line.find("fault "); at != std::string::npos;
       at = line.find("fault ", at + 1)) {
    std::size_t p = at + 6;
    EpisodeLine e;
    const std::size_t digits = p;
    while (p < line.size() && line[p] >= '0' && line[p] <= '9') {
      e.seq = e.seq * 10 + static_cast<std::uint64_t>(line[p] - '0');
      ++p;
    }
    if (p == digits || line.compare(p, 2, " (") != 0) continue;
    for (const char* side : {"right", "left"}) {
      const std::string tail = std::string(side) + " hand) ";
      if (line.compare(p + 2, tail.size(), tail) != 0) continue;
      e.side = side;
      const std::size_t r = p + 2 + tail.size();
      const std::size_t colon = line.find(':', r);
      const std::size_t z = line.find("to zero force ", r);
      if (colon == std::string::npos || z == std::string::npos) return std::nullopt;
      e.reason = line.substr(r, colon - r);
      const std::size_t v = z + 14;
      e.to_zero_ms = line.substr(v, line.find(' ', v) - v);
      return e;
    }
  }
  return std::nullopt;
}

}  // namespace

unsigned Soak::episode_hands(const DaemonFault& d, double wait_s) {
  // As the daemon logs it (%.2f).
  const std::string ms = printf_text("%.2f", d.last_record_to_zero_ms);
  auto match = [&] {
    unsigned hands = 0;
    for (auto [it, end] = episode_log_.equal_range(d.seq); it != end; ++it) {
      if (it->second.reason == d.reason && it->second.to_zero_ms == ms)
        hands |= 1U << it->second.hand;
    }
    return hands;
  };
  const std::uint64_t end = now_ns() + static_cast<std::uint64_t>(wait_s * 1e9);
  for (;;) {
    if (const unsigned h = match(); h != 0) return h;
    // The lines the daemon wrote since the last look (it appends; a line may be cut mid-way).
    std::ifstream in(work_ / "hapticd.log", std::ios::binary);
    in.seekg(static_cast<std::streamoff>(log_offset_));
    std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    log_offset_ += chunk.size();
    log_partial_ += chunk;
    std::size_t from = 0;
    for (std::size_t nl = log_partial_.find('\n'); nl != std::string::npos;
         nl = log_partial_.find('\n', from)) {
      if (const auto e = episode_line(log_partial_.substr(from, nl - from))) {
        for (std::size_t i = 0; i < hands_.size(); ++i) {
          if (hands_[i].side == e->side) {
            episode_log_.emplace(e->seq,
                                 LoggedEpisode{static_cast<unsigned>(i), e->reason, e->to_zero_ms});
          }
        }
      }
      from = nl + 1;
    }
    log_partial_.erase(0, from);
    if (const unsigned h = match(); h != 0) return h;
    if (now_ns() >= end || dead_) return 0;
    std::this_thread::sleep_for(20ms);
  }
}

void Soak::judge_other_hand(FaultRecord& f, std::uint64_t start_ns, std::uint64_t end_ns) {
  if (hands_.size() != 2) return;
  const std::size_t oh = 1 - fh_;
  OtherHandRecord& r = f.other;
  r.judged = true;
  r.side = hands_[oh].side;
  const std::uint64_t window_end = end_ns + 100'000'000ULL;
  // The samples up to the window's end, best-effort over loopback, arrive within a few ms.
  while (now_ns() < window_end + 100'000'000ULL && !dead_)
    pause(0.02);
  std::uint64_t first_drop_tick = 0;
  {
    std::lock_guard lk(obs_.mu);
    const HandObservations& o = obs_.hand[oh];
    std::optional<std::uint64_t> prev;  // the sequence before, for the samples lost between
    for (const auto& h : o.hands) {
      if (h.tick_ns > window_end) break;
      if (h.tick_ns >= start_ns) {
        ++r.hand_states;
        if (h.stale) ++r.stale_states;
        if (prev && h.seq > *prev + 1) r.hand_states_lost += h.seq - *prev - 1;
      }
      prev = h.seq;
    }
    prev.reset();
    bool before = false;
    double prev_ramp = 0.0;
    for (const auto& p : o.forces) {
      if (p.tick_ns > window_end) break;
      const double ramp = p.enabled ? p.ramp : 0.0;
      if (p.tick_ns < start_ns) {
        // On, and not already going down (a stop begun before the injection is not its doing).
        r.forces_on_at_start = ramp > 0.0 && (!before || ramp >= prev_ramp);
        before = true;
      } else {
        ++r.force_commands;
        if (prev && p.seq > *prev + 1) r.force_commands_lost += p.seq - *prev - 1;
        // A ramp only goes down when the force stage stops or faults (ramping in it only grows,
        // active it stays 1): a drop, whatever the hand touches.
        if (ramp < prev_ramp) {
          ++r.forces_dropped;
          if (first_drop_tick == 0) first_drop_tick = p.tick_ns;
        }
        r.ramp_min = std::min(r.ramp_min, ramp);
      }
      prev = p.seq;
      prev_ramp = ramp;
    }
    if (!before) r.forces_on_at_start = false;
  }
  if (first_drop_tick != 0) {
    r.first_drop_ms = static_cast<double>(first_drop_tick - start_ns) * 1e-6;
  }
  // A drop that began with the other hand's own fault episode (its force stage latched on the
  // tick its ramp began: its glove, its devices, or the loop's overrun streak that latches both
  // hands' at once) is its own, not the faulted hand's: the daemon holds a hand's forces for the
  // other's fault (force.fault_zeroes = both) with no episode of the held hand's.
  if (r.forces_on_at_start && r.forces_dropped > 0) {
    constexpr std::uint64_t kBefore = 5'000'000, kAfter = 1'000'000;
    const std::uint64_t wait_end = now_ns() + 1'000'000'000ULL;
    while (r.own_episode == 0) {
      std::vector<DaemonFault> near;
      {
        std::lock_guard lk(obs_.mu);
        for (const auto& d : obs_.daemon_faults) {
          if (d.latch_ns + kBefore >= first_drop_tick && d.latch_ns <= first_drop_tick + kAfter)
            near.push_back(d);
        }
      }
      for (const auto& d : near) {
        if ((episode_hands(d, 0.5) & (1U << oh)) != 0) {
          r.own_episode = d.seq;
          r.own_reason = d.reason;
          break;
        }
      }
      if (r.own_episode != 0 || now_ns() >= wait_end || dead_) break;
      pause(0.05);
    }
  }
  // The verdict.
  auto fraction = [](std::uint64_t lost, std::uint64_t got) {
    return lost + got == 0 ? 1.0 : static_cast<double>(lost) / static_cast<double>(lost + got);
  };
  const double hand_lost = fraction(r.hand_states_lost, r.hand_states);
  const double force_lost = fraction(r.force_commands_lost, r.force_commands);
  SideReport& s = report_.sides[oh];
  ++s.as_other;
  s.max_hand_state_lost_fraction = std::max(s.max_hand_state_lost_fraction, hand_lost);
  s.max_force_lost_fraction = std::max(s.max_force_lost_fraction, force_lost);
  r.note = printf_text(
      "%s: %llu hand states (%llu lost, %llu stale), %llu force commands (%llu lost), %s, ramp min "
      "%.2f",
      r.side.c_str(), ull(r.hand_states), ull(r.hand_states_lost), ull(r.stale_states),
      ull(r.force_commands), ull(r.force_commands_lost),
      r.forces_on_at_start ? "forces on before" : "forces off before (not judged)", r.ramp_min);
  if (hand_lost > opt_.max_gap_fraction || force_lost > opt_.max_gap_fraction) {
    r.ok = false;
    ++s.flow_failures;
    add_note(r.note, "its samples stopped or more than " +
                         std::to_string(opt_.max_gap_fraction * 100) + " % were lost");
  }
  if (r.stale_states > 0) {
    r.ok = false;
    ++s.stale_during;
    add_note(r.note, "it went stale");
  }
  if (r.forces_on_at_start) ++s.forces_judged;
  if (r.forces_on_at_start && r.forces_dropped > 0) {
    if (r.own_episode != 0) {
      ++s.own_episodes;
      add_note(r.note, "its forces dropped with its own fault episode " +
                           std::to_string(r.own_episode) + " (" + r.own_reason +
                           "; reported, not judged)");
    } else {
      r.ok = false;
      ++s.forces_dropped;
      add_note(r.note, printf_text("its forces dropped %.1f ms after the injection (%llu samples "
                                   "with the ramp going down, ramp min %.2f) with no fault "
                                   "episode of its own",
                                   r.first_drop_ms, ull(r.forces_dropped), r.ramp_min));
    }
  }
}

}  // namespace hapticd::soak::detail
