// The `udp` force-device plug-in: the device is served by hapticd-force-bridge on another host
// (or namespace), over the datagram protocol of hapticd/force_control/udp_protocol.hpp
// (docs/FORCE_DEVICES.md, "The UDP protocol").
//
// plugin_config, items separated by spaces:
//   bridge=HOST:PORT       the bridge (required; a numeric address or a name, resolved at open)
//   bind=ADDR:PORT         the local address (default: any, a free port)
//   watchdog_periods=N     1..1000 (default 10): no taken STATE for N periods is a device fault
//   handshake_ms=N         100..5000 (default 2000): how long open waits for the bridge
//
// No thread of its own: every servo call reads what has arrived with non-blocking recv into a
// fixed buffer, and each write sends one COMMAND with a non-blocking send. Nothing is allocated
// after open. The watchdog runs on the servo's calls: when the last taken STATE is older than
// watchdog_periods periods, health says ERROR (the daemon's force controller latches the fault
// and ramps the force to zero) and the session is over; recover() sends a new HELLO, and the
// unit is OK again once the bridge has welcomed it and a STATE has arrived.
#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>

#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/force_control/force_device_abi.h"
#include "hapticd/force_control/udp_protocol.hpp"
#include "plugin_items.hpp"

namespace {

namespace udp = hapticd::force::udp;

using hapticd::force::plugins::put;

using hapticd::drivers::monotonic_ns;

struct UdpConfig {
  std::string bridge;
  std::string bind;
  std::uint32_t watchdog_periods = 10;
  std::uint32_t handshake_ms = 2000;
};

using hapticd::force::plugins::ConfigItem;
using hapticd::force::plugins::take_config_items;
using hapticd::force::plugins::whole_number;

UdpConfig parse_config(const char* config) {
  UdpConfig c;
  const auto host_port = [](std::string& out, bool any_port) {
    return [&out, any_port](const ConfigItem& i) {
      std::string_view host;
      std::uint16_t port = 0;
      if (!udp::split_host_port(i.value, host, port) || (!any_port && port == 0)) {
        throw std::runtime_error("plugin_config item '" + i.item + "': must be " + i.key +
                                 "=HOST:PORT (port 1..65535" +
                                 (any_port ? std::string(", or 0 for any") : "") + ")");
      }
      out = i.value;
      return true;
    };
  };
  take_config_items(config, "udp",
                    {{"bridge", "HOST:PORT", host_port(c.bridge, false)},
                     {"bind", "ADDR:PORT", host_port(c.bind, true)},
                     {"watchdog_periods", "N", whole_number(c.watchdog_periods, 1, 1000)},
                     {"handshake_ms", "N", whole_number(c.handshake_ms, 100, 5000)}});
  if (c.bridge.empty()) throw std::runtime_error("plugin_config has no bridge=HOST:PORT");
  return c;
}

sockaddr_in resolve(const std::string& host_port) {
  std::string_view host;
  std::uint16_t port = 0;
  (void)udp::split_host_port(host_port, host, port);
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const std::string h(host);
  const int rc = getaddrinfo(h.c_str(), nullptr, &hints, &res);
  if (rc != 0 || res == nullptr) {
    throw std::runtime_error("cannot resolve '" + h + "': " + gai_strerror(rc));
  }
  sockaddr_in a{};
  std::memcpy(&a, res->ai_addr, sizeof a);
  freeaddrinfo(res);
  a.sin_port = htons(port);
  return a;
}

/// One opened device at a bridge. The servo calls run on one thread; what fault_reason and the
/// stats read is kept in atomics (the reason text under a flag the servo only ever try-locks).
class Handle {
 public:
  Handle(const UdpConfig& cfg, const hapticd_force_profile& p)
      : cfg_(cfg),
        kind_(p.kind == HAPTICD_FORCE_FINGERS ? udp::kFingers : udp::kWrist),
        max_force_n_(p.max_force_n),
        period_ns_(p.loop_rate_hz > 0 ? static_cast<std::uint64_t>(1e9 / p.loop_rate_hz)
                                      : 1'000'000) {
    fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    if (!cfg.bind.empty()) {
      const sockaddr_in local = resolve(cfg.bind);
      if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0) {
        const std::string e = std::strerror(errno);
        ::close(fd_);
        throw std::runtime_error("bind " + cfg.bind + ": " + e);
      }
    }
    const sockaddr_in remote = resolve(cfg.bridge);
    // Connected: only the bridge's datagrams arrive, and send needs no address.
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&remote), sizeof remote) != 0) {
      const std::string e = std::strerror(errno);
      ::close(fd_);
      throw std::runtime_error("connect " + cfg.bridge + ": " + e);
    }
  }
  ~Handle() {
    if (fd_ >= 0) ::close(fd_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  /// Control thread, at open: hello until welcomed and the first state arrived, or the
  /// handshake's time is up (then throws with what the bridge said or did not).
  void handshake() {
    const std::uint64_t end = monotonic_ns() + std::uint64_t{cfg_.handshake_ms} * 1'000'000;
    std::uint64_t next_hello = 0;
    while (true) {
      const std::uint64_t t = monotonic_ns();
      if (refused_[0] != '\0') {
        throw std::runtime_error("the bridge at " + cfg_.bridge + " refused: " + refused_.data());
      }
      if (phase_ == Phase::kLive) return;
      if (t >= end) {
        throw std::runtime_error(
            "no " + std::string(phase_ == Phase::kHello ? "welcome" : "state") +
            " from a bridge at " + cfg_.bridge + " within " + std::to_string(cfg_.handshake_ms) +
            " ms (handshake_ms)" +
            (last_errno_ != 0 ? std::string(": ") + std::strerror(last_errno_) : ""));
      }
      if (t >= next_hello && phase_ == Phase::kHello) {
        send_hello();
        next_hello = t + 100'000'000;
      }
      pollfd pfd{fd_, POLLIN, 0};
      (void)::poll(&pfd, 1, 10);
      drain();
    }
  }

  /// Servo: what has arrived, then the watchdog; the health code.
  int health() noexcept {
    drain();
    const std::uint64_t t = monotonic_ns();
    if (phase_ == Phase::kLive && t - last_state_ns_ > watchdog_ns()) {
      phase_ = Phase::kLost;
      stats_watchdog_.fetch_add(1, std::memory_order_relaxed);
      set_reason("no state from the bridge at %s for %u periods (watchdog_periods)",
                 static_cast<unsigned>(cfg_.watchdog_periods));
    }
    int h = HAPTICD_FORCE_HEALTH_ERROR;
    if (phase_ == Phase::kLive) {
      h = state_.health == udp::kHealthOk      ? HAPTICD_FORCE_HEALTH_OK
          : state_.health == udp::kHealthError ? HAPTICD_FORCE_HEALTH_ERROR
                                               : HAPTICD_FORCE_HEALTH_CONNECTING;
      if (h == HAPTICD_FORCE_HEALTH_ERROR && bridge_reason_changed_) {
        bridge_reason_changed_ = false;
        set_reason("the bridge at %s: its device is in error: %s", state_.reason.data());
      }
    }
    health_.store(h, std::memory_order_relaxed);
    return h;
  }

  /// Servo: a lost session gets a new hello; live again once welcomed and a state arrived.
  /// A hello of a pending session is repeated at most every kHelloRetryNs (the same session, so
  /// a welcome delayed by the link is still taken).
  int recover() noexcept {
    (void)health();
    if (phase_ == Phase::kLive) {
      return state_.health == udp::kHealthOk ? HAPTICD_FORCE_OK : HAPTICD_FORCE_NOT_ACTIVE;
    }
    const std::uint64_t t = monotonic_ns();
    if (phase_ == Phase::kLost) {
      new_session();
    } else if (t - last_hello_ns_ < kHelloRetryNs) {
      return HAPTICD_FORCE_NOT_ACTIVE;
    }
    send_hello();
    return HAPTICD_FORCE_NOT_ACTIVE;
  }

  int read_wrist(hapticd_force_wrist_sample* out) noexcept {
    const int h = health();
    if (h != HAPTICD_FORCE_HEALTH_OK) return code_of(h);
    out->time_ns = sample_time_ns_;
    for (int i = 0; i < 3; ++i)
      out->position_m[i] = state_.position_m[static_cast<std::size_t>(i)];
    for (int i = 0; i < 4; ++i)
      out->orientation_wxyz[i] = state_.orientation_wxyz[static_cast<std::size_t>(i)];
    return HAPTICD_FORCE_OK;
  }

  int write_wrist(const double* force_n) noexcept { return write(force_n, 3); }
  int write_fingers(const double* tension_n) noexcept { return write(tension_n, 5); }
  int write(const double* force, int n) noexcept {
    if (phase_ != Phase::kLive) return code_of(health());
    udp::Command c;
    for (int i = 0; i < n; ++i)
      c.force_n[static_cast<std::size_t>(i)] = force[i];
    udp::Header hd = header(udp::Type::kCommand);
    const std::size_t len = udp::encode(hd, c, tx_);
    send(len);
    last_sent_seq_.store(hd.seq, std::memory_order_relaxed);
    return code_of(health_.load(std::memory_order_relaxed));
  }

  /// Control thread, servo stopped: tell the bridge the session is over (it zeroes at once).
  /// Opens: the profile and the config checked (check_config), then the handshake.
  static void check_config(const char* config, const char* config_dir,
                           const hapticd_force_profile* p);
  static std::unique_ptr<Handle> create(const char* config, const char* config_dir,
                                        const hapticd_force_profile* p);

  /// Control thread, at close: the bye (AbiTable deletes the handle after it).
  void close() noexcept { bye(); }
  void bye() noexcept {
    if (phase_ == Phase::kHello && session_ == 0) return;
    send(udp::encode_bye(header(udp::Type::kBye), tx_));
  }

  void fault_reason(char* buf, std::size_t len) noexcept {
    if (health_.load(std::memory_order_relaxed) != HAPTICD_FORCE_HEALTH_ERROR) {
      put(buf, len, "");
      return;
    }
    while (reason_lock_.test_and_set(std::memory_order_acquire)) {
    }
    std::snprintf(buf, len, "%s", reason_.data());
    reason_lock_.clear(std::memory_order_release);
  }

  void stats(udp::Stats* out) const noexcept {
    udp::Stats s;
    s.sent = sent_.load(std::memory_order_relaxed);
    s.send_failed = send_failed_.load(std::memory_order_relaxed);
    s.received = received_.load(std::memory_order_relaxed);
    s.taken = taken_.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < udp::kRejectCount; ++i)
      s.rejected[i] = rejected_[i].load(std::memory_order_relaxed);
    s.lost = lost_.load(std::memory_order_relaxed);
    s.watchdog_trips = stats_watchdog_.load(std::memory_order_relaxed);
    s.sessions = sessions_.load(std::memory_order_relaxed);
    s.last_sent_seq = last_sent_seq_.load(std::memory_order_relaxed);
    s.last_echo_seq = last_echo_seq_.load(std::memory_order_relaxed);
    s.last_rtt_ns = last_rtt_ns_.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < 5; ++i)
      s.last_applied_n[i] = applied_n_[i].load(std::memory_order_relaxed);
    *out = s;
  }

  void new_session() noexcept {
    // Any non-zero id that differs from the last: the bridge drops a session it no longer knows.
    session_ = static_cast<std::uint32_t>(monotonic_ns() ^ (monotonic_ns() >> 32) ^
                                          reinterpret_cast<std::uintptr_t>(this));
    if (session_ == 0 || session_ == old_session_) session_ = old_session_ + 1;
    if (session_ == 0) session_ = 1;
    old_session_ = session_;
    tx_seq_ = 0;
    rx_seq_.reset();
    phase_ = Phase::kHello;
  }

 private:
  enum class Phase { kHello, kWelcomed, kLive, kLost };
  static constexpr std::uint64_t kHelloRetryNs = 100'000'000;

  [[nodiscard]] std::uint64_t watchdog_ns() const noexcept {
    return std::uint64_t{cfg_.watchdog_periods} * period_ns_;
  }

  static int code_of(int health) noexcept {
    return health == HAPTICD_FORCE_HEALTH_OK           ? HAPTICD_FORCE_OK
           : health == HAPTICD_FORCE_HEALTH_CONNECTING ? HAPTICD_FORCE_NOT_ACTIVE
                                                       : HAPTICD_FORCE_ERROR;
  }

  udp::Header header(udp::Type t) noexcept {
    return udp::next_header(t, session_, tx_seq_, monotonic_ns());
  }

  void send(std::size_t len) noexcept {
    const ssize_t n = ::send(fd_, tx_.data(), len, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(len)) {
      sent_.fetch_add(1, std::memory_order_relaxed);
    } else {
      last_errno_ = errno;
      send_failed_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void send_hello() noexcept {
    if (session_ == 0) new_session();
    last_hello_ns_ = monotonic_ns();
    udp::Hello b;
    b.kind = kind_;
    b.period_us = static_cast<std::uint32_t>(period_ns_ / 1000);
    b.watchdog_periods = cfg_.watchdog_periods;
    b.max_force_n = max_force_n_;
    send(udp::encode(header(udp::Type::kHello), b, tx_));
  }

  void reject(udp::Reject r) noexcept {
    rejected_[static_cast<std::size_t>(r)].fetch_add(1, std::memory_order_relaxed);
  }

  /// Reads every datagram that has arrived (non-blocking), taking the good ones.
  void drain() noexcept {
    for (int i = 0; i < 64; ++i) {
      const ssize_t n = ::recv(fd_, rx_.data(), rx_.size(), MSG_DONTWAIT | MSG_TRUNC);
      if (n < 0) {
        // Nothing more; or an ICMP error of an earlier send (the bridge is not there): the
        // watchdog decides, a refused port changes nothing by itself.
        if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) last_errno_ = errno;
        if (errno == EINTR) continue;
        return;
      }
      received_.fetch_add(1, std::memory_order_relaxed);
      const std::size_t len = static_cast<std::size_t>(n);
      if (len > rx_.size()) {  // truncated: larger than any packet of ours
        reject(udp::Reject::kSize);
        continue;
      }
      take(std::span<const std::uint8_t>(rx_.data(), len));
    }
  }

  void take(std::span<const std::uint8_t> bytes) noexcept {
    udp::Header h;
    udp::Reject why = udp::Reject::kSize;
    if (!udp::decode_header(bytes, h, why)) {
      // A refusal is readable whatever its version (its header and reason keep their place).
      udp::Refuse r;
      udp::Reject ignored{};
      if (why == udp::Reject::kVersion && h.type == udp::Type::kRefuse && h.session == session_ &&
          phase_ == Phase::kHello && udp::decode(bytes, r, ignored)) {
        taken_.fetch_add(1, std::memory_order_relaxed);
        std::snprintf(refused_.data(), refused_.size(),
                      "it speaks UDP protocol version %u, this plug-in version %u: %s",
                      static_cast<unsigned>(h.version),
                      static_cast<unsigned>(udp::kProtocolVersion), r.reason.data());
        return;
      }
      reject(why);
      return;
    }
    if (h.session != session_) return reject(udp::Reject::kSession);
    switch (h.type) {
      case udp::Type::kWelcome: {
        udp::Welcome w;
        if (phase_ != Phase::kHello) return reject(udp::Reject::kType);
        if (!udp::decode(bytes, w, why)) return reject(why);
        if (!rx_seq_.take(h.seq, lost_scratch_)) return reject(udp::Reject::kSequence);
        if (w.kind != kind_) {
          std::snprintf(refused_.data(), refused_.size(), "it serves a %s device, this is a %s one",
                        w.kind == udp::kWrist ? "wrist" : "finger",
                        kind_ == udp::kWrist ? "wrist" : "finger");
          return;
        }
        taken_.fetch_add(1, std::memory_order_relaxed);
        sessions_.fetch_add(1, std::memory_order_relaxed);
        phase_ = Phase::kWelcomed;
        return;
      }
      case udp::Type::kRefuse: {
        udp::Refuse r;
        if (phase_ != Phase::kHello) return reject(udp::Reject::kType);
        if (!udp::decode(bytes, r, why)) return reject(why);
        taken_.fetch_add(1, std::memory_order_relaxed);
        std::snprintf(refused_.data(), refused_.size(), "%s", r.reason.data());
        return;
      }
      case udp::Type::kState: {
        udp::State s;
        if (phase_ != Phase::kWelcomed && phase_ != Phase::kLive) {
          return reject(udp::Reject::kSession);
        }
        if (!udp::decode(bytes, s, why)) return reject(why);
        std::uint64_t lost = 0;
        if (!rx_seq_.take(h.seq, lost)) return reject(udp::Reject::kSequence);
        if (phase_ == Phase::kLive) lost_.fetch_add(lost, std::memory_order_relaxed);
        taken_.fetch_add(1, std::memory_order_relaxed);
        const std::uint64_t t = monotonic_ns();
        if (s.health == udp::kHealthError &&
            (state_.health != udp::kHealthError ||
             std::strcmp(s.reason.data(), state_.reason.data()) != 0)) {
          bridge_reason_changed_ = true;
        }
        state_ = s;
        last_state_ns_ = t;
        // The pose's time on this host: arrival, less its age at the bridge's send, less half the
        // network round trip (the bridge's hold taken out).
        std::uint64_t one_way = 0;
        if (s.echo_seq != 0 && s.echo_send_time_ns != 0 && t > s.echo_send_time_ns) {
          const std::uint64_t rtt = t - s.echo_send_time_ns;
          const std::uint64_t net = rtt > s.echo_hold_ns ? rtt - s.echo_hold_ns : 0;
          last_rtt_ns_.store(net, std::memory_order_relaxed);
          one_way = net / 2;
        }
        const std::uint64_t back = s.sample_age_ns + one_way;
        sample_time_ns_ = t > back + 1 ? t - back : 1;
        last_echo_seq_.store(s.echo_seq, std::memory_order_relaxed);
        for (std::size_t i = 0; i < 5; ++i)
          applied_n_[i].store(s.applied_n[i], std::memory_order_relaxed);
        phase_ = Phase::kLive;
        return;
      }
      case udp::Type::kBye:
        taken_.fetch_add(1, std::memory_order_relaxed);
        if (phase_ == Phase::kLive || phase_ == Phase::kWelcomed) {
          phase_ = Phase::kLost;
          set_reason("the bridge at %s ended the session");
        }
        return;
      case udp::Type::kHello:
      case udp::Type::kCommand:
        return reject(udp::Reject::kType);
    }
  }

  /// Servo: the reason text (printf format; the bridge's address is its first %s), unless the
  /// control thread is reading it (then it keeps the older text). No allocation.
  template <typename... A>
  void set_reason(const char* fmt, A... args) noexcept {
    if (reason_lock_.test_and_set(std::memory_order_acquire)) return;
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
#pragma GCC diagnostic ignored "-Wformat-security"
    std::snprintf(reason_.data(), reason_.size(), fmt, cfg_.bridge.c_str(), args...);
#pragma GCC diagnostic pop
    reason_lock_.clear(std::memory_order_release);
  }

  UdpConfig cfg_;
  std::uint32_t kind_;
  double max_force_n_;
  std::uint64_t period_ns_;
  int fd_ = -1;
  udp::Buffer tx_{};
  udp::Buffer rx_{};
  Phase phase_ = Phase::kHello;
  std::uint32_t session_ = 0;
  std::uint32_t old_session_ = 0;
  std::uint32_t tx_seq_ = 0;
  udp::SequenceCheck rx_seq_;
  std::uint64_t lost_scratch_ = 0;
  udp::State state_{};
  bool bridge_reason_changed_ = false;
  std::uint64_t last_state_ns_ = 0;
  std::uint64_t last_hello_ns_ = 0;
  std::uint64_t sample_time_ns_ = 0;
  int last_errno_ = 0;
  std::array<char, 256> refused_{};
  std::array<char, 256> reason_{};
  std::atomic_flag reason_lock_ = ATOMIC_FLAG_INIT;
  std::atomic<int> health_{HAPTICD_FORCE_HEALTH_CONNECTING};
  std::atomic<std::uint64_t> sent_{0}, send_failed_{0}, received_{0}, taken_{0}, lost_{0},
      stats_watchdog_{0}, sessions_{0}, last_rtt_ns_{0};
  std::atomic<std::uint32_t> last_sent_seq_{0}, last_echo_seq_{0};
  std::array<std::atomic<std::uint64_t>, udp::kRejectCount> rejected_{};
  std::array<std::atomic<double>, 5> applied_n_{};
};

