#include "soak.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>
#include <thread>

#include "config_rewrite.hpp"
#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/common/ini.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/drivers/sim/motion.hpp"
#include "hapticd/force_control/settings.hpp"
#include "hapticd/tools/utc.hpp"
#include "processes.hpp"
#include "report_text.hpp"
#include "soak_run.hpp"

namespace hapticd::soak {
namespace detail {
namespace fs = std::filesystem;
using namespace std::chrono_literals;
using hapticd::tools::utc_now;

void Soak::set_up() {
  const fs::path config_dir = fs::absolute(opt_.config_dir);
  if (!fs::exists(opt_.hapticd_path)) {
    throw std::runtime_error(opt_.hapticd_path + ": no daemon executable (build target hapticd)");
  }
  if (opt_.work_dir.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "hapticd-soak-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp: cannot create");
    work_ = tmpl;
    own_work_ = !opt_.keep_work_dir;
  } else {
    work_ = fs::absolute(opt_.work_dir);
    fs::create_directories(work_);
  }
  if (opt_.domain_id == 0) {
    domain_claim_ =
        unused_domain(pid_soak_domain(), (config_dir / "dds/cyclonedds-loopback.xml").string());
    opt_.domain_id = domain_claim_.id();
  }
  report_.options.domain_id = opt_.domain_id;

  // Device limits, from the same profiles the daemon loads.
  const auto wrist = drivers::load_force_device_profile((config_dir / "devices/cyberforce.ini"));
  const auto fingers = drivers::load_force_device_profile((config_dir / "devices/cybergrasp.ini"));
  report_.wrist_limit_n = wrist.max_force_n;
  report_.finger_limit_n = fingers.max_force_n;
  // The glove's detection time, from the same force_control settings the daemon loads.
  const auto force_settings = force::load_settings(config_dir / "force_control.ini");
  report_.glove_detection_ms = force_settings.stale_input_s * 1e3;
  // What a device error behind a bridge adds (judged_bound_ms): the bridges serve these profiles.
  bridge_period_ns_ = static_cast<std::uint64_t>(std::llround(1e9 / wrist.loop_rate_hz));
  wrist_stale_ns_ =
      static_cast<std::uint64_t>(std::llround(force_settings.wrist_stale_input_s * 1e9));

