// For a benchmark's main, which ctest's environment does not reach: this process's Cyclone, and
// the children it starts, on the shipped loopback configuration.
#pragma once

#include <cstdlib>

#include "test_domain.hpp"

namespace hapticd::daemon::dds::test {

inline void use_loopback_config() {
  ::setenv("CYCLONEDDS_URI", ("file://" + loopback_config()).c_str(), 1);
}

}  // namespace hapticd::daemon::dds::test
