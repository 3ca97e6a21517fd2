// TCP listener for the CyberGlove III WiFi link: the glove connects and sends 'o'.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <stdexcept>

#include "fd_io.hpp"
#include "hapticd/common/unique_fd.hpp"
#include "hapticd/drivers/transport.hpp"

namespace hapticd::drivers {
namespace {

class TcpListenerTransport final : public detail::FdTransport {
 public:
  TcpListenerTransport(std::string address, std::uint16_t port, std::int64_t accept_timeout_ns)
      : FdTransport(true, "tcp"),
        address_(std::move(address)),
        port_(port),
        accept_timeout_ns_(accept_timeout_ns) {
    in_addr a{};
    if (::inet_pton(AF_INET, address_.c_str(), &a) != 1) {
      throw std::invalid_argument("tcp: bad IPv4 address '" + address_ + "'");
    }
    if (!listen()) throw std::runtime_error("tcp: " + last_error());
  }
  ~TcpListenerTransport() override { close(); }

  Status open() noexcept override {
    close();
    if (!listen_fd_ && !listen()) return Status::kIoError;
    pollfd pfd{listen_fd_.get(), POLLIN, 0};
    const int ms = static_cast<int>(accept_timeout_ns_ / 1'000'000);
    const int r = ::poll(&pfd, 1, ms);
    if (r <= 0) {
      what_ = "no glove connected to " + describe();
      err_ = 0;
      return Status::kTimeout;
    }
    fd_ = ::accept4(listen_fd_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd_ < 0) {
      err_ = errno;
      what_ = "accept";
      return Status::kIoError;
    }
    const int one = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    // The glove greets with 'o'.
    std::uint8_t hello = 0;
    int err = 0;
    const auto rr = detail::fd_read(fd_, {&hello, 1}, 1'000'000'000, true, err);
    if (rr.status != Status::kOk || hello != 'o') {
      what_ = "glove did not send its 'o' greeting";
      err_ = err;
      close();
      return Status::kProtocolError;
    }
    return Status::kOk;
  }

  void close() noexcept override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  void discard_input() noexcept override {
    std::uint8_t junk[512];
    int err = 0;
    while (detail::fd_read(fd_, junk, 0, true, err).status == Status::kOk) {
    }
  }
  [[nodiscard]] std::string describe() const override {
    return "tcp:" + address_ + ":" + std::to_string(bound_port_ != 0 ? bound_port_ : port_);
  }
  [[nodiscard]] std::uint16_t bound_port() const noexcept { return bound_port_; }

 private:
  bool listen() noexcept {
    listen_fd_.reset(::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
    if (!listen_fd_) {
      err_ = errno;
      what_ = "socket";
      return false;
    }
    const int one = 1;
    ::setsockopt(listen_fd_.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(port_);
    ::inet_pton(AF_INET, address_.c_str(), &sa.sin_addr);
    if (::bind(listen_fd_.get(), reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0 ||
        ::listen(listen_fd_.get(), 1) != 0) {
      err_ = errno;
      what_ = "bind/listen " + address_ + ":" + std::to_string(port_);
      listen_fd_.reset();
      return false;
    }
    socklen_t len = sizeof sa;
    ::getsockname(listen_fd_.get(), reinterpret_cast<sockaddr*>(&sa), &len);
    bound_port_ = ntohs(sa.sin_port);
    return true;
  }

  std::string address_;
  std::uint16_t port_;
  std::uint16_t bound_port_ = 0;
  std::int64_t accept_timeout_ns_;
  common::UniqueFd listen_fd_;
};

}  // namespace

std::unique_ptr<Transport> make_tcp_listener_transport(std::string address, std::uint16_t port,
                                                       std::int64_t accept_timeout_ns) {
  return std::make_unique<TcpListenerTransport>(std::move(address), port, accept_timeout_ns);
}

std::uint16_t tcp_bound_port(const Transport& t) noexcept {
  const auto* tcp = dynamic_cast<const TcpListenerTransport*>(&t);
  return tcp != nullptr ? tcp->bound_port() : 0;
}

}  // namespace hapticd::drivers
