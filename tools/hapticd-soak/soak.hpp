// hapticd-soak: the daemon under load and faults. Starts hapticd on the simulated devices (the
// glove is a simulated CyberGlove on a pty, so the real serial driver runs), subscribes to it over
// loopback DDS as an ordinary client, injects faults on a seeded schedule and checks throughout.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "hapticd/tools/domain_claim.hpp"

namespace hapticd::soak {

struct SoakOptions {
  double duration_s = 60.0;
  std::uint64_t seed = 1;
  std::string hapticd_path;  ///< the daemon executable
  std::string config_dir;    ///< the shipped config/ folder (hapticd-sim.ini and what it names)
  std::string work_dir;      ///< empty: a fresh folder under /tmp, removed at the end
  bool keep_work_dir = false;
  std::uint32_t domain_id = 0;  ///< 0: one in 220..229 from the process id
  double fault_gap_s = 2.0;     ///< mean quiet time between two faults
  double recovery_goal_s = 1.0;
  double stale_to_zero_goal_s = 0.010;
  double stop_goal_s = 1.0;  ///< SIGTERM to exit
  double max_rss_growth_mib = 16.0;
  double max_gap_fraction = 0.05;  ///< hand_state samples lost between daemon and us
  /// A sanitizer build's timing is not the product's: added to the bound each fault's last good
  /// input to zero force is judged by (the daemon's own timing; 0: the bound as shipped).
  double fault_bound_slack_s = 0.0;
  double hang_s = 1.0;  ///< a hand_state silence longer than this is a hang
  bool verbose = false;
  /// Where the daemon's force devices are: "sim", the `sim` plug-in in its process; "udp", the
  /// `udp` plug-in to one hapticd-force-bridge per device (serving the `sim` plug-in) on
  /// loopback, and force_device_fault then kills a bridge, stops its replies (SIGSTOP) or faults
  /// its device (SIGUSR1); "udp-netns", the same with the bridges in a network namespace of the
  /// soak's own and the daemon and the soak's DDS in a second one, joined by a veth pair
  /// (tools/netns.hpp: no traffic leaves the two namespaces).
  std::string force_via = "sim";
  std::string bridge_path;  ///< hapticd-force-bridge; empty: next to the daemon executable
  /// force_via udp: watchdog_periods of the plug-in and of the bridges (10 as shipped; a loaded
  /// machine that starves the servo for longer trips them without a fault).
  std::uint32_t udp_watchdog_periods = 10;
  std::vector<std::string> kinds;  ///< the fault kinds injected; empty: every kind
  /// 1: config/hapticd-sim.ini, one glove. 2: config/hapticd-sim-2hands.ini, a right and a left
  /// glove, each hand's topics keyed by its side; each fault goes into one hand (chosen per fault
  /// from the seed) and the other hand is checked unaffected (OtherHandRecord).
  int hands = 1;
  /// hands 2: force.fault_zeroes of the daemon's config: "own" (a fault zeroes only its hand's
  /// forces, what the other-hand check expects) or "both" (the daemon's default; then the
  /// other hand's forces drop with every fault, and the soak must fail on it).
  std::string fault_zeroes = "own";
};

/// Two hands: what the hand a fault was NOT injected into did meanwhile, from the injection to
/// the faulted hand's recovery (its first fresh state) + 100 ms. Unaffected means: its
/// hand_state kept arriving (at least one sample, no more lost than max_gap_fraction), none of
/// them stale, and its force_command kept arriving (the same bound) and, when its forces were on
/// as the fault came (enabled, ramp > 0, not already going down), no sample's ramp went down: a
/// force stage's ramp falls only when it stops or faults (ramping in it grows, active it stays
/// 1), so this holds whatever the hand touches; the daemon's hold of a hand for the other's
/// fault (force.fault_zeroes = both) ramps it down. A drop that began with a fault episode of
/// the other hand's own (its force stage latched it, within 5 ms before to 1 ms after the first
/// lower ramp, by the daemon's log, which names the hand of each episode) is its own fault,
/// reported and not judged: an overrun streak on a loaded machine latches both hands' at once.
struct OtherHandRecord {
  bool judged = false;  ///< two hands: this record holds
  std::string side;     ///< the other hand
  std::uint64_t hand_states = 0, hand_states_lost = 0, stale_states = 0;
  std::uint64_t force_commands = 0, force_commands_lost = 0;
  bool forces_on_at_start = false;   ///< enabled, ramp > 0 and not going down as the fault came
  std::uint64_t forces_dropped = 0;  ///< samples whose ramp went down (disabled: ramp 0)
  double ramp_min = 1.0;
  double first_drop_ms = -1.0;    ///< from the injection to the first such sample's tick
  std::uint64_t own_episode = 0;  ///< its own fault episode the drop began with (0: none)
  std::string own_reason;         ///< that episode's reason
  bool ok = true;
  std::string note;  ///< why not ok, or what was observed
};

/// One injected fault and what followed.
struct FaultRecord {
  std::string kind;
  double at_s = 0.0;             ///< since the soak started
  double detail = 0.0;           ///< hold time (s), bytes, subscribers: per kind
  bool recovered = false;        ///< a fresh, non-stale, calibrated hand state followed
  double recovery_s = -1.0;      ///< from the end of the fault to that state
  bool stale_seen = false;       ///< the daemon marked the hand stale meanwhile
  double detect_s = -1.0;        ///< fault start to the first stale tick (< 0: stale before)
  bool stale_at_start = false;   ///< the hand was already stale when the fault was injected
  double force_before_n = -1.0;  ///< force_device_fault: force just before it went stale
  double to_zero_s = -1.0;       ///< force_device_fault: first stale tick to the first zero force
  /// glove_stall, glove_unplug, force_device_fault: the daemon's own timing of the fault episode
  /// it latched (its hapticd/fault event, number daemon_event; 0: none arrived): from the last
  /// good input (glove record, wrist sample, or for a finger device the fault's time zero) to
  /// the first all-zero force command (ms; < 0: no event), its bound (detection time + 10 ms),
  /// the latch-to-zero time and the daemon's reason.
  double last_record_to_zero_ms = -1.0;
  double last_record_bound_ms = -1.0;
  double latch_to_zero_ms = -1.0;
  std::uint64_t daemon_event = 0;
  std::string daemon_reason;
  /// The soak's own cross-check of the same interval from its best-effort samples (the last
  /// hand state's record before the zero, the first zero force command it received; for a
  /// device, its last good tick), when a force was present before the fault (ms; < 0: not
  /// measured). A lost sample moves an end: reported, not a verdict.
  double dds_last_record_to_zero_ms = -1.0;
  bool ok = true;    ///< the per-kind expectation held
  std::string note;  ///< why not ok, or what was observed
  std::string side;  ///< two hands: the hand it was injected into ("right", "left"); else ""
  OtherHandRecord other;
};

/// Two hands: one hand's figures over the run.
struct SideReport {
  std::string side;
  std::uint64_t faults = 0;          ///< injected into this hand
  std::uint64_t faults_failed = 0;   ///< of which failed (the faulted hand's checks)
  std::uint64_t as_other = 0;        ///< faults into the other hand, this one judged unaffected
  std::uint64_t forces_judged = 0;   ///< of those, with its forces on as the fault came
  std::uint64_t forces_dropped = 0;  ///< faults during which its forces dropped (a failure)
  std::uint64_t own_episodes = 0;    ///< drops that began with its own fault episode (reported)
  std::uint64_t stale_during = 0;    ///< faults during which it went stale (a failure)
  std::uint64_t flow_failures = 0;   ///< faults during which its samples stopped or were lost
  double max_hand_state_lost_fraction = 0.0;
  double max_force_lost_fraction = 0.0;
  std::uint64_t force_samples = 0, nonzero_force_samples = 0;
  std::uint64_t stale_episodes = 0;
};

/// Per topic, what the soak's own reader saw.
struct TopicReport {
  std::string name;
  std::uint64_t received = 0;
  std::uint64_t gaps = 0;  ///< times the sequence jumped forward
  std::uint64_t lost = 0;  ///< samples missing in those jumps
  std::uint64_t out_of_order = 0;
};

struct ProcessSnapshot {
  std::uint64_t rss_kib = 0;
  int threads = 0;
  int fds = 0;
  bool valid = false;
};

/// One figure from several snapshots of a process taken over a second or so: the fewest threads
/// and descriptors seen (a leak stays open in every one; a file open for a moment, such as the
/// daemon's status file being rewritten each diagnostics period, is gone from some), the last
/// resident size. Valid when every snapshot is; none: not valid.
[[nodiscard]] ProcessSnapshot settled(const std::vector<ProcessSnapshot>& snapshots);

struct SoakReport {
  SoakOptions options;
  std::string started_utc;
  double ran_s = 0.0;
  bool daemon_started = false;
  bool crashed = false;     ///< the daemon died before we stopped it
  int exit_status = -1;     ///< after SIGTERM (0 = clean)
  double stop_s = -1.0;     ///< SIGTERM to exit
  std::uint64_t hangs = 0;  ///< times no hand state arrived for over 1 s
  double longest_silence_s = 0.0;
  std::vector<FaultRecord> faults;
  // Stale -> zero force, per stale episode with force present before it.
  std::uint64_t stale_episodes = 0;
  std::uint64_t stale_with_force = 0;
  double stale_to_zero_max_s = 0.0;
  double stale_to_zero_p50_s = 0.0;
  // Safety.
  std::uint64_t force_samples = 0;
  std::uint64_t force_over_limit = 0;
  std::uint64_t nan_samples = 0;
  std::uint64_t forced_while_stale = 0;  ///< nonzero force after the ramp bound while stale
  double max_wrist_force_n = 0.0;
  double max_finger_tension_n = 0.0;
  double wrist_limit_n = 0.0;
  double finger_limit_n = 0.0;
  std::uint64_t nonzero_force_samples = 0;
  std::uint64_t device_faults = 0;             ///< force_device_fault injections
  std::uint64_t device_faults_with_force = 0;  ///< of which with force present before
  double device_fault_to_zero_max_s = 0.0;
  // Last good input -> zero force, per glove silence and device fault, from the daemon's own
  // hapticd/fault events (the verdict), and from the soak's samples (the cross-check).
  std::uint64_t last_record_to_zero_count = 0;  ///< injected faults with the daemon's event
  double last_record_to_zero_ms_max = 0.0;
  double glove_detection_ms = 0.0;  ///< force_control.ini [fault] stale_input_s
  std::uint64_t last_record_over_bound = 0;
  std::uint64_t events_missing = 0;  ///< faults with force present but no daemon event
  std::uint64_t dds_last_record_to_zero_count = 0;
  double dds_last_record_to_zero_ms_max = 0.0;
  std::uint64_t dds_last_record_over_bound = 0;
  // Every hapticd/fault event of the run (injected or not: load, overruns), by the daemon.
  // Reported, not judged: on a loaded machine without real-time scheduling an overrun streak or
  // a stale glove from a starved servo can miss its bound (the servo did not run); the verdict
  // is on the injected faults above.
  std::uint64_t daemon_fault_events = 0;
  std::uint64_t daemon_events_over_bound = 0;
  std::uint64_t daemon_events_over_bound_with_force = 0;
  double daemon_events_last_record_to_zero_ms_max = 0.0;
  std::uint64_t daemon_events_dropped = 0;  ///< episodes the daemon's servo ring lost
  std::vector<TopicReport> topics;
  std::vector<SideReport> sides;  ///< two hands: right, left; one hand: empty
  // Loop.
  std::uint64_t ticks_total = 0;
  std::uint64_t overruns_total = 0;
  std::uint64_t publish_drops = 0;
  double wakeup_p99_max_us = 0.0;
  double wakeup_max_us = 0.0;  ///< the longest wake-up latency any diagnostics window saw
  // Process.
  ProcessSnapshot start, end;
  std::vector<std::string> failures;
  std::vector<std::string> notes;
  [[nodiscard]] bool ok() const noexcept { return failures.empty(); }
};

/// The soak's DDS domains: 220..229.
inline constexpr std::uint32_t kFirstSoakDomain = 220;
inline constexpr std::uint32_t kSoakDomainCount = 10;

/// The soak domain this process tries first: one of the ten from its process id.
std::uint32_t pid_soak_domain();

/// Claims the first soak domain from `first` (cycling through them) that no other soak or test
/// holds (tools::DomainClaim, an flock kept while the claim lives) and on which no hapticd
/// publishes: two soaks (or a soak and soak_test) on one domain would read each other's daemons,
/// and the pid-derived default collides one time in ten. A daemon is there when its latched
/// status or a hand state arrives within a second. When all ten are taken or busy, returns
/// `first`, not held. `dds_xml` is the Cyclone configuration (loopback).
tools::DomainClaim unused_domain(std::uint32_t first, const std::string& dds_xml);

/// force_via udp or udp-netns: the force devices behind bridges (force::DeviceLink::kUdp).
[[nodiscard]] bool devices_behind_bridges(const std::string& force_via) noexcept;

/// The bound (ms) the soak judges a fault episode of the daemon's against (its hapticd/fault
/// event, reason `reason`, its own bound `daemon_bound_ms`): for a device error, the bound of
/// force::device_fault_bound_ns where the devices are (force_via sim: in the daemon's process;
/// udp, udp-netns: behind a bridge of period `bridge_period_ns`, the wrist's detection bounded by
/// `wrist_stale_ns`); for the others, and never below it, the daemon's own (its reason's
/// detection time is in it: stale_input, stale_wrist).
[[nodiscard]] double judged_bound_ms(const std::string& force_via, const std::string& reason,
                                     double daemon_bound_ms, std::uint64_t bridge_period_ns,
                                     std::uint64_t wrist_stale_ns);

/// Whether a fault episode the daemon timed is over the bound the soak judges it by: from its last
/// good input to zero force `daemon_ms` (`zeroed` false: the force never reached zero), against
/// `judged_ms` (judged_bound_ms) plus `slack_ms` (a sanitizer build's; 0 as shipped). Where the
/// judged bound is the daemon's own `daemon_bound_ms`, the daemon's own verdict `daemon_within`
/// counts too, unless a slack is given: then its time against its bound plus the slack.
[[nodiscard]] bool over_the_bound(double daemon_ms, bool zeroed, double daemon_bound_ms,
                                  bool daemon_within, double judged_ms, double slack_ms) noexcept;

/// The soak cannot run here at all (force_via udp-netns where no network namespace can be made:
/// no CAP_NET_ADMIN, no iproute2); hapticd-soak exits 77 with the reason.
class Unavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// hapticd-soak's exit status for Unavailable (automake's "skipped").
inline constexpr int kExitUnavailable = 77;

/// Runs one soak; never throws for a daemon failure (that is a failed check in the report); throws
/// Unavailable as above, and std::runtime_error only when the soak itself cannot be set up (no
/// daemon executable, ...).
SoakReport run_soak(const SoakOptions& options);

std::string format_text(const SoakReport& r);
std::string format_json(const SoakReport& r);

}  // namespace hapticd::soak
