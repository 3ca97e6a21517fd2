// hapticd-force-bridge: serves one force device, opened through any force-device plug-in (the
// `sim` one in tests, a vendor adapter next to a real unit), to the `udp` plug-in of a hapticd on
// another host, over the protocol of hapticd/force_control/udp_protocol.hpp
// (docs/FORCE_DEVICES.md, "The UDP protocol").
//
// The device is opened with hapticd's own loader (daemon/src/force_plugin.cpp), so the bridge
// applies the same refusals and the same per-call checks: forces clamped to the profile, a bad
// pose or an overrunning call an error. Each COMMAND is answered when it arrives (device written,
// pose read, STATE sent); each period of the profile's rate the watchdog runs (no command for
// --watchdog-periods periods: the device is commanded zero and the session is over) and a period
// without a command still writes the device and sends a STATE. Events go to stdout,
// one line each, prefixed "bridge: ".
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>

#include "force_plugin.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/force_control/udp_protocol.hpp"
#include "hapticd/tools/cli.hpp"
#include "hapticd/tools/stop_signal.hpp"

namespace {

namespace udp = hapticd::force::udp;
using hapticd::daemon::DeviceHealth;
using hapticd::daemon::DeviceStatus;

using hapticd::drivers::monotonic_ns;

/// SIGUSR1 (--sigusr1-fault-ms): a device fault is asked for; the loop injects it.
volatile sig_atomic_t g_fault_asked = 0;
extern "C" void on_sigusr1(int /*sig*/) {
  g_fault_asked = 1;
}

void event(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void event(const char* fmt, ...) {
  std::fputs("bridge: ", stdout);
  va_list ap;
  va_start(ap, fmt);
  std::vprintf(fmt, ap);
  va_end(ap);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

std::string address(const sockaddr_in& a) {
  std::array<char, INET_ADDRSTRLEN> b{};
  inet_ntop(AF_INET, &a.sin_addr, b.data(), b.size());
  return std::string(b.data()) + ":" + std::to_string(ntohs(a.sin_port));
}

bool same_peer(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

struct Options {
  std::string plugin;
  std::string plugin_config;
  std::string profile;
  std::string listen = "0.0.0.0:7510";
  std::string port_file;
  std::uint32_t watchdog_periods = 10;
  std::uint32_t call_budget_us = 500;
  std::uint32_t sigusr1_fault_ms = 0;  ///< 0: SIGUSR1 is not taken
};

class Bridge {
 public:
  explicit Bridge(const Options& o)
      : opt_(o), profile_(hapticd::drivers::load_force_device_profile(o.profile)) {
    wrist_ = profile_.kind == hapticd::drivers::ForceDeviceKind::kWrist;
    kind_ = wrist_ ? udp::kWrist : udp::kFingers;
    if (!(profile_.loop_rate_hz >= 10.0 && profile_.loop_rate_hz <= 10'000.0)) {
      throw std::runtime_error(o.profile + ": loop_rate_hz must be 10..10000 for the bridge");
    }
    period_ns_ = static_cast<std::uint64_t>(1e9 / profile_.loop_rate_hz);
    hapticd::daemon::PluginSpec spec;
    spec.section = wrist_ ? "wrist" : "fingers";
    spec.source = "hapticd-force-bridge --plugin";
    spec.plugin = o.plugin;
    spec.config = o.plugin_config;
    spec.config_dir = std::filesystem::current_path().string();
    spec.call_budget_us = o.call_budget_us;
    const bool bare =
        o.plugin.find('/') == std::string::npos && o.plugin.find(".so") == std::string::npos;
    spec.path = bare ? hapticd::daemon::resolve_plugin_path(o.plugin)
                     : std::filesystem::absolute(o.plugin).string();
    if (spec.path.empty()) {
      throw std::runtime_error("--plugin '" + o.plugin + "': no hapticd-force-" + o.plugin +
                               ".so next to this executable or in the plug-in folder");
    }
    if (wrist_) {
      auto opened = hapticd::daemon::open_wrist_plugin(spec, profile_);
      wrist_link_ = std::move(opened.link);
      inject_fault_ = std::move(opened.inject_fault);
    } else {
      auto opened = hapticd::daemon::open_finger_plugin(spec, profile_);
      finger_link_ = std::move(opened.link);
      inject_fault_ = std::move(opened.inject_fault);
    }
    if (o.sigusr1_fault_ms > 0 && !inject_fault_) {
      throw std::runtime_error("--sigusr1-fault-ms: the plug-in '" + o.plugin +
                               "' has no fault hook (inject_fault is NULL)");
    }
    open_socket();
  }

  ~Bridge() {
    if (session_ != 0) send_bye();
    zero_device();
    if (wrist_link_) wrist_link_->close();
    if (finger_link_) finger_link_->close();
    if (fd_ >= 0) ::close(fd_);
  }
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  /// Waits on the socket until the next period's deadline: a COMMAND is applied and answered
  /// at once (the device written, its pose read, the STATE sent: the transport delay is the
  /// network's, not the loop's phase); at each deadline the watchdog runs and, when no command
  /// came in that period, the device is written (the held force, or zero) and a STATE sent anyway
  /// (so a lost command does not also starve the plug-in's watchdog).
  void run() {
    std::uint64_t next = monotonic_ns() + period_ns_;
    std::uint64_t next_report = next + 1'000'000'000;
    while (!hapticd::tools::stop_requested()) {
      std::uint64_t t = monotonic_ns();
      if (g_fault_asked != 0) {
        g_fault_asked = 0;
        inject_fault_(static_cast<std::uint64_t>(opt_.sigusr1_fault_ms) * 1'000'000);
        event("device: fault injected (SIGUSR1) for %u ms",
              static_cast<unsigned>(opt_.sigusr1_fault_ms));
      }
      if (t >= next) {
        periodic(t);
        next += period_ns_;
        if (t > next + 10 * period_ns_) next = t + period_ns_;  // far behind: resync
        if (t >= next_report) {
          next_report = t + 1'000'000'000;
          report();
        }
        continue;
      }
      const std::uint64_t wait = next - t;
      const timespec ts{static_cast<time_t>(wait / 1'000'000'000),
                        static_cast<long>(wait % 1'000'000'000)};
      pollfd pfd{fd_, POLLIN, 0};
      if (ppoll(&pfd, 1, &ts, nullptr) > 0) {
        t = monotonic_ns();
        answer_ = false;
        drain(t);
        if (answer_) {
          write_device();
          read_device();
          if (session_ != 0) send_state();
          answered_ = true;
        }
      }
    }
    report();
  }

 private:
  void open_socket() {
    std::string_view host;
    std::uint16_t port = 0;
    if (!udp::split_host_port(opt_.listen, host, port)) {
      throw std::runtime_error("--listen '" + opt_.listen + "': must be ADDR:PORT");
    }
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    if (inet_pton(AF_INET, std::string(host).c_str(), &a.sin_addr) != 1) {
      throw std::runtime_error("--listen '" + opt_.listen + "': not a numeric IPv4 address");
    }
    fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
      throw std::runtime_error("--listen '" + opt_.listen + "': bind: " + std::strerror(errno));
    }
    socklen_t len = sizeof a;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    event("listening on %s: %s device %s (%s), plug-in %s, %u us period, watchdog %u periods",
          address(a).c_str(), wrist_ ? "wrist" : "finger", profile_.model.c_str(),
          opt_.profile.c_str(), opt_.plugin.c_str(), static_cast<unsigned>(period_ns_ / 1000),
          static_cast<unsigned>(opt_.watchdog_periods));
    if (!opt_.port_file.empty()) {
      const std::string tmp = opt_.port_file + ".tmp";
      std::ofstream(tmp) << ntohs(a.sin_port) << "\n";
      std::filesystem::rename(tmp, opt_.port_file);
    }
  }

  void periodic(std::uint64_t t) {
    if (session_ != 0 && t - last_command_ns_ > watchdog_ns()) {
      const std::array<double, 5> was = command_.force_n;
      command_ = udp::Command{};
      zero_device();
      event(
          "watchdog: no command in session %08x for %u periods (last %.3f ms before this "
          "zero; was %.3f %.3f %.3f %.3f %.3f N): device commanded zero, session over",
          session_, static_cast<unsigned>(opt_.watchdog_periods),
          static_cast<double>(t - last_command_ns_) / 1e6, was[0], was[1], was[2], was[3], was[4]);
      ++watchdog_trips_;
      session_ = 0;
    }
    if (!answered_) {
      write_device();
      read_device();
      if (session_ != 0) send_state();
    }
    answered_ = false;
  }

  [[nodiscard]] std::uint64_t watchdog_ns() const noexcept {
    return std::uint64_t{opt_.watchdog_periods} * period_ns_;
  }

  void write_device() {
    if (wrist_) {
      const Eigen::Vector3d f(command_.force_n[0], command_.force_n[1], command_.force_n[2]);
      (void)wrist_link_->write_force(session_ != 0 ? f : Eigen::Vector3d::Zero());
      applied_ = session_ != 0 ? command_.force_n : std::array<double, 5>{};
    } else {
      std::array<double, hapticd::daemon::kFingerCount> tn{};
      if (session_ != 0) std::copy_n(command_.force_n.begin(), tn.size(), tn.begin());
      device_status_ = finger_link_->write_tensions(tn);
      applied_ = session_ != 0 ? command_.force_n : std::array<double, 5>{};
    }
  }

  void zero_device() {
    if (wrist_link_) (void)wrist_link_->write_force(Eigen::Vector3d::Zero());
    if (finger_link_) (void)finger_link_->write_tensions({});
    applied_ = {};
  }

  void read_device() {
    if (!wrist_) return;
    hapticd::daemon::WristSample w;
    device_status_ = wrist_link_->read_pose(w);
    if (device_status_ == DeviceStatus::kOk) {
      const Eigen::Quaterniond q(w.pose.linear());
      last_pose_.position_m = {w.pose.translation().x(), w.pose.translation().y(),
                               w.pose.translation().z()};
      last_pose_.orientation_wxyz = {q.w(), q.x(), q.y(), q.z()};
      sample_time_ns_ = w.time_ns;
    }
  }

  [[nodiscard]] std::uint32_t health_code() const noexcept {
    const DeviceHealth h = wrist_ ? wrist_link_->health() : finger_link_->health();
    if (h == DeviceHealth::kError || device_status_ == DeviceStatus::kError)
      return udp::kHealthError;
    return h == DeviceHealth::kOk && device_status_ == DeviceStatus::kOk ? udp::kHealthOk
                                                                         : udp::kHealthConnecting;
  }

  void send_state() {
    udp::State s = last_pose_;
    s.health = health_code();
    s.echo_seq = echo_seq_;
    s.echo_send_time_ns = echo_send_ns_;
    s.applied_n = applied_;
    const udp::Header h = header(udp::Type::kState);
    s.echo_hold_ns = echo_arrival_ns_ != 0 ? h.send_time_ns - echo_arrival_ns_ : 0;
    s.sample_age_ns = sample_time_ns_ != 0 && h.send_time_ns > sample_time_ns_
                          ? h.send_time_ns - sample_time_ns_
                          : 0;
    if (s.health == udp::kHealthError) udp::put_text(s.reason, "the bridged device is in error");
    sendto_peer(udp::encode(h, s, tx_));
  }

  udp::Header header(udp::Type t) noexcept {
    return udp::next_header(t, session_, tx_seq_, monotonic_ns());
  }

  void sendto_peer(std::size_t len) { sendto_addr(peer_, len); }
  void sendto_addr(const sockaddr_in& to, std::size_t len) {
    const ssize_t n = ::sendto(fd_, tx_.data(), len, MSG_DONTWAIT | MSG_NOSIGNAL,
                               reinterpret_cast<const sockaddr*>(&to), sizeof to);
    if (n != static_cast<ssize_t>(len)) ++send_failed_;
  }

  void send_bye() { sendto_peer(udp::encode_bye(header(udp::Type::kBye), tx_)); }

  void refuse(const sockaddr_in& from, std::uint32_t session, const std::string& why) {
    udp::Header h;
    h.type = udp::Type::kRefuse;
    h.session = session;
    h.seq = 1;
    h.send_time_ns = monotonic_ns();
    udp::Refuse r;
    udp::put_text(r.reason, why);
    sendto_addr(from, udp::encode(h, r, tx_));
    event("refused a hello from %s: %s", address(from).c_str(), why.c_str());
  }

  void reject(udp::Reject r) { ++rejected_[static_cast<std::size_t>(r)]; }

  void drain(std::uint64_t t) {
    for (int i = 0; i < 64; ++i) {
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const ssize_t n = ::recvfrom(fd_, rx_.data(), rx_.size(), MSG_DONTWAIT | MSG_TRUNC,
                                   reinterpret_cast<sockaddr*>(&from), &fl);
      if (n < 0) {
        if (errno == EINTR) continue;
        return;
      }
      ++received_;
      if (static_cast<std::size_t>(n) > rx_.size()) {
        reject(udp::Reject::kSize);
        continue;
      }
      take(std::span<const std::uint8_t>(rx_.data(), static_cast<std::size_t>(n)), from, t);
    }
  }

  void take(std::span<const std::uint8_t> bytes, const sockaddr_in& from, std::uint64_t t) {
    udp::Header h;
    udp::Reject why = udp::Reject::kSize;
    if (!udp::decode_header(bytes, h, why)) {
      reject(why);
      if (why == udp::Reject::kVersion && h.type == udp::Type::kHello && h.session != 0) {
        refuse(from, h.session,
               "this bridge speaks UDP protocol version " + std::to_string(udp::kProtocolVersion) +
                   ", the plug-in sent version " + std::to_string(h.version));
      }
      return;
    }
    switch (h.type) {
      case udp::Type::kHello:
        return take_hello(bytes, h, from, t);
      case udp::Type::kCommand: {
        if (session_ == 0 || h.session != session_ || !same_peer(from, peer_))
          return reject(udp::Reject::kSession);
        udp::Command c;
        if (!udp::decode(bytes, kind_, profile_.max_force_n, c, why)) return reject(why);
        if (!rx_seq_.take(h.seq, lost_)) return reject(udp::Reject::kSequence);
        ++taken_;
        command_ = c;
        last_command_ns_ = t;
        echo_seq_ = h.seq;
        echo_send_ns_ = h.send_time_ns;
        echo_arrival_ns_ = t;
        answer_ = true;
        return;
      }
      case udp::Type::kBye:
        if (session_ == 0 || h.session != session_ || !same_peer(from, peer_))
          return reject(udp::Reject::kSession);
        if (!rx_seq_.take(h.seq, lost_)) return reject(udp::Reject::kSequence);
        ++taken_;
        command_ = udp::Command{};
        zero_device();
        event("bye: session %08x from %s ended by the plug-in: device commanded zero", session_,
              address(peer_).c_str());
        session_ = 0;
        return;
      case udp::Type::kWelcome:
      case udp::Type::kRefuse:
      case udp::Type::kState:
        return reject(udp::Reject::kType);
    }
  }

  void take_hello(std::span<const std::uint8_t> bytes, const udp::Header& h,
                  const sockaddr_in& from, std::uint64_t t) {
    udp::Hello hello;
    udp::Reject why = udp::Reject::kSize;
    if (!udp::decode(bytes, hello, why)) return reject(why);
    if (h.session == session_ && same_peer(from, peer_)) {
      if (!rx_seq_.take(h.seq, lost_)) return reject(udp::Reject::kSequence);
      ++taken_;
      return send_welcome();  // a repeated hello: its welcome was lost or is late
    }
    if (hello.kind != kind_) {
      reject(udp::Reject::kRange);
      return refuse(from, h.session,
                    std::string("this bridge serves a ") + (wrist_ ? "wrist" : "finger") +
                        " device (" + profile_.model + "), the plug-in's profile is a " +
                        (hello.kind == udp::kWrist ? "wrist" : "finger") + " one");
    }
    if (hello.max_force_n > profile_.max_force_n * (1.0 + 1e-9)) {
      reject(udp::Reject::kRange);
      char b[160];
      std::snprintf(b, sizeof b,
                    "the daemon's profile allows %.3f N, this unit's (%s) %.3f N: use this "
                    "unit's profile",
                    hello.max_force_n, opt_.profile.c_str(), profile_.max_force_n);
      return refuse(from, h.session, b);
    }
    ++taken_;
    if (session_ != 0) {
      event("session %08x from %s replaced", session_, address(peer_).c_str());
    }
    command_ = udp::Command{};
    zero_device();
    session_ = h.session;
    peer_ = from;
    tx_seq_ = 0;
    rx_seq_.reset();
    (void)rx_seq_.take(h.seq, lost_);
    echo_seq_ = 0;
    echo_send_ns_ = 0;
    echo_arrival_ns_ = 0;
    last_command_ns_ = t;  // the watchdog runs from the welcome
    ++sessions_;
    event("session %08x from %s: %s, plug-in period %u us, its watchdog %u periods", session_,
          address(from).c_str(), wrist_ ? "wrist" : "fingers",
          static_cast<unsigned>(hello.period_us), static_cast<unsigned>(hello.watchdog_periods));
    send_welcome();
    // The first STATE with the welcome: the plug-in's open waits for one and, welcomed, sends
    // no more hellos. A bridge starved for its watchdog's periods right after the welcome (a
    // loaded host) would otherwise end the session before any periodic STATE, and open would
    // fail after handshake_ms (seen in hapticd-soak --force-via udp at load 17).
    read_device();
    send_state();
  }

  void send_welcome() {
    udp::Welcome w;
    w.kind = kind_;
    w.period_us = static_cast<std::uint32_t>(period_ns_ / 1000);
    w.watchdog_periods = opt_.watchdog_periods;
    w.max_force_n = profile_.max_force_n;
    udp::put_text(w.model, profile_.model);
    sendto_peer(udp::encode(header(udp::Type::kWelcome), w, tx_));
  }

  /// Once a second when anything changed: counts, and the device's own report.
  void report() {
    std::string rej;
    for (std::size_t i = 0; i < udp::kRejectCount; ++i) {
      if (rejected_[i] == 0) continue;
      rej += (rej.empty() ? "" : ", ") + std::to_string(rejected_[i]) + " " +
             std::string(udp::reject_name(static_cast<udp::Reject>(i)));
    }
    const std::string line =
        "received " + std::to_string(received_) + ", taken " + std::to_string(taken_) +
        ", rejected " + (rej.empty() ? std::string("0") : rej) + ", lost " + std::to_string(lost_) +
        ", send failed " + std::to_string(send_failed_) + ", sessions " +
        std::to_string(sessions_) + ", watchdog " + std::to_string(watchdog_trips_);
    if (line != last_report_) {
      event("counts: %s", line.c_str());
      last_report_ = line;
    }
    const std::string dev = wrist_ ? wrist_link_->take_report() : finger_link_->take_report();
    if (!dev.empty()) event("device: %s", dev.c_str());
  }

  Options opt_;
  hapticd::drivers::ForceDeviceProfile profile_;
  bool wrist_ = true;
  std::uint32_t kind_ = udp::kWrist;
  std::uint64_t period_ns_ = 1'000'000;
  std::unique_ptr<hapticd::daemon::WristLink> wrist_link_;
  std::unique_ptr<hapticd::daemon::FingerLink> finger_link_;
  DeviceStatus device_status_ = DeviceStatus::kNotActive;
  int fd_ = -1;
  udp::Buffer tx_{}, rx_{};
  std::uint32_t session_ = 0;
  sockaddr_in peer_{};
  std::uint32_t tx_seq_ = 0;
  udp::SequenceCheck rx_seq_;
  udp::Command command_{};
  std::array<double, 5> applied_{};
  std::uint64_t last_command_ns_ = 0;
  std::uint32_t echo_seq_ = 0;
  std::uint64_t echo_send_ns_ = 0, echo_arrival_ns_ = 0;
  udp::State last_pose_{};
  std::uint64_t sample_time_ns_ = 0;
  std::array<std::uint64_t, udp::kRejectCount> rejected_{};
  std::uint64_t received_ = 0, taken_ = 0, lost_ = 0, send_failed_ = 0, sessions_ = 0,
                watchdog_trips_ = 0;
  std::string last_report_;
  std::function<void(std::uint64_t)> inject_fault_;  ///< the plug-in's hook (may be empty)
  bool answer_ = false;    ///< a command was taken in this drain: answer it now
  bool answered_ = false;  ///< a command was answered in this period
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Serves one force device, opened through a force-device plug-in, to hapticd's `udp` "
      "plug-in over UDP (docs/FORCE_DEVICES.md)."};
  Options o;
  app.add_option("--plugin", o.plugin,
                 "the device's plug-in: a bare NAME (hapticd-force-NAME.so) "
                 "or the path of a .so")
      ->required();
  app.add_option("--profile", o.profile, "the device profile (config/devices/*.ini)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--plugin-config", o.plugin_config, "the plug-in's plugin_config string");
  app.add_option("--listen", o.listen, "ADDR:PORT to serve on (port 0: any free one)")
      ->capture_default_str();
  app.add_option("--port-file", o.port_file, "write the port served on into this file");
  app.add_option("--watchdog-periods", o.watchdog_periods,
                 "no command for this many periods: zero the device, end the session")
      ->check(CLI::Range(1u, 1000u))
      ->capture_default_str();
  app.add_option("--call-budget-us", o.call_budget_us, "the device's per-call budget (us)")
      ->check(CLI::Range(10u, 100000u))
      ->capture_default_str();
  app.add_option("--sigusr1-fault-ms", o.sigusr1_fault_ms,
                 "SIGUSR1 faults the device for this long through its plug-in's fault hook (a "
                 "test hook: hapticd-soak's device faults; 0: SIGUSR1 not taken)")
      ->check(CLI::Range(0u, 60000u))
      ->capture_default_str();
  if (const auto rc = hapticd::tools::parse_args(app, argc, argv)) return *rc;
  try {
    hapticd::tools::install_stop_signals();
    if (o.sigusr1_fault_ms > 0) {
      struct sigaction sa {};
      sa.sa_handler = on_sigusr1;
      sigemptyset(&sa.sa_mask);
      sigaction(SIGUSR1, &sa, nullptr);  // no SA_RESTART: ppoll returns at once
    }
    Bridge b(o);
    b.run();
    event("stopped");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hapticd-force-bridge: %s\n", e.what());
    return 1;
  }
  return 0;
}
