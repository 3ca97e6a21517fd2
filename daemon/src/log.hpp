// Logging. Non-RT threads write lines to stderr with journald's "<N>" priority prefixes (sd-daemon
// levels: 3 error, 4 warning, 5 notice, 6 info, 7 debug). The servo thread never formats or writes:
// it pushes fixed records into RtLog, which a non-RT thread drains into the same stderr stream.
#pragma once

#include <cstdint>

#include "hapticd/daemon/config.hpp"
#include "hapticd/daemon/dds/spsc_ring.hpp"

namespace hapticd::daemon {

/// Lowest level written (default info). Thread-safe.
void set_log_level(LogLevel level) noexcept;
[[nodiscard]] bool log_enabled(LogLevel level) noexcept;

/// Writes one line "<N>hapticd: text" to stderr (one write(2), so lines from threads never mix).
void log_line(LogLevel level, const char* fmt, ...) noexcept __attribute__((format(printf, 2, 3)));

/// One record of the servo thread's log channel: a static format string with up to three integer
/// arguments, formatted later by the draining thread.
struct RtLogRecord {
  std::uint64_t time_ns = 0;
  LogLevel level = LogLevel::kInfo;
  const char* fmt = nullptr;  ///< string literal; its conversions are all %lld
  long long args[3] = {0, 0, 0};
};

/// The non-blocking log channel out of the servo thread.
class RtLog {
 public:
  /// Servo side: never blocks, allocates or writes; a full ring drops the record (counted).
  void log(LogLevel level, const char* fmt, long long a = 0, long long b = 0,
           long long c = 0) noexcept;
  /// Non-RT side: writes every queued record to stderr; returns how many.
  int drain() noexcept;
  [[nodiscard]] std::uint64_t dropped() const noexcept { return ring_.dropped(); }

 private:
  dds::SpscRing<RtLogRecord, 256> ring_;  // the publisher's ring: one tested SPSC queue
};

/// CLOCK_MONOTONIC in ns.
std::uint64_t monotonic_ns() noexcept;

}  // namespace hapticd::daemon
