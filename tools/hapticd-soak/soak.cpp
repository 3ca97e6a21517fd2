#include "soak.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "hapticd/calibration/calibration_file.hpp"
#include "hapticd/daemon/dds/command.hpp"
#include "hapticd/daemon/dds/entity.hpp"
#include "hapticd/daemon/dds/topics.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/drivers/sim/glove_sensor_model.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"
#include "hapticd/drivers/sim/motion.hpp"

namespace hapticd::soak {
namespace fs = std::filesystem;
namespace dds = hapticd::daemon::dds;
using namespace std::chrono_literals;

namespace {

std::uint64_t now_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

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

// ---- the work folder, the daemon's configuration and calibration ------------------------------

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

/// config/hapticd-sim.ini with the soak's settings: every relative path made absolute (the copy
/// lives elsewhere), the glove link, the calibration file, the DDS domain and the demo scene.
/// The first DDS domain from `first` (cycling through 220..229) on which no hapticd publishes:
/// two soaks (or a soak and soak_test) on one domain would read each other's daemons, and the
/// pid-derived default collides one time in ten. A daemon is there when its latched status or a
/// hand state arrives within a second. Falls back to `first` when all ten are busy.
std::uint32_t unused_domain(std::uint32_t first, const std::string& dds_xml) {
  for (std::uint32_t k = 0; k < 10; ++k) {
    const std::uint32_t d = 220 + (first - 220 + k) % 10;
    dds::ParticipantConfig pc;
    pc.domain_id = d;
    pc.config = dds_xml;
    pc.name = "hapticd-soak-probe";
    dds::Participant p(pc);
    const auto status_topic = dds::make_topic<dds::DaemonStatusMsg>(p, dds::kStatusTopic);
    const auto hand_topic = dds::make_topic<dds::HandStateMsg>(p, dds::kHandStateTopic);
    dds::Reader<dds::DaemonStatusMsg> status(p, status_topic, dds::qos::latched());
    dds::Reader<dds::HandStateMsg> hand(p, hand_topic, dds::qos::state());
    bool busy = false;
    const auto end = std::chrono::steady_clock::now() + 1s;
    while (!busy && std::chrono::steady_clock::now() < end) {
      (void)hand.wait(50ms);
      busy = hand.take([](const dds::HandStateMsg&, const dds_sample_info_t&) {}) > 0 ||
             status.take([](const dds::DaemonStatusMsg&, const dds_sample_info_t&) {}) > 0;
    }
    if (!busy) return d;
  }
  return first;
}

std::string soak_config(const fs::path& config_dir, const std::map<std::string, std::string>& set) {
  const fs::path src = config_dir / "hapticd-sim.ini";
  std::ifstream in(src);
  if (!in) throw std::runtime_error(src.string() + ": cannot read");
  std::ostringstream out;
  std::string line;
  std::string section;
  std::map<std::string, bool> done;
  while (std::getline(in, line)) {
    const std::string t = trim(line);
    if (!t.empty() && t.front() == '[') {
      section = t.substr(1, t.find(']') - 1);
      out << line << "\n";
      continue;
    }
    const auto eq = t.find('=');
    if (t.empty() || t.front() == ';' || t.front() == '#' || eq == std::string::npos) {
      out << line << "\n";
      continue;
    }
    const std::string key = trim(t.substr(0, eq));
    std::string value = trim(t.substr(eq + 1));
    const auto semi = value.find(" ;");
    if (semi != std::string::npos) value = trim(value.substr(0, semi));
    const std::string full = section + "." + key;
    if (auto it = set.find(full); it != set.end()) {
      out << key << " = " << it->second << "\n";
      done[full] = true;
    } else if (!value.empty() && value.front() != '/' && fs::exists(config_dir / value) &&
               fs::is_regular_file(config_dir / value)) {
      out << key << " = " << (config_dir / value).string() << "\n";
    } else {
      out << line << "\n";
    }
  }
  for (const auto& [k, v] : set) {
    if (!done[k]) throw std::runtime_error(src.string() + ": has no key '" + k + "' to set");
  }
  return out.str();
}

void write_text(const fs::path& p, const std::string& text) {
  calib::write_file_atomically(p.string(), text);
}

/// The demo scene, or "" when there is none. Its meshes are generated by the build
/// (target demo-scene) into build/<preset>/config/scenes/ beside a copy of demo.ini, so that
/// copy (found from the daemon executable's folder) comes first; config/scenes/demo.ini is used
/// only when its meshes were generated in place.
std::string demo_scene(const fs::path& config_dir, const fs::path& hapticd_exe) {
  const fs::path candidates[] = {
      fs::absolute(hapticd_exe).parent_path().parent_path() / "config/scenes/demo.ini",
      config_dir / "scenes/demo.ini",
  };
  std::error_code ec;
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c, ec) &&
        fs::is_regular_file(c.parent_path() / "meshes/demo-sculpture.ply", ec)) {
      return c.string();
    }
  }
  return {};
}

