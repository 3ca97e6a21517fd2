// libFuzzer target: the force-control settings loader (config/force_control.ini), fed any file
// content through a memfd (read as /proc/self/fd/N). Any input either loads into settings with
// finite, non-negative times and bounds or throws a std::exception; nothing else.
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string>

#include "hapticd/force_control/settings.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const int fd = ::memfd_create("fuzz-force-settings", MFD_CLOEXEC);
  if (fd < 0) std::abort();
  if (size > 0 && ::write(fd, data, size) != static_cast<ssize_t>(size)) std::abort();
  try {
    const auto s = hapticd::force::load_settings("/proc/self/fd/" + std::to_string(fd));
    for (double v : {s.ramp_in_s, s.near_zero_force_n, s.fault_ramp_s, s.stale_input_s,
                     s.wrist_stale_input_s, s.max_position_m, s.max_speed_m_s}) {
      if (!std::isfinite(v) || v < 0.0) std::abort();
    }
  } catch (const std::exception&) {
  }
  ::close(fd);
  return 0;
}
