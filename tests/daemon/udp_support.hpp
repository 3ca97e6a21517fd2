// For the udp force-device tests: hapticd-force-bridge as a child process, the udp plug-in opened
// directly through its C table (for its stats) or through hapticd's loader, and a raw socket that
// speaks the protocol (udp_protocol.hpp) to play either side.
#pragma once

#include <arpa/inet.h>
#include <dlfcn.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "daemon_process.hpp"
#include "force_plugin.hpp"
#include "hapticd/common/unique_fd.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/profiles.hpp"
#include "hapticd/force_control/force_device_abi.h"
#include "hapticd/force_control/udp_protocol.hpp"

namespace hapticd::test::udp_test {

namespace udp = force::udp;

inline std::uint64_t now_ns() {
  return drivers::monotonic_ns();
}

/// Ticks at 1 kHz (absolute sleeps) until `done(tick_time_ns)` or `limit` passes; returns the
/// longest gap between two ticks (a loaded machine's preemption, for the callers' bounds).
/// `limit` is scaled under a sanitizer.
template <typename Done>
std::uint64_t tick_until(Done done, std::chrono::milliseconds limit) {
  const std::uint64_t end =
      now_ns() + static_cast<std::uint64_t>(scaled(limit).count()) * 1'000'000;
  std::uint64_t last = now_ns(), longest = 0;
  auto next = std::chrono::steady_clock::now();
  while (now_ns() < end) {
    next += std::chrono::milliseconds(1);
    std::this_thread::sleep_until(next);
    const std::uint64_t t = now_ns();
    longest = std::max(longest, t - last);
    last = t;
    if (done(t)) break;
  }
  return longest;
}

inline std::string plugin_path(const std::string& name) {
  return std::string(HAPTICD_BIN_DIR) + "/hapticd-force-" + name + ".so";
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline const std::string kBridgeExe = HAPTICD_BIN_DIR "/hapticd-force-bridge";

/// hapticd-force-bridge serving `profile` through `plugin` on `listen` (port 0: the port it took
/// is read back from its --port-file); its stdout in output(). `launcher` is the command line
/// that starts it (another, e.g. NetnsPair::command_in, runs it inside a namespace).
class BridgeProcess {
 public:
  BridgeProcess(const TempDir& dir, const std::string& profile, const std::string& plugin,
                const std::string& plugin_config, unsigned watchdog_periods,
                const std::string& listen = "127.0.0.1:0",
                const std::vector<std::string>& launcher = {kBridgeExe})
      : out_((dir.path() / ("bridge-" + std::to_string(++count_) + ".out")).string()),
        port_file_((dir.path() / ("bridge-" + std::to_string(count_) + ".port")).string()) {
    std::vector<std::string> args(launcher.begin() + 1, launcher.end());
    for (const std::string& a :
         {std::string("--plugin"), plugin, std::string("--profile"), profile,
          std::string("--listen"), listen, std::string("--port-file"), port_file_,
          std::string("--watchdog-periods"), std::to_string(watchdog_periods)})
      args.push_back(a);
    if (!plugin_config.empty()) {
      args.emplace_back("--plugin-config");
      args.push_back(plugin_config);
    }
    child_ =
        std::make_unique<ChildProcess>(launcher.front(), args, std::vector<std::string>{}, out_);
    const bool up = eventually(
        [&] {
          std::ifstream in(port_file_);
          return static_cast<bool>(in >> port_);
        },
        std::chrono::milliseconds(10000));
    if (!up) throw std::runtime_error("the bridge did not start: " + slurp(out_));
  }
  [[nodiscard]] std::uint16_t port() const { return port_; }
  [[nodiscard]] std::string output() const { return slurp(out_); }
  /// True once its output holds `needle` (waits up to `timeout`, scaled).
  bool wait_for(const std::string& needle, std::chrono::milliseconds timeout) const {
    return eventually([&] { return output().find(needle) != std::string::npos; }, timeout);
  }
  void kill() {
    child_->signal(SIGKILL);
    (void)child_->wait_exit(std::chrono::milliseconds(5000));
  }
  void stop() {
    child_->signal(SIGTERM);
    (void)child_->wait_exit(std::chrono::milliseconds(5000));
  }
  [[nodiscard]] ChildProcess& child() { return *child_; }

 private:
  static inline int count_ = 0;
  std::string out_, port_file_;
  std::unique_ptr<ChildProcess> child_;
  std::uint16_t port_ = 0;
};

/// The udp plug-in opened through its own C table (not the daemon's loader), with its stats.
class UdpPlugin {
 public:
  UdpPlugin() : dl_(dlopen(plugin_path("udp").c_str(), RTLD_NOW | RTLD_LOCAL)) {
    if (dl_ == nullptr) throw std::runtime_error(dlerror());
    auto entry = reinterpret_cast<hapticd_force_entry_fn>(dlsym(dl_, HAPTICD_FORCE_PLUGIN_ENTRY));
    stats_ = reinterpret_cast<udp::StatsFn>(dlsym(dl_, udp::kStatsSymbol));
    if (entry == nullptr || stats_ == nullptr) throw std::runtime_error("udp plug-in symbols");
    t_ = entry(HAPTICD_FORCE_ABI_VERSION);
  }
  ~UdpPlugin() {
    close();
    dlclose(dl_);
  }
  UdpPlugin(const UdpPlugin&) = delete;
  UdpPlugin& operator=(const UdpPlugin&) = delete;

  /// Opens; "" on success, else the plug-in's message.
  std::string open(const std::string& config, const drivers::ForceDeviceProfile& p) {
    const hapticd_force_profile a = daemon::abi_profile(p);
    char err[512] = "";
    h_ = t_->open(config.c_str(), "/", &a, err, sizeof err);
    return h_ != nullptr ? "" : std::string(err);
  }
  void close() {
    if (h_ != nullptr) t_->close(h_);
    h_ = nullptr;
  }
  [[nodiscard]] const hapticd_force_calls& t() const { return *t_; }
  [[nodiscard]] void* h() const { return h_; }
  [[nodiscard]] udp::Stats stats() const {
    udp::Stats s;
    stats_(h_, &s);
    return s;
  }
  /// What the daemon's loader does each tick: health, and recover() at most every 20 ms while
  /// in error (a loaded machine's stall may trip a watchdog; the session then starts again).
  int health_as_the_daemon() {
    const int h = t_->health(h_);
    if (h == HAPTICD_FORCE_HEALTH_ERROR &&
        drivers::monotonic_ns() - last_recover_ns_ >= 20'000'000) {
      last_recover_ns_ = drivers::monotonic_ns();
      (void)t_->recover(h_);
    }
    return h;
  }
  [[nodiscard]] std::string reason() const {
    char b[256] = "";
    t_->fault_reason(h_, b, sizeof b);
    return b;
  }

 private:
  void* dl_;
  const hapticd_force_calls* t_ = nullptr;
  udp::StatsFn stats_ = nullptr;
  void* h_ = nullptr;
  std::uint64_t last_recover_ns_ = 0;
};

/// A UDP socket on 127.0.0.1 (or `addr`) for raw packets.
class RawSocket {
 public:
  /// Throws std::runtime_error naming the address and the errno when it cannot bind (the
  /// socket closed, not leaked).
  explicit RawSocket(const std::string& addr = "127.0.0.1", std::uint16_t port = 0)
      : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)) {
    sockaddr_in a = address(addr, port);
    if (!fd_ || ::bind(fd_.get(), reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      throw std::runtime_error("udp socket on " + addr + ":" + std::to_string(port) + ": " +
                               std::strerror(errno));
    }
    socklen_t len = sizeof a;
    getsockname(fd_.get(), reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }

  static sockaddr_in address(const std::string& addr, std::uint16_t port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    inet_pton(AF_INET, addr.c_str(), &a.sin_addr);
    return a;
  }
  [[nodiscard]] std::uint16_t port() const { return port_; }
  void send_to(const sockaddr_in& to, const std::uint8_t* data, std::size_t n) const {
    (void)::sendto(fd_.get(), data, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  }
  /// One datagram within `timeout_ms`; its size (0: none), the sender in `from`.
  std::size_t recv(udp::Buffer& b, sockaddr_in& from, int timeout_ms) const {
    pollfd p{fd_.get(), POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return 0;
    socklen_t fl = sizeof from;
    const ssize_t n =
        ::recvfrom(fd_.get(), b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&from), &fl);
    return n > 0 ? static_cast<std::size_t>(n) : 0;
  }

 private:
  common::UniqueFd fd_;
  std::uint16_t port_ = 0;
};

/// Waits (up to `timeout_ms`) for a packet of type `want`, decoding its header into `h`.
inline std::size_t recv_type(const RawSocket& s, udp::Type want, udp::Buffer& b, udp::Header& h,
                             int timeout_ms, sockaddr_in* from_out = nullptr) {
  const std::uint64_t end = now_ns() + std::uint64_t(timeout_ms) * 1'000'000;
  while (now_ns() < end) {
    sockaddr_in from{};
    const std::size_t n = s.recv(b, from, 20);
    udp::Reject why{};
    if (n == 0) continue;
    const bool ok = udp::decode_header({b.data(), n}, h, why);
    if ((ok || why == udp::Reject::kVersion) && h.type == want) {
      if (from_out != nullptr) *from_out = from;
      return n;
    }
  }
  return 0;
}

}  // namespace hapticd::test::udp_test
