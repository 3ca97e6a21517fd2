// DDS domain ids for tests: one per test process, so parallel tests (and other people's test runs
// on the same machine) do not see each other's samples.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <string>

namespace hapticd::daemon::dds::test {

/// Where test processes claim their domains (one lock file per domain id).
inline constexpr const char* kDomainLockDir = "/tmp/hapticd-test-domains";

/// Claims the first domain id in 20..219 from 20 + `start` (cycling) that no other open claim
/// holds, with an flock on kDomainLockDir/ID.lock kept for the life of the process (the kernel
/// drops it at exit, also on a crash). If no lock can be taken (no /tmp), 20 + start % 200.
inline std::uint32_t claim_test_domain(std::uint32_t start) {
  start %= 200;
  ::mkdir(kDomainLockDir, 01777);  // (exists already after the first test)
  ::chmod(kDomainLockDir, 01777);  // another user's run may share the machine
  for (std::uint32_t k = 0; k < 200; ++k) {
    const std::uint32_t d = 20 + (start + k) % 200;
    const std::string path = std::string(kDomainLockDir) + "/" + std::to_string(d) + ".lock";
    const int fd = ::open(path.c_str(), O_RDONLY | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return d;  // fd stays open: the claim
    ::close(fd);
  }
  return 20 + start;
}

/// This process's domain id: the first free one from its process id on (claim_test_domain), the
/// same for every call. Two test processes whose ids are equal modulo 200, which a ctest -j run
/// meets, would otherwise read each other's daemons.
inline std::uint32_t test_domain_id() {
  static const std::uint32_t id = claim_test_domain(static_cast<std::uint32_t>(::getpid()));
  return id;
}

/// The shipped loopback configuration (the product's file, not a test copy).
inline std::string loopback_config() {
  return std::string(HAPTICD_CONFIG_DIR) + "/dds/cyclonedds-loopback.xml";
}

}  // namespace hapticd::daemon::dds::test