// ---- the daemon as a child process ------------------------------------------------------------

class DaemonProcess {
 public:
  DaemonProcess(const std::string& exe, const std::vector<std::string>& args,
                const std::string& log_path, const std::string& cyclone_uri) {
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // the daemon never outlives the soak
      ::setenv("CYCLONEDDS_URI", cyclone_uri.c_str(), 1);
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, STDOUT_FILENO);
        ::dup2(fd, STDERR_FILENO);
        ::close(fd);
      }
      sigset_t none;
      sigemptyset(&none);
      ::sigprocmask(SIG_SETMASK, &none, nullptr);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(exe.c_str()));
      for (const auto& a : args)
        argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      ::_exit(127);
    }
  }
  ~DaemonProcess() {
    if (!exited_) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
    }
  }
  DaemonProcess(const DaemonProcess&) = delete;
  DaemonProcess& operator=(const DaemonProcess&) = delete;

  [[nodiscard]] pid_t pid() const { return pid_; }
  void signal(int sig) const {
    if (!exited_) ::kill(pid_, sig);
  }
  /// Non-blocking: the exit status (or 128 + signal) once it has exited.
  std::optional<int> poll_exit() {
    if (exited_) return status_;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      exited_ = true;
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      return status_;
    }
    return std::nullopt;
  }
  std::optional<int> wait_exit(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      if (auto s = poll_exit()) return s;
      std::this_thread::sleep_for(1ms);
    }
    return poll_exit();
  }
  void kill_now() {
    if (exited_) return;
    ::kill(pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    exited_ = true;
    status_ = 128 + SIGKILL;
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = -1;
};

ProcessSnapshot snapshot(pid_t pid) {
  ProcessSnapshot s;
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) s.rss_kib = std::stoull(line.substr(6));
    if (line.rfind("Threads:", 0) == 0) s.threads = std::stoi(line.substr(8));
  }
  const std::string fd_dir = "/proc/" + std::to_string(pid) + "/fd";
  if (DIR* d = ::opendir(fd_dir.c_str())) {
    while (dirent* e = ::readdir(d)) {
      if (e->d_name[0] != '.') ++s.fds;
    }
    ::closedir(d);
    s.valid = s.rss_kib > 0 && s.threads > 0;
  }
  return s;
}

// ---- what the soak's subscribers see ----------------------------------------------------------

struct SeqCounter {
  bool any = false;
  std::uint64_t last = 0;
  TopicReport r;
  void see(std::uint64_t seq) {
    ++r.received;
    if (any) {
      if (seq > last + 1) {
        ++r.gaps;
        r.lost += seq - last - 1;
      } else if (seq <= last) {
        ++r.out_of_order;
      }
    }
    if (!any || seq > last) last = seq;
    any = true;
  }
};

struct ForcePoint {
  std::uint64_t tick_ns;
  double magnitude_n;  // max of |wrist force| and the finger tensions
};

struct StaleEpisode {
  std::uint64_t start_tick_ns = 0;
  bool evaluated = false;
};

/// Everything the reader threads record, under one mutex (the soak is not real-time).
struct Observations {
  std::mutex mu;
  // hand_state
  SeqCounter hand_seq;
  std::uint64_t last_hand_arrival_ns = 0;
  bool stale = false;
  bool calibrated = false;
  std::uint64_t uncalibrated_since_ns = 0;  // last time an uncalibrated state arrived
  std::vector<StaleEpisode> episodes;
  std::uint64_t watch_after_ns = 0;  // recovery watch: first fresh state sampled after this
  std::uint64_t watch_hit_tick_ns = 0;
  std::uint64_t nan_samples = 0;
  // force_command
  SeqCounter force_seq;
  std::deque<ForcePoint> forces;  // recent history for the stale-to-zero measurement
  std::uint64_t force_over_limit = 0;
  std::uint64_t nonzero = 0;
  double max_wrist_n = 0.0;
  double max_finger_n = 0.0;
  std::string first_violation;
  // glove_raw
  SeqCounter glove_seq;
  std::uint64_t dropped_frames = 0, resyncs = 0, reconnects = 0;
  // diagnostics / status
  SeqCounter diag_seq;
  std::uint64_t ticks_total = 0, overruns_total = 0, publish_drops = 0;
  double wakeup_p99_max_us = 0.0;
  bool status_seen = false;
  bool status_calibrated = false;
  bool status_forces = false;
  std::string status_state;
};