  // The simulated gloves and the calibrations that fit them: one hand, or (two hands) a right
  // and a left glove, each on its own pty with its own calibration, as run-sim starts them.
  const bool two = opt_.hands == 2;
  if (opt_.hands != 1 && !two) {
    throw std::runtime_error("--hands " + std::to_string(opt_.hands) + ": 1 or 2");
  }
  if (two && opt_.fault_zeroes != "own" && opt_.fault_zeroes != "both") {
    throw std::runtime_error("--fault-zeroes '" + opt_.fault_zeroes + "': own or both");
  }
  if (two && opt_.force_via != "sim") {
    throw std::runtime_error(
        "--hands 2: the force devices in the daemon's process only (--force-via "
        "sim), not '" +
        opt_.force_via + "'");
  }
  std::map<std::string, std::string> set{
      {"dds.domain_id", std::to_string(opt_.domain_id)},
      {"dds.config_file", (config_dir / "dds/cyclonedds-loopback.xml").string()},
  };
  const std::vector<std::string> sides =
      two ? std::vector<std::string>{"right", "left"} : std::vector<std::string>{""};
  for (std::size_t i = 0; i < sides.size(); ++i) {
    HandSetup h;
    h.side = sides[i];
    sim::GloveSimConfig gcfg;
    gcfg.sensor_count = 22;
    // One hand: the soak's seed, as always; the second glove its own model.
    gcfg.seed = opt_.seed + i;
    gcfg.right_hand = h.side != "left";
    gcfg.realtime_priority = 60;  // the simulated glove streams like hardware, even under load
    const auto model = sim::GloveSensorModel::random_glove(gcfg.seed, gcfg.sensor_count, 8);
    auto soak_calibration = [&](double scale) {
      auto cal = sim::truth_calibration(model, scale, gcfg.right_hand);
      cal.meta.user = "soak";
      cal.meta.created_utc = utc_now();
      return calib::format_calibration(cal);
    };
    h.cal_good = soak_calibration(1.0);
    h.cal_alt = soak_calibration(1.02);
    const std::string suffix = h.side.empty() ? "" : "-" + h.side;
    h.cal_path = work_ / ("calibration" + suffix + ".ini");
    write_text(h.cal_path, h.cal_good);
    h.cal_current = h.cal_good;
    h.glove =
        std::make_unique<sim::SimGloveServer>(gcfg, std::make_shared<sim::RandomMotion>(gcfg.seed));
    h.glove->serve_pty((work_ / ("glove" + suffix)).string());
    const std::string section = two ? "hand." + h.side + ".glove." : std::string("glove.");
    set[section + "device"] = (work_ / ("glove" + suffix)).string();
    set[section + "calibration_file"] = h.cal_path.string();
    hands_.push_back(std::move(h));
  }
  if (two) set["force.fault_zeroes"] = opt_.fault_zeroes;
  const std::string dds_xml = (config_dir / "dds/cyclonedds-loopback.xml").string();
  // Without a scene nothing is touched, no force is rendered, and every force check would look
  // at zeros for the whole run (and fail at its end): refuse at once.
  const std::string scene = demo_scene(config_dir, opt_.hapticd_path);
  if (scene.empty()) {
    throw std::runtime_error(
        "no generated demo scene (scenes/demo.ini with meshes/demo-sculpture.ply) in " +
        (fs::absolute(opt_.hapticd_path).parent_path().parent_path() / "config").string() + " or " +
        config_dir.string() +
        ": build the target demo-scene (cmake --build --preset ci --target demo-scene); a soak "
        "without touch renders no force, so its force checks cannot pass");
  }
  set["touch.scene"] = scene;
  if (devices_behind_bridges(opt_.force_via)) {
    // The same simulated units behind one bridge each, reached by the udp plug-in over loopback
    // or (udp-netns) across the veth: this thread enters the daemon's side first, so the daemon
    // it starts and the DDS participant it makes live there, on that namespace's own loopback.
    if (net_) {
      in_daemon_side_ = std::make_unique<tools::NetnsPair::Enter>(*net_, net_->b());
      report_.notes.push_back("force devices behind bridges in network namespace " + net_->a().ns +
                              " (" + net_->a().address + "), the daemon and the " +
                              "soak's DDS in " + net_->b().ns + " (" + net_->b().address +
                              "), a veth pair between");
    }
    bridge_exe_ =
        !opt_.bridge_path.empty()
            ? opt_.bridge_path
            : (fs::absolute(opt_.hapticd_path).parent_path() / "hapticd-force-bridge").string();
    if (!fs::exists(bridge_exe_)) {
      throw std::runtime_error(bridge_exe_ +
                               ": no hapticd-force-bridge (build target hapticd-force-bridge, "
                               "or --bridge PATH)");
    }
    const common::IniFile sim_ini =
        common::IniFile::load((config_dir / "hapticd-sim.ini").string());
    const char* sections[2] = {"wrist", "fingers"};
    for (std::size_t i = 0; i < 2; ++i) {
      const std::string profile =
          (config_dir / sim_ini.get_string(sections[i], "profile")).lexically_normal().string();
      const std::string items =
          absolute_items(config_dir, sim_ini.opt_string(sections[i], "plugin_config").value_or(""));
      bridges_[i].args = {"--plugin",           "sim",
                          "--profile",          profile,
                          "--plugin-config",    items,
                          "--sigusr1-fault-ms", std::to_string(kBridgeDeviceFaultMs),
                          "--watchdog-periods", std::to_string(opt_.udp_watchdog_periods)};
      start_bridge(i, 0);
      set[std::string(sections[i]) + ".plugin"] = "udp";
      set[std::string(sections[i]) + ".plugin_config"] =
          "bridge=" + bridge_host() + ":" + std::to_string(bridges_[i].port) +
          " watchdog_periods=" + std::to_string(opt_.udp_watchdog_periods);
    }
  } else if (opt_.force_via != "sim") {
    throw std::runtime_error("force_via '" + opt_.force_via + "': sim, udp or udp-netns");
  }
  write_text(work_ / "hapticd.ini",
             soak_config(config_dir, two ? "hapticd-sim-2hands.ini" : "hapticd-sim.ini", set));

