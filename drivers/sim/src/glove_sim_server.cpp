// The simulated glove on a line (glove_sim.hpp, SimGloveServer): a pty (with a stable link to it)
// or a TCP client connection, the thread that carries the host's bytes to GloveProtocolSim
// (glove_protocol_sim.cpp) and its records back, and the unplug / replug / stall faults of the
// line itself.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "hapticd/common/unique_fd.hpp"
#include "hapticd/drivers/glove_session.hpp"
#include "hapticd/drivers/sim/glove_sim.hpp"

namespace hapticd::sim {

SimGloveServer::SimGloveServer(GloveSimConfig cfg, std::shared_ptr<const MotionSource> motion)
    : realtime_priority_(cfg.realtime_priority), sim_(std::move(cfg), std::move(motion)) {}

SimGloveServer::SimGloveServer(GloveSimConfig cfg, std::shared_ptr<const RawRecording> raw)
    : realtime_priority_(cfg.realtime_priority), sim_(std::move(cfg), std::move(raw)) {}

SimGloveServer::~SimGloveServer() {
  stop();
}

bool SimGloveServer::open_pty() {
  common::UniqueFd m(::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!m || ::grantpt(m.get()) != 0 || ::unlockpt(m.get()) != 0) return false;
  char name[128];
  if (::ptsname_r(m.get(), name, sizeof name) != 0) return false;
  termios tio{};
  if (::tcgetattr(m.get(), &tio) == 0) {
    ::cfmakeraw(&tio);
    ::tcsetattr(m.get(), TCSANOW, &tio);
  }
  fd_ = m.release();
  pty_path_ = name;
  if (!link_path_.empty()) {
    const std::string tmp = link_path_ + ".tmp";
    ::unlink(tmp.c_str());
    if (::symlink(name, tmp.c_str()) != 0 || ::rename(tmp.c_str(), link_path_.c_str()) != 0) {
      return false;
    }
  }
  return true;
}

bool SimGloveServer::connect_tcp() {
  common::UniqueFd s(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (!s) return false;
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(tcp_port_);
  ::inet_pton(AF_INET, tcp_address_.c_str(), &sa.sin_addr);
  if (::connect(s.get(), reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) return false;
  const int one = 1;
  ::setsockopt(s.get(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  ::fcntl(s.get(), F_SETFL, ::fcntl(s.get(), F_GETFL) | O_NONBLOCK);
  const char hello = 'o';
  if (::send(s.get(), &hello, 1, MSG_NOSIGNAL) != 1) return false;
  fd_ = s.release();
  return true;
}

void SimGloveServer::close_fd() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (mode_ == Mode::kPty) pty_path_.clear();
}

void SimGloveServer::serve_pty(const std::string& link_path) {
  std::lock_guard lk(mu_);
  if (running_) throw std::logic_error("glove sim: already serving");
  mode_ = Mode::kPty;
  link_path_ = link_path;
  if (!open_pty())
    throw std::runtime_error(std::string("glove sim: cannot create pty: ") + std::strerror(errno));
  running_ = true;
  thread_ = std::thread([this] { run(); });
  apply_realtime_priority();
}

void SimGloveServer::serve_tcp_client(const std::string& address, std::uint16_t port) {
  std::lock_guard lk(mu_);
  if (running_) throw std::logic_error("glove sim: already serving");
  in_addr a{};
  if (::inet_pton(AF_INET, address.c_str(), &a) != 1) {
    throw std::invalid_argument("glove sim: bad address '" + address + "'");
  }
  mode_ = Mode::kTcp;
  tcp_address_ = address;
  tcp_port_ = port;
  running_ = true;
  thread_ = std::thread([this] { run(); });
  apply_realtime_priority();
}

void SimGloveServer::apply_realtime_priority() noexcept {
  const int prio = realtime_priority_;
  if (prio <= 0) return;
  sched_param sp{};
  sp.sched_priority = prio;
  (void)pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &sp);  // best effort
}

void SimGloveServer::stop() {
  {
    std::lock_guard lk(mu_);
    if (!running_) return;
    running_ = false;
  }
  if (thread_.joinable()) thread_.join();
  std::lock_guard lk(mu_);
  close_fd();
  if (!link_path_.empty()) ::unlink(link_path_.c_str());
}

std::string SimGloveServer::pty_path() const {
  std::lock_guard lk(mu_);
  return pty_path_;
}

void SimGloveServer::unplug() {
  std::lock_guard lk(mu_);
  plugged_ = false;
  close_fd();
  // The device node goes, as a USB-serial adapter's does: a link left pointing at the freed
  // /dev/pts/N would let the driver open whichever pty reuses that number next (another glove
  // simulator's, in parallel tests) and read a stranger's records.
  if (mode_ == Mode::kPty && !link_path_.empty()) ::unlink(link_path_.c_str());
  sim_.stop_streaming();
}

void SimGloveServer::replug() {
  std::lock_guard lk(mu_);
  plugged_ = true;
  sim_.stop_streaming();
  if (mode_ == Mode::kPty && fd_ < 0) open_pty();
}

void SimGloveServer::stall_for(std::uint64_t ns) {
  std::lock_guard lk(mu_);
  sim_.stall_until(drivers::monotonic_ns() + ns);
}
void SimGloveServer::inject_garbage(std::size_t bytes) {
  std::lock_guard lk(mu_);
  sim_.inject_garbage(bytes);
}
void SimGloveServer::drop_bytes(std::size_t records) {
  std::lock_guard lk(mu_);
  sim_.drop_bytes(records);
}
std::uint64_t SimGloveServer::longest_record_gap_ns() const {
  std::lock_guard lk(mu_);
  return sim_.longest_record_gap_ns();
}

std::uint64_t SimGloveServer::records_sent() const {
  std::lock_guard lk(mu_);
  return sim_.records_sent();
}
double SimGloveServer::rate_hz() const {
  std::lock_guard lk(mu_);
  return sim_.rate_hz();
}
bool SimGloveServer::filter_on() const {
  std::lock_guard lk(mu_);
  return sim_.filter_on();
}
std::vector<std::string> SimGloveServer::command_log() const {
  std::lock_guard lk(mu_);
  return sim_.command_log();
}

void SimGloveServer::run() {
  std::vector<std::uint8_t> out;
  std::array<std::uint8_t, 512> in{};
  std::uint64_t next_connect_ns = 0;
  while (true) {
    int fd = -1;
    std::uint64_t wait_ns = 5'000'000;
    {
      std::lock_guard lk(mu_);
      if (!running_) return;
      const std::uint64_t now = drivers::monotonic_ns();
      if (mode_ == Mode::kTcp && fd_ < 0 && plugged_ && now >= next_connect_ns) {
        if (!connect_tcp()) next_connect_ns = now + 50'000'000;
      }
      fd = fd_;
      if (fd >= 0) {
        const std::uint64_t due = sim_.next_due_ns(now);
        wait_ns = due > now ? std::min<std::uint64_t>(due - now, 5'000'000) : 0;
      }
    }
    if (fd < 0) {
      ::usleep(2000);
      continue;
    }
    pollfd pfd{fd, POLLIN, 0};
    const timespec ts{0, static_cast<long>(wait_ns)};
    const int r = ::ppoll(&pfd, 1, &ts, nullptr);
    std::lock_guard lk(mu_);
    if (!running_) return;
    if (fd_ != fd) continue;  // unplugged meanwhile
    const std::uint64_t now = drivers::monotonic_ns();
    out.clear();
    bool hangup = false;
    if (r > 0 && (pfd.revents & POLLIN) != 0) {
      const ssize_t n = ::read(fd, in.data(), in.size());
      if (n > 0) {
        sim_.on_input(in.data(), static_cast<std::size_t>(n), now, out);
      } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        hangup = true;
      }
    } else if (r > 0 && (pfd.revents & (POLLHUP | POLLERR)) != 0) {
      hangup = true;
    }
    if (hangup) {
      if (mode_ == Mode::kTcp) {  // the host dropped us: reconnect like the glove would
        close_fd();
        sim_.stop_streaming();
        next_connect_ns = now + 20'000'000;
        continue;
      }
      // pty with no slave open (driver not there yet or reconnecting): idle, keep the pty.
      sim_.stop_streaming();
      mu_.unlock();
      ::usleep(2000);
      mu_.lock();
      continue;
    }
    sim_.tick(now, out);
    std::size_t off = 0;
    while (off < out.size()) {
      const ssize_t w = mode_ == Mode::kTcp
                            ? ::send(fd, out.data() + off, out.size() - off, MSG_NOSIGNAL)
                            : ::write(fd, out.data() + off, out.size() - off);
      if (w > 0) {
        off += static_cast<std::size_t>(w);
      } else {
        break;  // nobody reading (full buffer) or gone: a serial line drops the bytes too
      }
    }
  }
}

}  // namespace hapticd::sim