Handle* of(void* h) noexcept {
  return static_cast<Handle*>(h);
}

void check_profile(const hapticd_force_profile* p) {
  if (p == nullptr) throw std::runtime_error("no device profile");
  if (p->kind != HAPTICD_FORCE_WRIST && p->kind != HAPTICD_FORCE_FINGERS) {
    throw std::runtime_error("the profile's kind is neither wrist nor fingers");
  }
  if (!(p->loop_rate_hz >= 10.0 && p->loop_rate_hz <= 10'000.0)) {
    throw std::runtime_error("the profile's loop_rate_hz must be 10..10000 for the udp plug-in");
  }
}

void Handle::check_config(const char* config, const char* /*config_dir*/,
                          const hapticd_force_profile* p) {
  check_profile(p);
  (void)parse_config(config);
}

std::unique_ptr<Handle> Handle::create(const char* config, const char* /*config_dir*/,
                                       const hapticd_force_profile* p) {
  check_profile(p);
  auto h = std::make_unique<Handle>(parse_config(config), *p);
  h->handshake();
  return h;
}

constexpr hapticd_force_calls kTable = hapticd::force::plugins::AbiTable<Handle>::calls("udp");

}  // namespace

extern "C" __attribute__((visibility("default"))) const hapticd_force_calls* hapticd_force_plugin(
    std::uint32_t daemon_abi_version) {
  return daemon_abi_version == HAPTICD_FORCE_ABI_VERSION ? &kTable : nullptr;
}

extern "C" __attribute__((visibility("default"))) void hapticd_force_udp_stats(
    void* handle, hapticd::force::udp::Stats* out) {
  if (handle != nullptr && out != nullptr) of(handle)->stats(out);
}