constexpr std::size_t kForceHistory = 30'000;  // 30 s at 1 kHz

class Subscribers {
 public:
  Subscribers(const dds::Participant& p, Observations& obs, double wrist_limit_n,
              double finger_limit_n)
      : obs_(obs),
        wrist_limit_n_(wrist_limit_n),
        finger_limit_n_(finger_limit_n),
        hand_topic_(dds::make_topic<dds::HandStateMsg>(p, dds::kHandStateTopic)),
        force_topic_(dds::make_topic<dds::ForceCommandMsg>(p, dds::kForceCommandTopic)),
        glove_topic_(dds::make_topic<dds::GloveRawMsg>(p, dds::kGloveRawTopic)),
        diag_topic_(dds::make_topic<dds::LoopDiagnosticsMsg>(p, dds::kDiagnosticsTopic)),
        status_topic_(dds::make_topic<dds::DaemonStatusMsg>(p, dds::kStatusTopic)),
        // Best-effort like the writers, but a deep history so that a busy soak process does not
        // lose samples in its own reader (gaps then mean the daemon or the network lost them).
        hand_(p, hand_topic_, dds::qos::state().keep_last(2048)),
        force_(p, force_topic_, dds::qos::state().keep_last(2048)),
        glove_(p, glove_topic_, dds::qos::state().keep_last(512)),
        diag_(p, diag_topic_, dds::qos::latched().keep_last(16)),
        status_(p, status_topic_, dds::qos::latched()) {
    threads_.emplace_back([this] { loop_hand(); });
    threads_.emplace_back([this] { loop_force(); });
    threads_.emplace_back([this] { loop_other(); });
  }
  ~Subscribers() { stop(); }
  Subscribers(const Subscribers&) = delete;
  Subscribers& operator=(const Subscribers&) = delete;

  void stop() {
    stop_.store(true);
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
  }

 private:
  void loop_hand() {
    while (!stop_.load()) {
      if (!hand_.wait(20ms)) continue;
      hand_.take(
          [this](const dds::HandStateMsg& m, const dds_sample_info_t&) {
            const std::uint64_t t = now_ns();
            std::lock_guard lk(obs_.mu);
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
            obs_.stale = m.stale;
            obs_.calibrated = m.calibrated;
            if (!m.calibrated) obs_.uncalibrated_since_ns = t;
            if (obs_.watch_after_ns != 0 && obs_.watch_hit_tick_ns == 0 && !m.stale &&
                m.calibrated && m.sample_time_ns > obs_.watch_after_ns &&
                m.tick_time_ns > obs_.watch_after_ns) {
              obs_.watch_hit_tick_ns = m.tick_time_ns;
            }
          },
          64);
    }
  }

  void loop_force() {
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

  void loop_other() {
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

  Observations& obs_;
  double wrist_limit_n_;
  double finger_limit_n_;
  dds::Topic hand_topic_, force_topic_, glove_topic_, diag_topic_, status_topic_;
  dds::Reader<dds::HandStateMsg> hand_;
  dds::Reader<dds::ForceCommandMsg> force_;
  dds::Reader<dds::GloveRawMsg> glove_;
  dds::Reader<dds::LoopDiagnosticsMsg> diag_;
  dds::Reader<dds::DaemonStatusMsg> status_;
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

/// Clients that come and go: a participant with readers on the state topics. `slow`: takes one
/// sample per period instead of draining (a subscriber that cannot keep up).
class ExtraSubscriber {
 public:
  ExtraSubscriber(const dds::ParticipantConfig& cfg, int index)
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

  /// Takes at most one sample of each topic; returns how many arrived.
  int take_one() {
    int n = 0;
    n += std::max(0, hand_.take([](const auto&, const auto&) {}, 1));
    n += std::max(0, force_.take([](const auto&, const auto&) {}, 1));
    n += std::max(0, status_.take([](const auto&, const auto&) {}, 1));
    return n;
  }
  [[nodiscard]] bool matched() const { return hand_.matched() > 0 && force_.matched() > 0; }

 private:
  dds::Participant participant_;
  dds::Topic hand_topic_, force_topic_, status_topic_;
  dds::Reader<dds::HandStateMsg> hand_;
  dds::Reader<dds::ForceCommandMsg> force_;
  dds::Reader<dds::DaemonStatusMsg> status_;
};

// ---- the run ----------------------------------------------------------------------------------

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::llround(q * static_cast<double>(v.size() - 1)));
  return v[i];
}

class Soak {
 public:
  explicit Soak(const SoakOptions& o) : opt_(o), rng_(o.seed) { report_.options = o; }
  SoakReport run();

