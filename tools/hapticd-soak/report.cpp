// The soak's report: a text summary for people and one JSON object (--json) for scripts and the
// ctest that asserts on it.
#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "hapticd/common/text.hpp"
#include "report_text.hpp"
#include "soak.hpp"

namespace hapticd::soak {
namespace {

using Json = nlohmann::ordered_json;

/// A finite number to six significant digits (as the report always gave them: a force of
/// 8.8000000000000007 N against a limit of 8.8 N is the limit), or null.
Json num(double v) {
  if (!std::isfinite(v)) return nullptr;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return common::parse_double(buf).value_or(v);
}

double max_recovery_s(const SoakReport& r) {
  double m = 0.0;
  for (const auto& f : r.faults)
    m = std::max(m, f.recovery_s);
  return m;
}

Json snapshot_json(const ProcessSnapshot& s) {
  return Json{{"valid", s.valid}, {"rss_kib", s.rss_kib}, {"fds", s.fds}, {"threads", s.threads}};
}

}  // namespace

std::string printf_text(const char* fmt, ...) {
  std::va_list args;
  va_start(args, fmt);
  std::va_list again;
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, fmt, args);
  va_end(args);
  std::string text(n > 0 ? static_cast<std::size_t>(n) : 0, '\0');
  if (n > 0) std::vsnprintf(text.data(), text.size() + 1, fmt, again);
  va_end(again);
  return text;
}

std::string format_json(const SoakReport& r) {
  Json o;
  o["ok"] = r.ok();
  o["started_utc"] = r.started_utc;
  o["duration_s"] = num(r.options.duration_s);
  o["ran_s"] = num(r.ran_s);
  o["seed"] = r.options.seed;
  o["domain_id"] = r.options.domain_id;
  o["force_via"] = r.options.force_via;
  const bool two = r.options.hands == 2;
  if (two) {
    o["hands"] = r.options.hands;
    o["fault_zeroes"] = r.options.fault_zeroes;
  }
  o["daemon"] = Json{{"started", r.daemon_started},
                     {"crashed", r.crashed},
                     {"exit_status", r.exit_status},
                     {"stop_s", num(r.stop_s)},
                     {"hangs", r.hangs},
                     {"longest_silence_s", num(r.longest_silence_s)}};
  Json faults = Json::array();
  for (const auto& f : r.faults) {
    Json j{{"kind", f.kind},
           {"at_s", num(f.at_s)},
           {"detail", num(f.detail)},
           {"recovered", f.recovered},
           {"recovery_s", num(f.recovery_s)},
           {"stale_seen", f.stale_seen},
           {"detect_s", num(f.detect_s)},
           {"stale_at_start", f.stale_at_start}};
    if (f.kind == "force_device_fault") {
      j["force_before_n"] = num(f.force_before_n);
      j["to_zero_s"] = num(f.to_zero_s);
    }
    if (f.last_record_to_zero_ms >= 0.0) {
      j["last_record_to_zero_ms"] = num(f.last_record_to_zero_ms);
      j["last_record_bound_ms"] = num(f.last_record_bound_ms);
      j["latch_to_zero_ms"] = num(f.latch_to_zero_ms);
      j["daemon_event"] = f.daemon_event;
      j["daemon_reason"] = f.daemon_reason;
    }
    if (f.dds_last_record_to_zero_ms >= 0.0) {
      j["dds_last_record_to_zero_ms"] = num(f.dds_last_record_to_zero_ms);
    }
    j["ok"] = f.ok;
    j["note"] = f.note;
    if (two) {
      j["side"] = f.side;
      const OtherHandRecord& h = f.other;
      j["other_hand"] = Json{{"judged", h.judged},
                             {"side", h.side},
                             {"hand_states", h.hand_states},
                             {"hand_states_lost", h.hand_states_lost},
                             {"stale_states", h.stale_states},
                             {"force_commands", h.force_commands},
                             {"force_commands_lost", h.force_commands_lost},
                             {"forces_on_at_start", h.forces_on_at_start},
                             {"forces_dropped", h.forces_dropped},
                             {"ramp_min", num(h.ramp_min)},
                             {"first_drop_ms", num(h.first_drop_ms)},
                             {"own_episode", h.own_episode},
                             {"own_reason", h.own_reason},
                             {"ok", h.ok},
                             {"note", h.note}};
    }
    faults.push_back(std::move(j));
  }
  o["faults"] = std::move(faults);
  o["recovery"] = Json{{"faults", r.faults.size()},
                       {"max_s", num(max_recovery_s(r))},
                       {"goal_s", num(r.options.recovery_goal_s)}};
  o["stale_to_zero"] = Json{{"episodes", r.stale_episodes},
                            {"with_force", r.stale_with_force},
                            {"max_s", num(r.stale_to_zero_max_s)},
                            {"p50_s", num(r.stale_to_zero_p50_s)},
                            {"goal_s", num(r.options.stale_to_zero_goal_s)},
                            {"never_zero", r.forced_while_stale}};
  o["force"] = Json{{"samples", r.force_samples},
                    {"nonzero", r.nonzero_force_samples},
                    {"over_limit", r.force_over_limit},
                    {"max_wrist_n", num(r.max_wrist_force_n)},
                    {"wrist_limit_n", num(r.wrist_limit_n)},
                    {"max_finger_n", num(r.max_finger_tension_n)},
                    {"finger_limit_n", num(r.finger_limit_n)}};
  o["device_faults"] = Json{{"injected", r.device_faults},
                            {"with_force", r.device_faults_with_force},
                            {"to_zero_max_s", num(r.device_fault_to_zero_max_s)}};
  o["last_record_to_zero"] = Json{{"faults", r.last_record_to_zero_count},
                                  {"source", "daemon"},
                                  {"glove_detection_ms", num(r.glove_detection_ms)},
                                  {"over_bound", r.last_record_over_bound},
                                  {"events_missing", r.events_missing}};
  o["last_record_to_zero_ms_max"] = num(r.last_record_to_zero_ms_max);
  o["dds_last_record_to_zero"] = Json{{"faults", r.dds_last_record_to_zero_count},
                                      {"max_ms", num(r.dds_last_record_to_zero_ms_max)},
                                      {"over_bound", r.dds_last_record_over_bound}};
  o["dds_last_record_to_zero_ms_max"] = num(r.dds_last_record_to_zero_ms_max);
  o["daemon_fault_events"] =
      Json{{"events", r.daemon_fault_events},
           {"over_bound", r.daemon_events_over_bound},
           {"over_bound_with_force", r.daemon_events_over_bound_with_force},
           {"last_record_to_zero_ms_max", num(r.daemon_events_last_record_to_zero_ms_max)},
           {"dropped", r.daemon_events_dropped}};
  o["nan_samples"] = r.nan_samples;
  Json topics = Json::object();
  for (const auto& t : r.topics) {
    topics[t.name] = Json{{"received", t.received},
                          {"gaps", t.gaps},
                          {"lost", t.lost},
                          {"out_of_order", t.out_of_order}};
  }
  o["topics"] = std::move(topics);
  if (two) {
    Json sides = Json::object();
    for (const auto& sr : r.sides) {
      sides[sr.side] = Json{{"faults", sr.faults},
                            {"faults_failed", sr.faults_failed},
                            {"as_other", sr.as_other},
                            {"forces_judged", sr.forces_judged},
                            {"forces_dropped", sr.forces_dropped},
                            {"own_episodes", sr.own_episodes},
                            {"stale_during", sr.stale_during},
                            {"flow_failures", sr.flow_failures},
                            {"max_hand_state_lost_fraction", num(sr.max_hand_state_lost_fraction)},
                            {"max_force_lost_fraction", num(sr.max_force_lost_fraction)},
                            {"force_samples", sr.force_samples},
                            {"nonzero_force_samples", sr.nonzero_force_samples},
                            {"stale_episodes", sr.stale_episodes}};
    }
    o["sides"] = std::move(sides);
  }
  o["loop"] = Json{{"ticks_total", r.ticks_total},
                   {"overruns_total", r.overruns_total},
                   {"publish_drops", r.publish_drops},
                   {"wakeup_p99_max_us", num(r.wakeup_p99_max_us)},
                   {"wakeup_max_us", num(r.wakeup_max_us)}};
  o["process"] = Json{{"start", snapshot_json(r.start)}, {"end", snapshot_json(r.end)}};
  o["failures"] = r.failures;
  o["notes"] = r.notes;
  return o.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n";
}