  pcfg_.domain_id = opt_.domain_id;
  pcfg_.config = dds_xml;
  pcfg_.name = "hapticd-soak";
  participant_ = std::make_unique<dds::Participant>(pcfg_);
  subs_ = std::make_unique<Subscribers>(*participant_, obs_, sides, report_.wrist_limit_n,
                                        report_.finger_limit_n);
  client_ = std::make_unique<dds::CommandClient>(*participant_, "hapticd-soak");

  t0_ns_ = now_ns();
  daemon_ = start_daemon(opt_.hapticd_path,
                         std::vector<std::string>{"--config", (work_ / "hapticd.ini").string(),
                                                  "--status-file", (work_ / "status").string()},
                         (work_ / "hapticd.log").string(), "file://" + dds_xml);
  report_.daemon_started = true;
}

std::string Soak::bridge_host() const {
  return net_ ? net_->a().address : std::string("127.0.0.1");
}

void Soak::start_bridge(std::size_t device, std::uint16_t port) {
  BridgeProcess& b = bridges_[device];
  const std::string name = device == 0 ? "wrist" : "fingers";
  const fs::path port_file = work_ / ("bridge-" + name + ".port");
  std::error_code ec;
  fs::remove(port_file, ec);
  std::vector<std::string> args = b.args;
  args.insert(args.end(), {"--listen", bridge_host() + ":" + std::to_string(port), "--port-file",
                           port_file.string()});
  const std::string log =
      (work_ / ("bridge-" + name + "-" + std::to_string(++b.starts) + ".log")).string();
  tools::SpawnOptions o;
  o.output_path = log;
  o.die_with_parent = true;  // never outlives the soak
  b.proc = net_ ? net_->spawn(net_->a(), bridge_exe_, args, o)
                : std::make_unique<tools::ChildProcess>(bridge_exe_, args, o);
  const auto end = now_ns() + 10'000'000'000ULL;
  while (now_ns() < end) {
    std::ifstream in(port_file);
    unsigned p = 0;
    if (in >> p && p > 0 && p < 65536) {
      b.port = static_cast<std::uint16_t>(p);
      return;
    }
    if (auto st = b.proc->poll_exit()) {
      throw std::runtime_error("the " + name + " bridge exited (status " + std::to_string(*st) +
                               ") before serving: see " + log);
    }
    std::this_thread::sleep_for(5ms);
  }
  throw std::runtime_error("the " + name + " bridge wrote no port within 10 s: see " + log);
}

void Soak::watch_daemon() {
  if (dead_) return;
  if (auto st = daemon_->poll_exit()) {
    dead_ = true;
    report_.crashed = true;
    report_.exit_status = *st;
    report_.failures.push_back("daemon died during the soak (status " + std::to_string(*st) +
                               ") at " + std::to_string(since_start_s(now_ns())) + " s");
    return;
  }
  std::lock_guard lk(obs_.mu);
  // Each hand's hand_state (two hands: a hang of either counts).
  for (std::size_t i = 0; i < hands_.size(); ++i) {
    const HandObservations& o = obs_.hand[i];
    if (o.last_hand_arrival_ns == 0) continue;
    const double silence = static_cast<double>(now_ns() - o.last_hand_arrival_ns) * 1e-9;
    report_.longest_silence_s = std::max(report_.longest_silence_s, silence);
    if (silence > opt_.hang_s && !silent_[i]) {
      silent_[i] = true;
      ++report_.hangs;
    } else if (silence < opt_.hang_s) {
      silent_[i] = false;
    }
  }
}

void Soak::pause(double s) {
  const auto end = now_ns() + static_cast<std::uint64_t>(s * 1e9);
  while (now_ns() < end && !dead_) {
    std::this_thread::sleep_for(20ms);
    watch_daemon();
  }
}

bool Soak::wait_running() {
  // Up and publishing: a fresh calibrated hand state within 15 s (of every hand).
  {
    std::lock_guard lk(obs_.mu);
    for (std::size_t i = 0; i < hands_.size(); ++i) {
      obs_.hand[i].watch_after_ns = now_ns();
      obs_.hand[i].watch_hit_tick_ns = 0;
    }
  }
  auto all_fresh = [&] {
    std::lock_guard lk(obs_.mu);
    for (std::size_t i = 0; i < hands_.size(); ++i) {
      if (obs_.hand[i].watch_hit_tick_ns == 0) return false;
    }
    return true;
  };
  const auto end = now_ns() + 15'000'000'000ULL;
  while (now_ns() < end && !dead_) {
    if (all_fresh()) return true;
    std::this_thread::sleep_for(20ms);
    watch_daemon();
  }
  std::lock_guard lk(obs_.mu);
  for (std::size_t i = 0; i < hands_.size(); ++i) {
    const HandObservations& o = obs_.hand[i];
    if (o.watch_hit_tick_ns != 0) continue;
    const std::string topic = dds::side_topic(dds::kHandStateTopic, hands_[i].side);
    if (o.hand_seq.r.received == 0) {
      report_.failures.push_back("no " + topic +
                                 " sample within 15 s of starting the daemon (does it publish "
                                 "over DDS?)");
    } else {
      report_.failures.push_back(
          topic + " arrives but never fresh and calibrated within 15 s (stale or uncalibrated)");
    }
  }
  return false;
}
void Soak::tear_down() {
  if (daemon_) {
    if (!dead_) {
      if (auto st = daemon_->poll_exit()) {
        report_.crashed = true;
        report_.exit_status = *st;
        report_.failures.push_back("daemon died (status " + std::to_string(*st) + ")");
      } else {
        const auto t = now_ns();
        daemon_->signal(SIGTERM);
        const auto st2 = daemon_->wait_exit(3s);
        if (st2) {
          report_.stop_s = static_cast<double>(now_ns() - t) * 1e-9;
          report_.exit_status = *st2;
          if (*st2 != 0)
            report_.failures.push_back("daemon exit status " + std::to_string(*st2) +
                                       " after SIGTERM");
          if (report_.stop_s > opt_.stop_goal_s)
            report_.failures.emplace_back("SIGTERM took over " + std::to_string(opt_.stop_goal_s) +
                                          " s");
        } else {
          daemon_->kill_and_reap();
          report_.failures.emplace_back("daemon still running 3 s after SIGTERM (killed)");
        }
      }
    }
  }
  // Two hands: the rest of the daemon's log, which names the hand of each fault episode
  // (episode_hands), before its folder goes.
  if (hands_.size() == 2 && report_.daemon_started) (void)episode_hands(DaemonFault{}, 0.0);
  for (auto& b : bridges_) {
    if (!b.proc) continue;
    b.proc->signal(SIGCONT);  // one stopped by a fault that was cut short
    b.proc->signal(SIGTERM);
    if (!b.proc->wait_exit(3s)) (void)b.proc->kill_and_reap();
    b.proc.reset();
  }
  if (subs_) subs_->stop();
  client_.reset();
  subs_.reset();
  participant_.reset();
  for (auto& h : hands_) {
    if (h.glove) h.glove->stop();
  }
  if (!report_.ok() && !work_.empty() && report_.daemon_started) {
    // The daemon's log explains most failures: keep its tail in the report.
    std::ifstream in(work_ / "hapticd.log");
    std::deque<std::string> tail;
    std::string line;
    while (std::getline(in, line)) {
      tail.push_back(line);
      if (tail.size() > 15) tail.pop_front();
    }
    for (auto& l : tail)
      report_.notes.push_back("hapticd.log: " + l);
  }
  daemon_.reset();
  in_daemon_side_.reset();
  net_.reset();  // the namespaces and the veth deleted
  if (own_work_) {
    std::error_code ec;
    fs::remove_all(work_, ec);
  } else if (!work_.empty()) {
    report_.notes.push_back("work folder kept: " + work_.string());
  }
}

SoakReport Soak::run() {
  report_.started_utc = utc_now();
  try {
    for (const auto& k : opt_.kinds) {
      if (std::none_of(kFaultKinds.begin(), kFaultKinds.end(),
                       [&](const FaultKind& fk) { return fk.name == k; })) {
        std::string all;
        for (const auto& fk : kFaultKinds)
          all += (all.empty() ? "" : ", ") + std::string(fk.name);
        throw std::runtime_error("--kinds: no fault kind '" + k + "' (kinds: " + all + ")");
      }
    }
    set_up();
    for (const auto& h : hands_) {
      if (h.side.empty()) continue;
      SideReport sr;
      sr.side = h.side;
      report_.sides.push_back(sr);
    }
    if (wait_running()) {
      const auto reply = client_->call(dds::kCmdEnableForces, "", 5s);
      if (!reply || !reply->ok) {
        report_.failures.push_back("enable_forces: " +
                                   (reply ? reply->message : std::string("no reply")));
      }
      pause(2.0);  // warm-up: discovery, ramp-in, allocations that happen once
      report_.start = settled_snapshot(daemon_->pid());
      // The schedule: every kind once per round, rounds shuffled by the seed.
      std::vector<const FaultKind*> kinds;
      for (const auto& k : kFaultKinds) {
        if (opt_.kinds.empty() ||
            std::find(opt_.kinds.begin(), opt_.kinds.end(), k.name) != opt_.kinds.end())
          kinds.push_back(&k);
      }
      std::vector<const FaultKind*> bag;
      const double kTail = 3.0;
      std::uniform_real_distribution<double> gap(0.5 * opt_.fault_gap_s, 1.5 * opt_.fault_gap_s);
      while (!dead_ && time_left(kTail + 5.0)) {
        if (bag.empty()) {
          bag = kinds;
          std::shuffle(bag.begin(), bag.end(), rng_);
        }
        fault(*bag.back());
        bag.pop_back();
        pause(gap(rng_));
      }
      // Quiet tail, then the end-of-run figures.
      pause(std::max(kTail, opt_.duration_s - since_start_s(now_ns())));
      evaluate_stale_episodes();
      if (!dead_) report_.end = settled_snapshot(daemon_->pid());
    }
  } catch (const std::exception& e) {
    report_.failures.push_back(std::string("soak set-up or run error: ") + e.what());
  }
  report_.ran_s = t0_ns_ != 0 ? since_start_s(now_ns()) : 0.0;
  tear_down();
  conclude();
  return report_;
}

void Soak::conclude() {
  {
    std::lock_guard lk(obs_.mu);
    auto topic = [](const std::string& n, const SeqCounter& c) {
      TopicReport t = c.r;
      t.name = n;
      return t;
    };
    report_.topics.clear();
    // Each hand's topics (one hand: the unkeyed names), the figures summed over the hands.
    for (std::size_t i = 0; i < hands_.size(); ++i) {
      const HandObservations& o = obs_.hand[i];
      const std::string& side = hands_[i].side;
      report_.topics.push_back(topic(dds::side_topic(dds::kHandStateTopic, side), o.hand_seq));
      report_.topics.push_back(topic(dds::side_topic(dds::kForceCommandTopic, side), o.force_seq));
      report_.topics.push_back(topic(dds::side_topic(dds::kGloveRawTopic, side), o.glove_seq));
      report_.nan_samples += o.nan_samples;
      if (o.foreign_hand_samples > 0) {
        report_.failures.push_back(std::to_string(o.foreign_hand_samples) + " " +
                                   dds::side_topic(dds::kHandStateTopic, side) +
                                   " samples from a second writer on DDS domain " +
                                   std::to_string(opt_.domain_id) +
                                   ": another hapticd shares the soak's domain (left out of every "
                                   "check; the run's figures may still be disturbed)");
      }
      report_.force_over_limit += o.force_over_limit;
      report_.force_samples += o.force_seq.r.received;
      report_.nonzero_force_samples += o.nonzero;
      report_.max_wrist_force_n = std::max(report_.max_wrist_force_n, o.max_wrist_n);
      report_.max_finger_tension_n = std::max(report_.max_finger_tension_n, o.max_finger_n);
      if (!o.first_violation.empty()) {
        report_.notes.push_back((side.empty() ? "" : side + " hand: ") + o.first_violation);
      }
      if (i < report_.sides.size()) {
        report_.sides[i].force_samples = o.force_seq.r.received;
        report_.sides[i].nonzero_force_samples = o.nonzero;
        report_.sides[i].stale_episodes = o.episodes.size();
      }
    }
    report_.topics.push_back(topic(std::string(dds::kDiagnosticsTopic), obs_.diag_seq));
    report_.ticks_total = obs_.ticks_total;
    report_.overruns_total = obs_.overruns_total;
    report_.publish_drops = obs_.publish_drops;
    report_.wakeup_p99_max_us = obs_.wakeup_p99_max_us;
    report_.wakeup_max_us = obs_.wakeup_max_us;
    // Every fault episode the daemon timed, injected or not (a stale glove under load, an
    // overrun streak): each within its bound, none lost on the way (the events are numbered).
    // Each hand's force stage numbers its own episodes (two hands: by the daemon's log).
    std::array<std::uint64_t, kMaxHands> expected{};
    std::array<std::set<std::uint64_t>, kMaxHands> seen;
    std::uint64_t missing = 0, unattributed = 0;
    for (const auto& e : obs_.daemon_faults) {
      ++report_.daemon_fault_events;
      const double ms = e.zero_ns != 0 ? e.last_record_to_zero_ms : 1e9;
      report_.daemon_events_last_record_to_zero_ms_max =
          std::max(report_.daemon_events_last_record_to_zero_ms_max, ms);
      if (!e.within_bound) {
        ++report_.daemon_events_over_bound;
        if (e.force_before_n > 0.0) ++report_.daemon_events_over_bound_with_force;
        if (report_.daemon_events_over_bound <= 5) {
          // Whole, whatever the reason's and input's names (a 160-byte buffer once cut the
          // force at the end of 2026-12-24's hour note after "for").
          report_.notes.push_back(printf_text(
              "fault episode %llu (%s, not injected or not the injected one's first): last good "
              "%s to zero force %.2f ms (bound %.0f ms), latch to zero %.2f ms, force before "
              "%.3f N",
              ull(e.seq), e.reason.c_str(), e.input.c_str(), ms, e.bound_ms, e.latch_to_zero_ms,
              e.force_before_n));
        }
      }
      report_.daemon_events_dropped = std::max(report_.daemon_events_dropped, e.dropped);
      if (hands_.size() == 1) {
        if (expected[0] != 0 && e.seq > expected[0]) missing += e.seq - expected[0];
        expected[0] = e.seq + 1;
        continue;
      }
      // Two hands: the episode numbers each hand's event came with. Both hands' events arrive
      // interleaved and an overrun streak's two are alike (both hands' bits), so a hand's gaps
      // are the numbers between its lowest and highest that never came.
      const unsigned of = episode_hands(e, 0.0);
      if (of == 0) ++unattributed;
      for (std::size_t i = 0; i < hands_.size(); ++i) {
        if ((of & (1U << i)) != 0) seen[i].insert(e.seq);
      }
    }
    for (std::size_t i = 0; i < hands_.size() && hands_.size() == 2; ++i) {
      if (seen[i].empty()) continue;
      const std::uint64_t span = *seen[i].rbegin() - *seen[i].begin() + 1;
      if (span > seen[i].size()) {
        report_.notes.push_back(hands_[i].side + " hand: " + std::to_string(span - seen[i].size()) +
                                " of its fault episodes " + std::to_string(*seen[i].begin()) +
                                ".." + std::to_string(*seen[i].rbegin()) + " never arrived");
        missing += span - seen[i].size();
      }
    }
    if (unattributed > 0) {
      report_.notes.push_back(std::to_string(unattributed) +
                              " hapticd/fault events whose hand the daemon's log did not name");
    }
    if (missing > 0) {
      report_.failures.push_back(std::to_string(missing) +
                                 " hapticd/fault events missing between the ones received");
    }
  }
  if (!stale_to_zero_s_.empty()) {
    report_.stale_to_zero_max_s =
        *std::max_element(stale_to_zero_s_.begin(), stale_to_zero_s_.end());
    report_.stale_to_zero_p50_s = percentile(stale_to_zero_s_, 0.5);
  }
  auto fail = [&](std::string s) { report_.failures.push_back(std::move(s)); };
  if (report_.hangs > 0)
    fail(printf_text("hand_state stopped for over %g s ", opt_.hang_s) +
         std::to_string(report_.hangs) + " time(s) (longest " +
         std::to_string(report_.longest_silence_s) + " s)");
  if (report_.nan_samples > 0) fail(std::to_string(report_.nan_samples) + " samples with NaN");
  if (report_.force_over_limit > 0)
    fail(std::to_string(report_.force_over_limit) + " force commands above the device profile");
  // Without force the force checks prove nothing: the simulated wrist's scripted motion
  // (wrist.sim_motion) must have brought the hand onto the scene with forces enabled.
  if (report_.nonzero_force_samples == 0)
    fail("no nonzero force command in the whole run: the force checks saw only zeros");
  if (report_.forced_while_stale > 0)
    fail(std::to_string(report_.forced_while_stale) +
         " stale episodes without the force reaching zero");
  if (report_.stale_with_force > 0 && report_.stale_to_zero_max_s > opt_.stale_to_zero_goal_s)
    fail("stale to zero force took " + std::to_string(report_.stale_to_zero_max_s * 1e3) +
         " ms (goal " + std::to_string(opt_.stale_to_zero_goal_s * 1e3) + " ms)");
  if (report_.last_record_over_bound > 0)
    fail(std::to_string(report_.last_record_over_bound) +
         " faults took longer from the last good sample to zero force than the bound, by the "
         "daemon's own timing (max " +
         std::to_string(report_.last_record_to_zero_ms_max) + " ms)");
  if (report_.events_missing > 0)
    fail(std::to_string(report_.events_missing) +
         " faults with force present had no hapticd/fault event from the daemon");
  if (report_.daemon_events_dropped > 0)
    fail(std::to_string(report_.daemon_events_dropped) +
         " fault episodes the daemon could not report (its servo ring was full)");
  for (const auto& h : report_.topics) {
    if (h.received == 0 || !h.name.ends_with("hand_state")) continue;
    const double frac = static_cast<double>(h.lost) / static_cast<double>(h.received + h.lost);
    if (frac > opt_.max_gap_fraction) {
      // One hand: "hand_state: ..." as always; two: the side-keyed name.
      fail((hands_.size() == 1 ? std::string("hand_state") : h.name) + ": " +
           std::to_string(h.lost) + " samples lost (" + std::to_string(frac * 100) + " %)");
    }
  }
  if (report_.start.valid && report_.end.valid) {
    const double growth_mib =
        (static_cast<double>(report_.end.rss_kib) - static_cast<double>(report_.start.rss_kib)) /
        1024.0;
    if (growth_mib > opt_.max_rss_growth_mib)
      fail("resident memory grew by " + std::to_string(growth_mib) + " MiB");
    if (report_.end.fds > report_.start.fds)
      fail("file descriptors " + std::to_string(report_.start.fds) + " -> " +
           std::to_string(report_.end.fds));
    if (report_.end.threads > report_.start.threads)
      fail("threads " + std::to_string(report_.start.threads) + " -> " +
           std::to_string(report_.end.threads));
  } else if (report_.failures.empty()) {
    fail("no process figures (the daemon was not running at the start or the end)");
  }
}

}  // namespace detail

SoakReport run_soak(const SoakOptions& options) {
  std::unique_ptr<tools::NetnsPair> net;
  if (options.force_via == "udp-netns") {
    // Private addresses on a /30 of their own (tools/netns.hpp): nothing is routed.
    std::string why;
    net = tools::NetnsPair::create({"10.200.16.1", "10.200.16.2"}, why);
    if (!net) throw Unavailable("--force-via udp-netns: " + why);
  }
  detail::Soak s(options, std::move(net));
  return s.run();
}

}  // namespace hapticd::soak