 private:
  void set_up();
  bool wait_running();
  void fault(const std::string& kind);
  void finish_fault(FaultRecord& f, std::uint64_t start_ns, std::uint64_t end_ns,
                    double wait_s = 3.0);
  void evaluate_stale_episodes();
  /// Whether the hand is stale as a fault is injected, and since when (fault_stale_since_ns_).
  void note_stale_at_start(FaultRecord& f);
  std::uint64_t fault_stale_since_ns_ = 0;
  void measure_fault_to_zero(FaultRecord& f, std::uint64_t start_ns);
  void watch_daemon();  // crash and hang detection, between steps
  void pause(double s);
  void tear_down();
  [[nodiscard]] double since_start_s(std::uint64_t t) const {
    return static_cast<double>(t - t0_ns_) * 1e-9;
  }
  [[nodiscard]] bool time_left(double s) const {
    return since_start_s(now_ns()) + s < opt_.duration_s;
  }

  SoakOptions opt_;
  std::mt19937_64 rng_;
  SoakReport report_;
  fs::path work_;
  bool own_work_ = false;
  fs::path cal_path_;
  std::string cal_good_, cal_alt_;
  std::string cal_current_;  // the content the daemon should have in force
  dds::ParticipantConfig pcfg_;
  std::unique_ptr<sim::SimGloveServer> glove_;
  std::unique_ptr<DaemonProcess> daemon_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::CommandClient> client_;
  Observations obs_;
  std::unique_ptr<Subscribers> subs_;
  std::uint64_t t0_ns_ = 0;
  std::vector<double> stale_to_zero_s_;
  std::uint64_t device_fault_count_ = 0;  // alternates the wrist and the fingers
  bool silent_ = false;                   // inside a silence counted as a hang
  bool dead_ = false;
};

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
    opt_.domain_id = unused_domain(220 + static_cast<std::uint32_t>(::getpid()) % 10,
                                   (config_dir / "dds/cyclonedds-loopback.xml").string());
  }
  report_.options.domain_id = opt_.domain_id;

  // Device limits, from the same profiles the daemon loads.
  const auto wrist = drivers::load_force_device_profile((config_dir / "devices/cyberforce.ini"));
  const auto fingers = drivers::load_force_device_profile((config_dir / "devices/cybergrasp.ini"));
  report_.wrist_limit_n = wrist.max_force_n;
  report_.finger_limit_n = fingers.max_force_n;

  // The simulated glove and the calibration that fits it.
  sim::GloveSimConfig gcfg;
  gcfg.sensor_count = 22;
  gcfg.seed = opt_.seed;
  gcfg.realtime_priority = 60;  // the simulated glove streams like hardware, even under load
  const auto model = sim::GloveSensorModel::random_glove(gcfg.seed, gcfg.sensor_count, 8);
  auto soak_calibration = [&](double scale) {
    auto cal = sim::truth_calibration(model, scale);
    cal.meta.user = "soak";
    cal.meta.created_utc = utc_now();
    return calib::format_calibration(cal);
  };
  cal_good_ = soak_calibration(1.0);
  cal_alt_ = soak_calibration(1.02);
  cal_path_ = work_ / "calibration.ini";
  write_text(cal_path_, cal_good_);
  cal_current_ = cal_good_;
  glove_ =
      std::make_unique<sim::SimGloveServer>(gcfg, std::make_shared<sim::RandomMotion>(opt_.seed));
  glove_->serve_pty((work_ / "glove").string());

  const std::string dds_xml = (config_dir / "dds/cyclonedds-loopback.xml").string();
  std::map<std::string, std::string> set{
      {"glove.device", (work_ / "glove").string()},
      {"glove.calibration_file", cal_path_.string()},
      {"dds.domain_id", std::to_string(opt_.domain_id)},
      {"dds.config_file", dds_xml},
  };
  const std::string scene = demo_scene(config_dir, opt_.hapticd_path);
  if (!scene.empty()) {
    set["touch.scene"] = scene;
  } else {
    report_.notes.emplace_back(
        "no generated demo scene (build target demo-scene): running without touch");
  }
  write_text(work_ / "hapticd.ini", soak_config(config_dir, set));

  pcfg_.domain_id = opt_.domain_id;
  pcfg_.config = dds_xml;
  pcfg_.name = "hapticd-soak";
  participant_ = std::make_unique<dds::Participant>(pcfg_);
  subs_ = std::make_unique<Subscribers>(*participant_, obs_, report_.wrist_limit_n,
                                        report_.finger_limit_n);
  client_ = std::make_unique<dds::CommandClient>(*participant_, "hapticd-soak");

  t0_ns_ = now_ns();
  daemon_ = std::make_unique<DaemonProcess>(
      opt_.hapticd_path,
      std::vector<std::string>{"--config", (work_ / "hapticd.ini").string(), "--status-file",
                               (work_ / "status").string()},
      (work_ / "hapticd.log").string(), "file://" + dds_xml);
  report_.daemon_started = true;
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
  if (obs_.last_hand_arrival_ns == 0) return;
  const double silence = static_cast<double>(now_ns() - obs_.last_hand_arrival_ns) * 1e-9;
  report_.longest_silence_s = std::max(report_.longest_silence_s, silence);
  if (silence > 1.0 && !silent_) {
    silent_ = true;
    ++report_.hangs;
  } else if (silence < 1.0) {
    silent_ = false;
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
  // Up and publishing: a fresh calibrated hand state within 15 s.
  {
    std::lock_guard lk(obs_.mu);
    obs_.watch_after_ns = now_ns();
    obs_.watch_hit_tick_ns = 0;
  }
  const auto end = now_ns() + 15'000'000'000ULL;
  while (now_ns() < end && !dead_) {
    {
      std::lock_guard lk(obs_.mu);
      if (obs_.watch_hit_tick_ns != 0) return true;
    }
    std::this_thread::sleep_for(20ms);
    watch_daemon();
  }
  std::lock_guard lk(obs_.mu);
  if (obs_.hand_seq.r.received == 0) {
    report_.failures.emplace_back(
        "no hand_state sample within 15 s of starting the daemon (does it publish over DDS?)");
  } else {
    report_.failures.emplace_back(
        "hand_state arrives but never fresh and calibrated within 15 s (stale or uncalibrated)");
  }
  return false;
}

