// The soak's run (internal to hapticd_soak_core): set-up and tear-down (soak.cpp), the
// measurements after each fault (measurements.cpp) and the faults, one handler each in a table
// (faults.cpp).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/tools/netns.hpp"
#include "hapticd/tools/process.hpp"
#include "soak.hpp"
#include "subscribers.hpp"

namespace hapticd::soak::detail {

/// force_via udp: how long a bridge's device stays faulted after its SIGUSR1.
inline constexpr unsigned kBridgeDeviceFaultMs = 250;

/// The value at quantile `q` (0..1, nearest rank) of `v`; 0 when empty.
double percentile(std::vector<double> v, double q);

/// Appends `text` to a fault's note, after "; " when there is one already.
void add_note(FaultRecord& f, const std::string& text);
void add_note(std::string& note, const std::string& text);

class Soak {
 public:
  /// `net`: force_via udp-netns, the namespace pair (made by run_soak), else null.
  Soak(const SoakOptions& o, std::unique_ptr<tools::NetnsPair> net)
      : net_(std::move(net)), opt_(o), rng_(o.seed) {
    report_.options = o;
  }
  SoakReport run();

 private:
  /// One kind of fault: its name in the report and what injects it and checks what followed.
  /// `start_ns` is the injection time the generic part took (a handler that first waits for a
  /// force takes its own).
  struct FaultKind {
    std::string_view name;
    void (Soak::*inject)(FaultRecord& f, std::uint64_t start_ns);
  };
  /// Every kind, in the order the schedule shuffles (with the seed: the order is part of it).
  static const std::array<FaultKind, 9> kFaultKinds;

  void set_up();
  bool wait_running();
  void fault(const FaultKind& kind);
  void glove_unplug(FaultRecord& f, std::uint64_t start_ns);
  void glove_garbage(FaultRecord& f, std::uint64_t start_ns);
  void glove_dropped_bytes(FaultRecord& f, std::uint64_t start_ns);
  void glove_stall(FaultRecord& f, std::uint64_t start_ns);
  void subscriber_burst(FaultRecord& f, std::uint64_t start_ns);
  void sighup_corrupt_calibration(FaultRecord& f, std::uint64_t start_ns);
  void calibration_replaced(FaultRecord& f, std::uint64_t start_ns);
  void slow_subscriber(FaultRecord& f, std::uint64_t start_ns);
  void force_device_fault(FaultRecord& f, std::uint64_t start_ns);
  /// force_device_fault through a bridge (force_via udp): kills it (and starts a new one on the
  /// same port), stops its replies (SIGSTOP, SIGCONT) or faults its device (SIGUSR1), by turns.
  /// Returns false (with the note) when the bridge could not be restarted.
  bool bridge_fault(FaultRecord& f, std::size_t device);
  /// The current device fault's kind through a bridge: 0 killed, 1 stopped, 2 device faulted.
  /// The devices alternate and the kinds cycle by threes, so three faults hold every kind and
  /// six every kind on both devices.
  [[nodiscard]] std::uint64_t bridge_fault_kind() const noexcept {
    return (device_fault_count_ - 1) % 3;
  }
  /// Starts the bridge of `device` (0 wrist, 1 fingers) on 127.0.0.1:port (0: a free one) and
  /// waits for its port; throws naming its log when it does not come up.
  void start_bridge(std::size_t device, std::uint16_t port);
  /// The bridges' address: 127.0.0.1, or (udp-netns) the bridges' end of the veth.
  [[nodiscard]] std::string bridge_host() const;
  /// A uniform draw in [a, b) from the seeded generator.
  double uniform(double a, double b);
  /// Waits for a force (wait_for_force), then starts the fault anew: its time and stale state.
  std::uint64_t start_with_force(FaultRecord& f);
  /// The end of a glove silence (unplug, stall): recovery, last record to zero, stale seen.
  void finish_glove_silence(FaultRecord& f, std::uint64_t start_ns, std::uint64_t end_ns,
                            const char* never_stale);

