// DDS domain ids for tests: one per test process, so parallel tests (and other people's test runs
// on the same machine) do not see each other's samples.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <string>
#include <vector>

#include "hapticd/tools/domain_claim.hpp"

namespace hapticd::daemon::dds::test {

/// Where claims are made (one lock file per domain id).
using hapticd::tools::kDomainLockDir;

/// Claims the first domain id in 20..219 from 20 + `start` (cycling) that no other claim holds
/// (hapticd::tools::claim_domain: an flock kept for the life of the process; the soak claims its
/// own 220..229 the same way). If no lock can be taken (no /tmp), 20 + start % 200.
inline std::uint32_t claim_test_domain(std::uint32_t start) {
  static std::vector<hapticd::tools::DomainClaim> held;  // the claims live as long as the process
  hapticd::tools::DomainClaim c = hapticd::tools::claim_domain(20, 200, start);
  const std::uint32_t id = c.id();
  if (c.held()) held.push_back(std::move(c));
  return id;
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