void Soak::finish_fault(FaultRecord& f, std::uint64_t start_ns, std::uint64_t end_ns,
                        double wait_s) {
  const std::uint64_t stale_since_ns = fault_stale_since_ns_;
  // Recovered: a fresh (non-stale, calibrated) state computed from a record sampled after the
  // fault ended.
  {
    std::lock_guard lk(obs_.mu);
    obs_.watch_after_ns = end_ns;
    obs_.watch_hit_tick_ns = 0;
  }
  const auto deadline = end_ns + static_cast<std::uint64_t>(wait_s * 1e9);
  std::uint64_t hit = 0;
  while (now_ns() < deadline && !dead_) {
    {
      std::lock_guard lk(obs_.mu);
      hit = obs_.watch_hit_tick_ns;
    }
    if (hit != 0) break;
    std::this_thread::sleep_for(5ms);
    watch_daemon();
  }
  f.recovered = hit != 0;
  if (f.recovered) f.recovery_s = static_cast<double>(hit - end_ns) * 1e-9;
  {
    std::lock_guard lk(obs_.mu);
    for (const auto& e : obs_.episodes) {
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
    char buf[96];
    std::snprintf(buf, sizeof buf, "already stale at injection (since %.0f ms before)",
                  -f.detect_s * 1e3);
    f.note += (f.note.empty() ? "" : "; ") + std::string(buf);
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
  for (auto& e : obs_.episodes) {
    if (e.evaluated) continue;
    // The force just before the episode, and the first zero at or after its first stale tick.
    double before = 0.0;
    std::optional<std::uint64_t> zero_at;
    bool have_after = false;
    for (const auto& p : obs_.forces) {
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
    if (!zero_at && obs_.forces.back().tick_ns < e.start_tick_ns + 200'000'000ULL) continue;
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
  for (const auto& e : obs_.episodes) {
    if (e.start_tick_ns >= start_ns) {
      ep = &e;
      break;
    }
  }
  if (ep == nullptr) return;
  double before = 0.0;
  std::optional<std::uint64_t> zero_at;
  for (const auto& p : obs_.forces) {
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

void Soak::note_stale_at_start(FaultRecord& f) {
  std::lock_guard lk(obs_.mu);
  f.stale_at_start = obs_.stale && !obs_.episodes.empty();
  fault_stale_since_ns_ = f.stale_at_start ? obs_.episodes.back().start_tick_ns : 0;
}

void Soak::fault(const std::string& kind) {
  FaultRecord f;
  f.kind = kind;
  std::uint64_t start = now_ns();
  f.at_s = since_start_s(start);
  note_stale_at_start(f);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto uniform = [&](double a, double b) { return a + (b - a) * u01(rng_); };
  std::uint64_t end = start;

  if (kind == "glove_unplug") {
    f.detail = uniform(0.3, 1.0);
    glove_->unplug();
    pause(f.detail);
    glove_->replug();
    end = now_ns();
    finish_fault(f, start, end);
    if (!f.stale_seen) {
      f.ok = false;
      f.note += (f.note.empty() ? "" : "; ") + std::string("unplugged but never stale");
    }
  } else if (kind == "glove_stall") {
    f.detail = uniform(0.2, 0.6);
    glove_->stall_for(static_cast<std::uint64_t>(f.detail * 1e9));
    pause(f.detail);
    end = now_ns();
    finish_fault(f, start, end);
    if (!f.stale_seen) {
      f.ok = false;
      f.note += (f.note.empty() ? "" : "; ") + std::string("stalled but never stale");
    }
  } else if (kind == "glove_garbage") {
    std::uint64_t dropped0 = 0;
    {
      std::lock_guard lk(obs_.mu);
      dropped0 = obs_.dropped_frames + obs_.resyncs;
    }
    f.detail = std::floor(uniform(64, 2048));
    glove_->inject_garbage(static_cast<std::size_t>(f.detail));
    finish_fault(f, start, start);
    pause(0.3);
    std::lock_guard lk(obs_.mu);
    // Appended: finish_fault's verdict (say, a late recovery) stays in the note.
    f.note = "driver dropped+resynced +" +
             std::to_string(obs_.dropped_frames + obs_.resyncs - dropped0) +
             (f.note.empty() ? "" : "; " + f.note);
  } else if (kind == "glove_dropped_bytes") {
    std::uint64_t dropped0 = 0;
    {
      std::lock_guard lk(obs_.mu);
      dropped0 = obs_.dropped_frames;
    }
    f.detail = std::floor(uniform(1, 20));
    glove_->drop_bytes(static_cast<std::size_t>(f.detail));
    finish_fault(f, start, start);
    pause(0.3);
    std::lock_guard lk(obs_.mu);
    f.note = "driver dropped frames +" + std::to_string(obs_.dropped_frames - dropped0) +
             (f.note.empty() ? "" : "; " + f.note);
  } else if (kind == "subscriber_burst") {
    f.detail = std::floor(uniform(4, 10));
    std::vector<std::unique_ptr<ExtraSubscriber>> extra;
    try {
      for (int i = 0; i < static_cast<int>(f.detail); ++i)
        extra.push_back(std::make_unique<ExtraSubscriber>(pcfg_, i));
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
    end = now_ns();
    finish_fault(f, start, end);
  } else if (kind == "slow_subscriber") {
    f.detail = 3.0;
    std::uint64_t rx0 = 0;
    {
      std::lock_guard lk(obs_.mu);
      rx0 = obs_.hand_seq.r.received;
    }
    try {
      ExtraSubscriber slow(pcfg_, 99);
      const auto until = now_ns() + static_cast<std::uint64_t>(f.detail * 1e9);
      while (now_ns() < until && !dead_) {
        (void)slow.take_one();
        pause(0.25);
      }
    } catch (const std::exception& e) {
      f.ok = false;
      f.note = std::string("could not create the slow subscriber: ") + e.what();
    }
    end = now_ns();
    std::uint64_t rx1 = 0;
    {
      std::lock_guard lk(obs_.mu);
      rx1 = obs_.hand_seq.r.received;
    }
    const double rate = static_cast<double>(rx1 - rx0) / (static_cast<double>(end - start) * 1e-9);
    char buf[96];
    std::snprintf(buf, sizeof buf, "our hand_state rate meanwhile %.0f Hz", rate);
    if (f.note.empty()) f.note = buf;
    finish_fault(f, start, end);
  } else if (kind == "sighup_corrupt_calibration") {
    // A truncated file (no [end]) then garbage: the reload must be refused, the old one kept.
    write_text(cal_path_, (u01(rng_) < 0.5 ? cal_good_.substr(0, cal_good_.size() / 2)
                                           : std::string("\x01\xff garbage = [[[\n", 17)));
    daemon_->signal(SIGHUP);
    pause(0.5);
    write_text(cal_path_, cal_current_);
    end = now_ns();
    finish_fault(f, start, end);
    std::lock_guard lk(obs_.mu);
    const bool kept = obs_.uncalibrated_since_ns < start;
    if (!kept) f.ok = false;
    f.note = std::string(kept ? "bad file refused, calibration kept"
                              : "the hand became uncalibrated after a bad reload") +
             (f.note.empty() ? "" : "; " + f.note);
  } else if (kind == "calibration_replaced") {
    cal_current_ = cal_current_ == cal_good_ ? cal_alt_ : cal_good_;
    write_text(cal_path_, cal_current_);
    const auto reply = client_->call(dds::kCmdReloadCalibration, "", 3s);
    end = now_ns();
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
    finish_fault(f, start, end);
    f.ok = f.ok && ok_before;
    std::lock_guard lk(obs_.mu);
    if (obs_.uncalibrated_since_ns >= start) {
      f.ok = false;
      f.note += "; hand uncalibrated during the replacement";
    }
  } else if (kind == "force_device_fault") {
    // A simulated CyberForce or CyberGrasp fault (like an e-stop) for 0.1..0.4 s, through the
    // daemon's sim_fault command: the hand goes stale, the force to zero, then back.
    const std::string device = device_fault_count_++ % 2 == 0 ? "wrist" : "fingers";
    f.detail = uniform(0.1, 0.4);
    // Injected while a force is rendered (waiting up to 10 s for one: the wrist's scripted
    // motion touches the scene for about half its loop), so the to-zero check has a force to
    // see go to zero.
    const auto wait_end = now_ns() + 10'000'000'000ULL;
    auto forced_now = [&] {
      std::lock_guard lk(obs_.mu);
      return !obs_.forces.empty() && obs_.forces.back().magnitude_n > 0.0;
    };
    while (!forced_now() && now_ns() < wait_end && !dead_)
      pause(0.02);
    start = now_ns();
    f.at_s = since_start_s(start);
    note_stale_at_start(f);
    const auto ms = static_cast<unsigned>(std::lround(f.detail * 1000.0));
    ++report_.device_faults;
    const auto reply = client_->call(dds::kCmdSimFault, device + " " + std::to_string(ms), 3s);
    f.note = device;
    if (!reply || !reply->ok) {
      f.ok = false;
      f.note += ": sim_fault " + (reply ? reply->message : std::string("no reply"));
      end = now_ns();
    } else {
      pause(f.detail);
      end = now_ns();  // the fault ended by now (it started before the reply)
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
      char buf[96];
      std::snprintf(buf, sizeof buf, "; force before %.2f N, zero after %.1f ms", f.force_before_n,
                    f.to_zero_s * 1e3);
      f.note += buf;
    }
  } else {
    throw std::logic_error("unknown fault " + kind);
  }
  if (!f.ok) {
    report_.failures.push_back("fault " + f.kind + " at " + std::to_string(f.at_s) +
                               " s: " + f.note);
  }
  if (opt_.verbose) {
    std::fprintf(stderr, "soak: %7.2f s %-28s recovered=%d in %.3f s stale=%d %s\n", f.at_s,
                 f.kind.c_str(), f.recovered ? 1 : 0, f.recovery_s, f.stale_seen ? 1 : 0,
                 f.note.c_str());
  }
  report_.faults.push_back(std::move(f));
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
        const auto st2 = daemon_->wait_exit(3.0);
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
          daemon_->kill_now();
          report_.failures.emplace_back("daemon still running 3 s after SIGTERM (killed)");
        }
      }
    }
  }
  if (subs_) subs_->stop();
  client_.reset();
  subs_.reset();
  participant_.reset();
  if (glove_) glove_->stop();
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
    set_up();
    if (wait_running()) {
      const auto reply = client_->call(dds::kCmdEnableForces, "", 5s);
      if (!reply || !reply->ok) {
        report_.failures.push_back("enable_forces: " +
                                   (reply ? reply->message : std::string("no reply")));
      }
      pause(2.0);  // warm-up: discovery, ramp-in, allocations that happen once
      report_.start = snapshot(daemon_->pid());
      // The schedule: every kind once per round, rounds shuffled by the seed.
      const std::vector<std::string> kinds{
          "glove_unplug",         "glove_garbage",    "glove_dropped_bytes",
          "glove_stall",          "subscriber_burst", "sighup_corrupt_calibration",
          "calibration_replaced", "slow_subscriber",  "force_device_fault"};
      std::vector<std::string> bag;
      const double kTail = 3.0;
      std::uniform_real_distribution<double> gap(0.5 * opt_.fault_gap_s, 1.5 * opt_.fault_gap_s);
      while (!dead_ && time_left(kTail + 5.0)) {
        if (bag.empty()) {
          bag = kinds;
          std::shuffle(bag.begin(), bag.end(), rng_);
        }
        fault(bag.back());
        bag.pop_back();
        pause(gap(rng_));
      }
      // Quiet tail, then the end-of-run figures.
      pause(std::max(kTail, opt_.duration_s - since_start_s(now_ns())));
      evaluate_stale_episodes();
      if (!dead_) report_.end = snapshot(daemon_->pid());
    }
  } catch (const std::exception& e) {
    report_.failures.push_back(std::string("soak set-up or run error: ") + e.what());
  }
  report_.ran_s = t0_ns_ != 0 ? since_start_s(now_ns()) : 0.0;
  tear_down();

  // Figures and verdicts.
  {
    std::lock_guard lk(obs_.mu);
    auto topic = [](const char* n, const SeqCounter& c) {
      TopicReport t = c.r;
      t.name = n;
      return t;
    };
    report_.topics = {
        topic("hapticd/hand_state", obs_.hand_seq), topic("hapticd/force_command", obs_.force_seq),
        topic("hapticd/glove_raw", obs_.glove_seq), topic("hapticd/diagnostics", obs_.diag_seq)};
    report_.nan_samples = obs_.nan_samples;
    report_.force_over_limit = obs_.force_over_limit;
    report_.force_samples = obs_.force_seq.r.received;
    report_.nonzero_force_samples = obs_.nonzero;
    report_.max_wrist_force_n = obs_.max_wrist_n;
    report_.max_finger_tension_n = obs_.max_finger_n;
    report_.ticks_total = obs_.ticks_total;
    report_.overruns_total = obs_.overruns_total;
    report_.publish_drops = obs_.publish_drops;
    report_.wakeup_p99_max_us = obs_.wakeup_p99_max_us;
    if (!obs_.first_violation.empty()) report_.notes.push_back(obs_.first_violation);
  }
  if (!stale_to_zero_s_.empty()) {
    report_.stale_to_zero_max_s =
        *std::max_element(stale_to_zero_s_.begin(), stale_to_zero_s_.end());
    report_.stale_to_zero_p50_s = percentile(stale_to_zero_s_, 0.5);
  }
  auto fail = [&](std::string s) { report_.failures.push_back(std::move(s)); };
  if (report_.hangs > 0)
    fail("hand_state stopped for over 1 s " + std::to_string(report_.hangs) + " time(s) (longest " +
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
  if (!report_.topics.empty() && report_.topics[0].received > 0) {
    const auto& h = report_.topics[0];
    const double frac = static_cast<double>(h.lost) / static_cast<double>(h.received + h.lost);
    if (frac > opt_.max_gap_fraction)
      fail("hand_state: " + std::to_string(h.lost) + " samples lost (" +
           std::to_string(frac * 100) + " %)");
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
  return report_;
}

}  // namespace

SoakReport run_soak(const SoakOptions& options) {
  Soak s(options);
  return s.run();
}

}  // namespace hapticd::soak
