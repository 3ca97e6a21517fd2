// The faults the soak injects, one handler per kind (Soak::kFaultKinds), and the generic part
// around them: the record, the verdict, the report.
#include <signal.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "config_rewrite.hpp"
#include "hapticd/force_control/fault_bounds.hpp"
#include "report_text.hpp"
#include "soak_run.hpp"

namespace hapticd::soak::detail {
using namespace std::chrono_literals;

const std::array<Soak::FaultKind, 9> Soak::kFaultKinds{{
    {"glove_unplug", &Soak::glove_unplug},
    {"glove_garbage", &Soak::glove_garbage},
    {"glove_dropped_bytes", &Soak::glove_dropped_bytes},
    {"glove_stall", &Soak::glove_stall},
    {"subscriber_burst", &Soak::subscriber_burst},
    {"sighup_corrupt_calibration", &Soak::sighup_corrupt_calibration},
    {"calibration_replaced", &Soak::calibration_replaced},
    {"slow_subscriber", &Soak::slow_subscriber},
    {"force_device_fault", &Soak::force_device_fault},
}};

double Soak::uniform(double a, double b) {
  // libstdc++'s uniform_real_distribution keeps no state between draws: a fresh one per draw
  // reads the generator exactly as one kept for the whole fault would.
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  return a + (b - a) * u01(rng_);
}

std::uint64_t Soak::start_with_force(FaultRecord& f) {
  wait_for_force();  // so that the last-record-to-zero bound has a force to see go
  const std::uint64_t start = now_ns();
  f.at_s = since_start_s(start);
  note_stale_at_start(f);
  return start;
}

void Soak::finish_glove_silence(FaultRecord& f, std::uint64_t start_ns, std::uint64_t end_ns,
                                const char* never_stale) {
  finish_fault(f, start_ns, end_ns);
  measure_last_record_to_zero(f, start_ns, true, report_.glove_detection_ms);
  if (!f.stale_seen) {
    f.ok = false;
    add_note(f, never_stale);
  }
}

void Soak::glove_unplug(FaultRecord& f, std::uint64_t /*start_ns*/) {
  f.detail = uniform(0.3, 1.0);
  const std::uint64_t start = start_with_force(f);
  faulted().glove->unplug();
  pause(f.detail);
  faulted().glove->replug();
  finish_glove_silence(f, start, now_ns(), "unplugged but never stale");
}

void Soak::glove_stall(FaultRecord& f, std::uint64_t /*start_ns*/) {
  f.detail = uniform(0.2, 0.6);
  const std::uint64_t start = start_with_force(f);
  faulted().glove->stall_for(static_cast<std::uint64_t>(f.detail * 1e9));
  pause(f.detail);
  finish_glove_silence(f, start, now_ns(), "stalled but never stale");
}

void Soak::glove_garbage(FaultRecord& f, std::uint64_t start_ns) {
  std::uint64_t dropped0 = 0;
  {
    std::lock_guard lk(obs_.mu);
    dropped0 = fobs().dropped_frames + fobs().resyncs;
  }
  f.detail = std::floor(uniform(64, 2048));
  faulted().glove->inject_garbage(static_cast<std::size_t>(f.detail));
  finish_fault(f, start_ns, start_ns);
  pause(0.3);
  std::lock_guard lk(obs_.mu);
  // Appended: finish_fault's verdict (say, a late recovery) stays in the note.
  f.note = "driver dropped+resynced +" +
           std::to_string(fobs().dropped_frames + fobs().resyncs - dropped0) +
           (f.note.empty() ? "" : "; " + f.note);
}

void Soak::glove_dropped_bytes(FaultRecord& f, std::uint64_t start_ns) {
  std::uint64_t dropped0 = 0;
  {
    std::lock_guard lk(obs_.mu);
    dropped0 = fobs().dropped_frames;
  }
  f.detail = std::floor(uniform(1, 20));
  faulted().glove->drop_bytes(static_cast<std::size_t>(f.detail));
  finish_fault(f, start_ns, start_ns);
  pause(0.3);
  std::lock_guard lk(obs_.mu);
  f.note = "driver dropped frames +" + std::to_string(fobs().dropped_frames - dropped0) +
           (f.note.empty() ? "" : "; " + f.note);
}

void Soak::subscriber_burst(FaultRecord& f, std::uint64_t start_ns) {
  f.detail = std::floor(uniform(4, 10));
  std::vector<std::unique_ptr<ExtraSubscriber>> extra;
  try {
    for (int i = 0; i < static_cast<int>(f.detail); ++i)
      extra.push_back(std::make_unique<ExtraSubscriber>(pcfg_, i, faulted().side));
    pause(1.0);
    int matched = 0;
    for (auto& e : extra) {
      matched += e->matched() ? 1 : 0;
      (void)e->take_one();
    }
    f.note = std::to_string(matched) + " of " + std::to_string(extra.size()) + " matched";
  } catch (const std::exception& e) {
    f.ok = false;
    f.note = std::string("could not create subscribers: ") + e.what();
  }
  extra.clear();
  finish_fault(f, start_ns, now_ns());
}

void Soak::slow_subscriber(FaultRecord& f, std::uint64_t start_ns) {
  f.detail = 3.0;
  std::uint64_t rx0 = 0;
  {
    std::lock_guard lk(obs_.mu);
    rx0 = fobs().hand_seq.r.received;
  }
  try {
    ExtraSubscriber slow(pcfg_, 99, faulted().side);
    const auto until = now_ns() + static_cast<std::uint64_t>(f.detail * 1e9);
    while (now_ns() < until && !dead_) {
      (void)slow.take_one();
      pause(0.25);
    }
  } catch (const std::exception& e) {
    f.ok = false;
    f.note = std::string("could not create the slow subscriber: ") + e.what();
  }
  const std::uint64_t end = now_ns();
  std::uint64_t rx1 = 0;
  {
    std::lock_guard lk(obs_.mu);
    rx1 = fobs().hand_seq.r.received;
  }
  const double rate = static_cast<double>(rx1 - rx0) / (static_cast<double>(end - start_ns) * 1e-9);
  if (f.note.empty()) f.note = printf_text("our hand_state rate meanwhile %.0f Hz", rate);
  finish_fault(f, start_ns, end);
}

void Soak::sighup_corrupt_calibration(FaultRecord& f, std::uint64_t start_ns) {
  // A truncated file (no [end]) then garbage: the reload must be refused, the old one kept.
  write_text(faulted().cal_path,
             (uniform(0.0, 1.0) < 0.5 ? faulted().cal_good.substr(0, faulted().cal_good.size() / 2)
                                      : std::string("\x01\xff garbage = [[[\n", 17)));
  daemon_->signal(SIGHUP);
  pause(0.5);
  write_text(faulted().cal_path, faulted().cal_current);
  finish_fault(f, start_ns, now_ns());
  std::lock_guard lk(obs_.mu);
  const bool kept = fobs().uncalibrated_since_ns < start_ns;
  if (!kept) f.ok = false;
  f.note = std::string(kept ? "bad file refused, calibration kept"
                            : "the hand became uncalibrated after a bad reload") +
           (f.note.empty() ? "" : "; " + f.note);
}

void Soak::calibration_replaced(FaultRecord& f, std::uint64_t start_ns) {
  faulted().cal_current =
      faulted().cal_current == faulted().cal_good ? faulted().cal_alt : faulted().cal_good;
  write_text(faulted().cal_path, faulted().cal_current);
  const auto reply = client_->call(dds::kCmdReloadCalibration, "", 3s);
  const std::uint64_t end = now_ns();
  if (!reply) {
    f.ok = false;
    f.note = "no reply to reload_calibration";
  } else if (!reply->ok) {
    f.ok = false;
    f.note = "reload_calibration refused: " + reply->message;
  } else {
    f.note = "reload_calibration ok";
  }
  const bool ok_before = f.ok;
  finish_fault(f, start_ns, end);
  f.ok = f.ok && ok_before;
  std::lock_guard lk(obs_.mu);
  if (fobs().uncalibrated_since_ns >= start_ns) {
    f.ok = false;
    f.note += "; hand uncalibrated during the replacement";
  }
}

void Soak::force_device_fault(FaultRecord& f, std::uint64_t /*start_ns*/) {
  // A CyberForce or CyberGrasp fault (like an e-stop) for 0.1..0.4 s: the hand goes stale, the
  // force to zero, then back. In the daemon's process (force_via sim) through its sim_fault
  // command; behind a bridge (force_via udp) the bridge is killed, stopped or its device faulted.
  const std::size_t device_index = device_fault_count_++ % 2;
  const std::string device = device_index == 0 ? "wrist" : "fingers";
  const bool via_udp = devices_behind_bridges(opt_.force_via);
  f.detail = uniform(0.1, 0.4);
  // Injected while a force is rendered (waiting up to 10 s for one: the wrist's scripted
  // motion touches the scene for about half its loop), so the to-zero check has a force to
  // see go to zero.
  const std::uint64_t start = start_with_force(f);
  ++report_.device_faults;
  f.note = device;
  std::uint64_t end = 0;
  double detection_ms = 0.0;  // the device's fault is seen on the tick it happens
  if (via_udp) {
    // A killed or stopped bridge is seen by the plug-in's watchdog (1 ms periods); the
    // bridge's device error by the STATE that carries it (the link's detection time).
    force::DeviceFaultTiming link;
    link.link = force::DeviceLink::kUdp;
    link.wrist = device_index == 0;
    link.bridge_period_ns = bridge_period_ns_;
    link.wrist_stale_ns = wrist_stale_ns_;
    detection_ms = bridge_fault_kind() == 2
                       ? static_cast<double>(force::device_fault_detection_ns(link)) * 1e-6
                       : static_cast<double>(opt_.udp_watchdog_periods);
    if (!bridge_fault(f, device_index)) f.ok = false;
    end = now_ns();
  } else {
    const auto ms = static_cast<unsigned>(std::lround(f.detail * 1000.0));
    // Two hands: into the faulted hand's device (CommandRequest.hand); one hand: none named.
    const auto reply =
        client_->call(dds::kCmdSimFault, device + " " + std::to_string(ms), faulted().side, 3s);
    if (!reply || !reply->ok) {
      f.ok = false;
      f.note += ": sim_fault " + (reply ? reply->message : std::string("no reply"));
      end = now_ns();
    } else {
      pause(f.detail);
      end = now_ns();  // the fault ended by now (it started before the reply)
    }
  }
  const bool ok_before = f.ok;
  finish_fault(f, start, end);
  f.ok = f.ok && ok_before;
  if (ok_before) {
    if (!f.stale_seen) {
      f.ok = false;
      f.note += "; device fault but never stale";
    }
    measure_fault_to_zero(f, start);
    f.note += printf_text("; force before %.2f N, zero after %.1f ms", f.force_before_n,
                          f.to_zero_s * 1e3);
    measure_last_record_to_zero(f, start, false, detection_ms);
  }
}

bool Soak::bridge_fault(FaultRecord& f, std::size_t device) {
  BridgeProcess& b = bridges_[device];
  switch (bridge_fault_kind()) {
    case 0:
      // The bridge dies (its host or its program): the plug-in's watchdog faults the device;
      // a new bridge on the same port, and the daemon's recover() starts a new session.
      f.note += " via udp: bridge killed";
      (void)b.proc->kill_and_reap();
      pause(f.detail);
      try {
        start_bridge(device, b.port);
      } catch (const std::exception& e) {
        add_note(f, std::string("restart failed: ") + e.what());
        return false;
      }
      return true;
    case 1:
      // The bridge stops answering (stopped, its link blocked): both watchdogs; on SIGCONT the
      // bridge has ended the session, the plug-in's next HELLO starts a new one.
      f.note += " via udp: bridge replies stopped";
      b.proc->signal(SIGSTOP);
      pause(f.detail);
      b.proc->signal(SIGCONT);
      return true;
    default:
      // The bridge's device faults (its plug-in's fault hook): STATE health error, at once.
      f.detail = kBridgeDeviceFaultMs * 1e-3;
      f.note += " via udp: bridge's device faulted";
      b.proc->signal(SIGUSR1);
      pause(f.detail);
      return true;
  }
}

void Soak::fault(const FaultKind& kind) {
  FaultRecord f;
  f.kind = kind.name;
  // Two hands: into one hand, chosen from the seed (one hand: no draw, the schedule as always).
  fh_ = hands_.size() == 2 && uniform(0.0, 1.0) >= 0.5 ? 1 : 0;
  f.side = faulted().side;
  wait_for_other_hand_forces_on();
  const std::uint64_t start = now_ns();
  f.at_s = since_start_s(start);
  note_stale_at_start(f);
  recovered_tick_ns_ = 0;
  (this->*kind.inject)(f, start);
  const std::string where = f.side.empty() ? std::string() : " (" + f.side + " hand)";
  if (!f.ok) {
    report_.failures.push_back("fault " + f.kind + where + " at " + std::to_string(f.at_s) +
                               " s: " + f.note);
  }
  if (hands_.size() == 2) {
    // From the injection the handler took (a wait for a force moves it) to the faulted hand's
    // recovery, or the fault's end when it did not recover.
    const std::uint64_t injected = t0_ns_ + static_cast<std::uint64_t>(f.at_s * 1e9);
    judge_other_hand(f, injected, std::max(recovered_tick_ns_, injected));
    SideReport& faulted_side = report_.sides[fh_];
    ++faulted_side.faults;
    if (!f.ok) ++faulted_side.faults_failed;
    if (!f.other.ok) {
      report_.failures.push_back("fault " + f.kind + where + " at " + std::to_string(f.at_s) +
                                 " s: the " + f.other.side + " hand was affected: " + f.other.note);
    }
  }
  if (opt_.verbose) {
    std::fprintf(stderr, "soak: %7.2f s %-28s %-6s recovered=%d in %.3f s stale=%d %s%s%s\n",
                 f.at_s, f.kind.c_str(), f.side.c_str(), f.recovered ? 1 : 0, f.recovery_s,
                 f.stale_seen ? 1 : 0, f.note.c_str(), f.other.judged ? "; other hand: " : "",
                 f.other.note.c_str());
  }
  report_.faults.push_back(std::move(f));
}

}  // namespace hapticd::soak::detail
