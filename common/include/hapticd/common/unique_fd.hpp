// An owned file descriptor: closed when its owner goes (a scope left by an error, a destructor),
// so that every early return and every exception of set-up code releases it without a close()
// written on each path.
#pragma once

#include <utility>

namespace hapticd::common {

/// Owns one file descriptor, or none (-1; any negative value given is taken as none), and
/// closes it when destroyed, reset or assigned over. Move-only. Nothing here allocates, throws
/// or retries: a close is one close(2) (its error ignored: the descriptor is gone either way).
class UniqueFd {
 public:
  UniqueFd() noexcept = default;
  explicit UniqueFd(int fd) noexcept : fd_(fd < 0 ? -1 : fd) {}
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept {
    if (this != &other) reset(other.release());
    return *this;
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd() { reset(); }

  /// The descriptor, or -1.
  [[nodiscard]] int get() const noexcept { return fd_; }
  /// True while it holds a descriptor.
  [[nodiscard]] explicit operator bool() const noexcept { return fd_ >= 0; }
  /// Gives the descriptor up, not closed (the caller owns it now); holds none after.
  [[nodiscard]] int release() noexcept { return std::exchange(fd_, -1); }
  /// Closes the held descriptor (unless it is `fd` itself) and holds `fd` instead.
  void reset(int fd = -1) noexcept;

 private:
  int fd_ = -1;
};

}  // namespace hapticd::common
