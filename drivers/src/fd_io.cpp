#include "fd_io.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "hapticd/drivers/glove_session.hpp"

namespace hapticd::drivers::detail {
namespace {

timespec to_timespec(std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  return timespec{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
}

bool is_gone(int e) noexcept {
  return e == EIO || e == ENXIO || e == ENODEV || e == ECONNRESET || e == EPIPE || e == ENOTCONN ||
         e == EBADF || e == ESHUTDOWN || e == ETIMEDOUT;
}

}  // namespace

std::string errno_text(int err) {
  return std::strerror(err);
}

IoResult fd_read(int fd, std::span<std::uint8_t> buf, std::int64_t timeout_ns, bool stream_socket,
                 int& err) noexcept {
  if (fd < 0) return {Status::kDisconnected, 0};
  pollfd pfd{fd, POLLIN, 0};
  const timespec ts = to_timespec(timeout_ns);
  int r = 0;
  do {
    r = ::ppoll(&pfd, 1, &ts, nullptr);
  } while (r < 0 && errno == EINTR);
  if (r < 0) {
    err = errno;
    return {Status::kIoError, 0};
  }
  if (r == 0) return {Status::kTimeout, 0};
  if ((pfd.revents & POLLNVAL) != 0) return {Status::kDisconnected, 0};
  ssize_t n = 0;
  do {
    n = stream_socket ? ::recv(fd, buf.data(), buf.size(), MSG_DONTWAIT)
                      : ::read(fd, buf.data(), buf.size());
  } while (n < 0 && errno == EINTR);
  if (n > 0) return {Status::kOk, static_cast<std::size_t>(n)};
  if (n == 0) {
    // A socket at EOF, or a tty whose other side hung up.
    if (stream_socket || (pfd.revents & (POLLHUP | POLLERR)) != 0) {
      return {Status::kDisconnected, 0};
    }
    return {Status::kTimeout, 0};
  }
  err = errno;
  if (err == EAGAIN || err == EWOULDBLOCK) return {Status::kTimeout, 0};
  return {is_gone(err) ? Status::kDisconnected : Status::kIoError, 0};
}

Status fd_write(int fd, std::span<const std::uint8_t> bytes, std::int64_t timeout_ns, bool socket,
                int& err) noexcept {
  if (fd < 0) return Status::kDisconnected;
  const std::uint64_t deadline =
      monotonic_ns() + static_cast<std::uint64_t>(std::max<std::int64_t>(timeout_ns, 0));
  std::size_t done = 0;
  while (done < bytes.size()) {
    ssize_t n =
        socket ? ::send(fd, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL | MSG_DONTWAIT)
               : ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      err = errno;
      return is_gone(err) ? Status::kDisconnected : Status::kIoError;
    }
    const std::uint64_t now = monotonic_ns();
    if (now >= deadline) return Status::kTimeout;
    pollfd pfd{fd, POLLOUT, 0};
    const timespec ts = to_timespec(static_cast<std::int64_t>(deadline - now));
    const int r = ::ppoll(&pfd, 1, &ts, nullptr);
    if (r > 0 && (pfd.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) return Status::kDisconnected;
  }
  return Status::kOk;
}

}  // namespace hapticd::drivers::detail
