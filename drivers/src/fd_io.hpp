// Shared non-blocking fd I/O with deadlines for the serial and TCP transports (private), and
// their common base: the connection's fd, the last failure, read/write through these functions.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>

#include "hapticd/drivers/transport.hpp"

namespace hapticd::drivers::detail {

/// Wait up to timeout_ns for input on fd and read what is there. `stream_socket`: a read of 0
/// bytes means the peer closed.
IoResult fd_read(int fd, std::span<std::uint8_t> buf, std::int64_t timeout_ns, bool stream_socket,
                 int& err) noexcept;
/// Write everything within timeout_ns.
Status fd_write(int fd, std::span<const std::uint8_t> bytes, std::int64_t timeout_ns, bool socket,
                int& err) noexcept;
std::string errno_text(int err);

/// What the serial and TCP transports share: the open connection's fd, read and write with
/// deadlines through fd_read/fd_write recording the errno of a failure, and last_error() as
/// "what_: strerror". The derived class opens and closes fd_ and sets what_ and err_ on its own
/// failures.
class FdTransport : public Transport {
 public:
  [[nodiscard]] bool is_open() const noexcept override { return fd_ >= 0; }
  IoResult read(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept override {
    int err = 0;
    const auto r = fd_read(fd_, buf, timeout_ns, stream_socket_, err);
    if (err != 0) err_ = err;
    return r;
  }
  Status write(std::span<const std::uint8_t> bytes, std::int64_t timeout_ns) noexcept override {
    int err = 0;
    const auto s = fd_write(fd_, bytes, timeout_ns, stream_socket_, err);
    if (err != 0) err_ = err;
    return s;
  }
  [[nodiscard]] std::string last_error() const override {
    return what_ + (err_ != 0 ? ": " + errno_text(err_) : "");
  }

 protected:
  /// `stream_socket`: a TCP connection (a read of 0 bytes is the peer closing); `what`: the
  /// description of the last failure until there is one.
  FdTransport(bool stream_socket, std::string what)
      : what_(std::move(what)), stream_socket_(stream_socket) {}

  int fd_ = -1;
  int err_ = 0;
  std::string what_;

 private:
  bool stream_socket_;
};

}  // namespace hapticd::drivers::detail