  void finish_fault(FaultRecord& f, std::uint64_t start_ns, std::uint64_t end_ns,
                    double wait_s = 3.0);
  void evaluate_stale_episodes();
  void evaluate_stale_episodes(HandObservations& o);  // obs_.mu held
  /// Whether the hand is stale as a fault is injected, and since when (fault_stale_since_ns_).
  void note_stale_at_start(FaultRecord& f);
  std::uint64_t fault_stale_since_ns_ = 0;
  void measure_fault_to_zero(FaultRecord& f, std::uint64_t start_ns);
  /// The daemon's hapticd/fault event for the fault injected at `start_ns` (its first episode
  /// latched after it, or zeroed after it): last good input to zero force against the event's
  /// bound; a fault with a force present before it and no event within 3 s fails. Beside it, the
  /// soak's cross-check from its own samples (glove: the record in use at the zero; device: the
  /// last fresh tick before it went stale) against detection_ms + 10 ms, reported only.
  void measure_last_record_to_zero(FaultRecord& f, std::uint64_t start_ns, bool glove,
                                   double detection_ms);
  /// Waits (up to 10 s) until a force is rendered, so that a fault has a force to zero (two
  /// hands: on the faulted hand, and the other hand's forces on, other_hand_forces_on).
  void wait_for_force();
  /// Two hands: the other hand's last force command had its forces on (enabled, ramp > 0), so
  /// that a drop during the fault can be seen (obs_.mu held); one hand: true.
  [[nodiscard]] bool other_hand_forces_on() const;
  /// Two hands: waits (up to 10 s) for other_hand_forces_on: the loop's own faults (an overrun
  /// streak on a loaded machine latches both hands' and re-arms them) leave its forces off now and
  /// then.
  void wait_for_other_hand_forces_on();
  /// Two hands: the other hand over the fault `f` injected at `start_ns`, to `end_ns`
  /// (OtherHandRecord); waits until its samples up to `end_ns` can have arrived.
  void judge_other_hand(FaultRecord& f, std::uint64_t start_ns, std::uint64_t end_ns);
  /// Two hands: the hands (bit i: hands_[i]) whose force stage latched the daemon's fault
  /// episode `d`, from the daemon's log ("fault N (left hand) REASON: ... to zero force X ms":
  /// each hand numbers its own episodes and the wire type names no hand, so the number, the
  /// reason and the time together name it; an overrun streak latches both at once, alike),
  /// waiting up to `wait_s` for its line; 0 when the log does not say.
  unsigned episode_hands(const DaemonFault& d, double wait_s);
  struct LoggedEpisode {
    unsigned hand;
    std::string reason, to_zero_ms;
  };
  std::multimap<std::uint64_t, LoggedEpisode> episode_log_;  // by number, from the daemon's log
  std::uint64_t log_offset_ = 0;
  std::string log_partial_;  // a line not yet ended
  /// The end of the last finish_fault's window: the faulted hand's recovery tick, else its end.
  std::uint64_t recovered_tick_ns_ = 0;
  void watch_daemon();  // crash and hang detection, between steps
  void pause(double s);
  void tear_down();
  /// The figures the reader threads gathered, and the end-of-run verdicts.
  void conclude();
  [[nodiscard]] double since_start_s(std::uint64_t t) const {
    return static_cast<double>(t - t0_ns_) * 1e-9;
  }
  [[nodiscard]] bool time_left(double s) const {
    return since_start_s(now_ns()) + s < opt_.duration_s;
  }

  // force_via udp-netns: the pair (bridges in a, the daemon and this thread's DDS in b), and
  // this thread inside b from set-up to tear-down. First, so they go last.
  std::unique_ptr<tools::NetnsPair> net_;
  std::unique_ptr<tools::NetnsPair::Enter> in_daemon_side_;
  SoakOptions opt_;
  std::mt19937_64 rng_;
  SoakReport report_;
  std::filesystem::path work_;
  tools::DomainClaim domain_claim_;  // held for the whole run (unused_domain)
  bool own_work_ = false;
  /// One hand's simulated glove and the calibration that fits it.
  struct HandSetup {
    std::string side;  ///< "" one hand, else "right" or "left" (the daemon's side-keyed topics)
    std::unique_ptr<sim::SimGloveServer> glove;
    std::filesystem::path cal_path;
    std::string cal_good, cal_alt;
    std::string cal_current;  // the content the daemon should have in force
  };
  std::vector<HandSetup> hands_;  // one or two (right, left)
  /// The hand the current fault is injected into (index into hands_ and obs_.hand); the one
  /// hand of a one-hand soak.
  std::size_t fh_ = 0;
  [[nodiscard]] HandSetup& faulted() { return hands_[fh_]; }
  [[nodiscard]] HandObservations& fobs() { return obs_.hand[fh_]; }
  dds::ParticipantConfig pcfg_;
  std::unique_ptr<tools::ChildProcess> daemon_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::CommandClient> client_;
  Observations obs_;
  std::unique_ptr<Subscribers> subs_;
  std::uint64_t t0_ns_ = 0;
  std::vector<double> stale_to_zero_s_;
  std::uint64_t device_fault_count_ = 0;  // alternates the wrist and the fingers
  /// force_via udp: one hapticd-force-bridge per device (0 wrist, 1 fingers).
  struct BridgeProcess {
    std::unique_ptr<tools::ChildProcess> proc;
    std::uint16_t port = 0;
    std::vector<std::string> args;  ///< without --listen and --port-file
    int starts = 0;
  };
  std::array<BridgeProcess, 2> bridges_;
  std::string bridge_exe_;
  /// The bridges' period (the wrist profile's loop_rate_hz) and force_control.ini's
  /// wrist_stale_input_s: the device bound behind a bridge (judged_bound_ms).
  std::uint64_t bridge_period_ns_ = 1'000'000;
  std::uint64_t wrist_stale_ns_ = 10'000'000;
  std::size_t next_event_ = 0;            // obs_.daemon_faults not yet matched to a fault
  std::array<bool, kMaxHands> silent_{};  // per hand: inside a silence counted as a hang
  bool dead_ = false;
};

}  // namespace hapticd::soak::detail
