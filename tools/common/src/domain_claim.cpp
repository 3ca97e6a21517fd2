#include "hapticd/tools/domain_claim.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace hapticd::tools {

DomainClaim& DomainClaim::operator=(DomainClaim&& o) noexcept {
  if (this != &o) {
    release();
    id_ = o.id_;
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

DomainClaim::~DomainClaim() {
  release();
}

void DomainClaim::release() noexcept {
  if (fd_ >= 0) ::close(fd_);  // closing the only descriptor drops the flock
  fd_ = -1;
}

DomainClaim try_claim_domain(std::uint32_t id) {
  ::mkdir(kDomainLockDir, 01777);  // (exists after the first claim)
  ::chmod(kDomainLockDir, 01777);  // another user's run may share the machine
  const std::string path = std::string(kDomainLockDir) + "/" + std::to_string(id) + ".lock";
  const int fd = ::open(path.c_str(), O_RDONLY | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) return {id, -1};
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return {id, -1};
  }
  return {id, fd};
}

DomainClaim claim_domain(std::uint32_t first, std::uint32_t count, std::uint32_t start) {
  if (count == 0) return {first, -1};
  start %= count;
  for (std::uint32_t k = 0; k < count; ++k) {
    DomainClaim c = try_claim_domain(first + (start + k) % count);
    if (c.held()) return c;
  }
  return {first + start, -1};
}

}  // namespace hapticd::tools