std::string format_text(const SoakReport& r) {
  std::string o;
  o += printf_text(
      "hapticd-soak: %s, %.0f s (of %.0f), seed %llu, DDS domain %u, force devices via "
      "%s\n",
      r.started_utc.c_str(), r.ran_s, r.options.duration_s, ull(r.options.seed),
      r.options.domain_id, r.options.force_via.c_str());
  o += printf_text(
      "daemon: %s, exit status %d, SIGTERM to exit %.3f s, hangs %llu (longest "
      "silence %.3f s)\n",
      r.crashed ? "CRASHED" : "no crash", r.exit_status, r.stop_s, ull(r.hangs),
      r.longest_silence_s);
  const bool two = r.options.hands == 2;
  if (two) {
    o += printf_text(
        "two hands (config/hapticd-sim-2hands.ini), force.fault_zeroes = %s: each fault "
        "into one hand, the other checked unaffected\n",
        r.options.fault_zeroes.c_str());
  }
  o += "faults:\n";
  for (const auto& f : r.faults) {
    if (two) {
      o += printf_text("  %7.2f s  %-27s %-5s %-4s recovery %7.1f ms  stale %-3s %s\n", f.at_s,
                       f.kind.c_str(), f.side.c_str(), f.ok ? "ok" : "FAIL", f.recovery_s * 1e3,
                       f.stale_seen ? "yes" : "no", f.note.c_str());
      o += printf_text("             other hand %-4s %s\n", f.other.ok ? "ok" : "FAIL",
                       f.other.note.c_str());
    } else {
      o += printf_text("  %7.2f s  %-27s %-4s recovery %7.1f ms  stale %-3s %s\n", f.at_s,
                       f.kind.c_str(), f.ok ? "ok" : "FAIL", f.recovery_s * 1e3,
                       f.stale_seen ? "yes" : "no", f.note.c_str());
    }
  }
  for (const auto& sr : r.sides) {
    o += printf_text(
        "%s hand: %llu faults into it (%llu failed); through %llu into the other hand: forces "
        "judged %llu, dropped %llu, own episodes %llu (reported), stale %llu, flow failures "
        "%llu, most lost %.1f %% hand states, %.1f %% force commands; %llu force samples "
        "(%llu nonzero)\n",
        sr.side.c_str(), ull(sr.faults), ull(sr.faults_failed), ull(sr.as_other),
        ull(sr.forces_judged), ull(sr.forces_dropped), ull(sr.own_episodes), ull(sr.stale_during),
        ull(sr.flow_failures), sr.max_hand_state_lost_fraction * 100,
        sr.max_force_lost_fraction * 100, ull(sr.force_samples), ull(sr.nonzero_force_samples));
  }
  o += printf_text("recovery: %zu faults, max %.1f ms (goal %.0f ms)\n", r.faults.size(),
                   max_recovery_s(r) * 1e3, r.options.recovery_goal_s * 1e3);
  o += printf_text(
      "stale -> zero force: %llu episodes, %llu with force present, max %.2f ms, p50 "
      "%.2f ms (goal %.0f ms)\n",
      ull(r.stale_episodes), ull(r.stale_with_force), r.stale_to_zero_max_s * 1e3,
      r.stale_to_zero_p50_s * 1e3, r.options.stale_to_zero_goal_s * 1e3);
  o += printf_text(
      "force: %llu samples (%llu nonzero), %llu above the profile, max wrist %.3f N "
      "(limit %.1f), max finger %.3f N (limit %.1f); NaN samples %llu\n",
      ull(r.force_samples), ull(r.nonzero_force_samples), ull(r.force_over_limit),
      r.max_wrist_force_n, r.wrist_limit_n, r.max_finger_tension_n, r.finger_limit_n,
      ull(r.nan_samples));
  o += printf_text(
      "force-device faults: %llu injected, %llu with force present, force to zero "
      "max %.2f ms\n",
      ull(r.device_faults), ull(r.device_faults_with_force), r.device_fault_to_zero_max_s * 1e3);
  o += printf_text(
      "last good sample -> zero force, by the daemon (hapticd/fault): %llu faults, max "
      "%.2f ms (bound: glove %.0f ms detection + 10 ms, device 10 ms%s), %llu over, "
      "%llu without an event\n",
      ull(r.last_record_to_zero_count), r.last_record_to_zero_ms_max, r.glove_detection_ms,
      devices_behind_bridges(r.options.force_via)
          ? ", a wrist error through a bridge + the link's detection time"
          : "",
      ull(r.last_record_over_bound), ull(r.events_missing));
  o += printf_text(
      "  cross-check from the soak's own samples: %llu faults with force present, max "
      "%.1f ms, %llu over (a lost sample lengthens it)\n",
      ull(r.dds_last_record_to_zero_count), r.dds_last_record_to_zero_ms_max,
      ull(r.dds_last_record_over_bound));
  o += printf_text(
      "  every fault episode the daemon timed: %llu, max %.2f ms from its last good "
      "input, %llu over their bound (%llu with force present; reported only), %llu "
      "unreported\n",
      ull(r.daemon_fault_events), r.daemon_events_last_record_to_zero_ms_max,
      ull(r.daemon_events_over_bound), ull(r.daemon_events_over_bound_with_force),
      ull(r.daemon_events_dropped));
  for (const auto& t : r.topics) {
    o += printf_text("topic %-22s received %9llu  gaps %6llu  lost %7llu\n", t.name.c_str(),
                     ull(t.received), ull(t.gaps), ull(t.lost));
  }
  o += printf_text(
      "loop: %llu ticks, %llu overruns, %llu publish drops, worst wake-up p99 %.1f us, "
      "longest wake-up %.1f us\n",
      ull(r.ticks_total), ull(r.overruns_total), ull(r.publish_drops), r.wakeup_p99_max_us,
      r.wakeup_max_us);
  o += printf_text("process: RSS %llu -> %llu KiB, fds %d -> %d, threads %d -> %d\n",
                   ull(r.start.rss_kib), ull(r.end.rss_kib), r.start.fds, r.end.fds,
                   r.start.threads, r.end.threads);
  for (const auto& n : r.notes)
    o += "note: " + n + "\n";
  for (const auto& f : r.failures)
    o += "FAIL: " + f + "\n";
  o += r.ok() ? "soak: PASS\n" : "soak: FAIL\n";
  return o;
}

}  // namespace hapticd::soak
