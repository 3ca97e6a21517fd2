#include "log.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <ctime>

namespace hapticd::daemon {
namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::kInfo)};

void write_all(const char* buf, std::size_t n) noexcept {
  while (n > 0) {
    const ssize_t w = ::write(STDERR_FILENO, buf, n);
    if (w < 0) return;
    buf += w;
    n -= static_cast<std::size_t>(w);
  }
}
}  // namespace

void set_log_level(LogLevel level) noexcept {
  g_level.store(static_cast<int>(level), std::memory_order_relaxed);
}

bool log_enabled(LogLevel level) noexcept {
  return static_cast<int>(level) <= g_level.load(std::memory_order_relaxed);
}

void log_line(LogLevel level, const char* fmt, ...) noexcept {
  if (!log_enabled(level)) return;
  char buf[1024];
  int n = std::snprintf(buf, sizeof buf, "<%d>hapticd: ", static_cast<int>(level));
  va_list ap;
  va_start(ap, fmt);
  const int m = std::vsnprintf(buf + n, sizeof buf - static_cast<std::size_t>(n) - 1, fmt, ap);
  va_end(ap);
  if (m > 0) n += std::min(m, static_cast<int>(sizeof buf) - n - 2);
  buf[n++] = '\n';
  write_all(buf, static_cast<std::size_t>(n));
}

void RtLog::log(LogLevel level, const char* fmt, long long a, long long b, long long c) noexcept {
  RtLogRecord r;
  r.time_ns = monotonic_ns();
  r.level = level;
  r.fmt = fmt;
  r.args[0] = a;
  r.args[1] = b;
  r.args[2] = c;
  (void)ring_.try_push(r);
}

int RtLog::drain() noexcept {
  int n = 0;
  RtLogRecord r;
  while (ring_.try_pop(r)) {
    ++n;
    if (r.fmt == nullptr) continue;
    char text[512];
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
    std::snprintf(text, sizeof text, r.fmt, r.args[0], r.args[1], r.args[2]);
#pragma GCC diagnostic pop
    log_line(r.level, "servo: %s", text);
  }
  return n;
}

std::uint64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

}  // namespace hapticd::daemon
