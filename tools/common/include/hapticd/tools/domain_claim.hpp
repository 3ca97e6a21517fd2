// DDS domain ids claimed for the life of a process, so that tests and soaks running side by side
// on one machine (ctest -j, several people's runs, a 1-hour soak beside a test suite) never share
// a domain and read each other's daemons.
#pragma once

#include <cstdint>
#include <string>

namespace hapticd::tools {

/// Where claims are made: one lock file per domain id, shared by every user of the machine.
inline constexpr const char* kDomainLockDir = "/tmp/hapticd-test-domains";

/// A claim on one domain id: an flock on kDomainLockDir/ID.lock held while the object lives (the
/// kernel drops it at exit, also on a crash or kill -9). Movable, not copyable.
class DomainClaim {
 public:
  DomainClaim() = default;
  DomainClaim(std::uint32_t id, int fd) noexcept : id_(id), fd_(fd) {}
  DomainClaim(DomainClaim&& o) noexcept : id_(o.id_), fd_(o.fd_) { o.fd_ = -1; }
  DomainClaim& operator=(DomainClaim&& o) noexcept;
  DomainClaim(const DomainClaim&) = delete;
  DomainClaim& operator=(const DomainClaim&) = delete;
  ~DomainClaim();

  [[nodiscard]] std::uint32_t id() const noexcept { return id_; }
  /// False when no lock could be taken (no /tmp, or every id in the range held): `id()` is then
  /// only a best guess that nothing protects.
  [[nodiscard]] bool held() const noexcept { return fd_ >= 0; }
  /// Gives the claim up (a caller that found the domain in use by something that does not claim).
  void release() noexcept;

 private:
  std::uint32_t id_ = 0;
  int fd_ = -1;
};

/// Claims the first id of first..first+count-1, trying from first + start % count and cycling,
/// that no other live claim holds. When none can be locked, returns first + start % count, not
/// held.
[[nodiscard]] DomainClaim claim_domain(std::uint32_t first, std::uint32_t count,
                                       std::uint32_t start);

/// Tries one id: held() tells whether it was free.
[[nodiscard]] DomainClaim try_claim_domain(std::uint32_t id);

}  // namespace hapticd::tools
