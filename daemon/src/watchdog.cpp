// systemd's watchdog: fed while the servo loop ticks, also while the control thread waits on a
// long job.
#include <signal.h>

#include "daemon_impl.hpp"

namespace hapticd::daemon::detail {

void Daemon::feed_watchdog(std::uint64_t now) {
  // The watchdog is fed only while the servo loop is ticking.
  const std::uint64_t ticks = servo_->stats().ticks.load(std::memory_order_relaxed);
  notifier_.watchdog(now, ticks != watchdog_ticks_);
  if (ticks != watchdog_ticks_) watchdog_ticks_ = ticks;
}

bool Daemon::keep_alive() noexcept {
  servo_->log().drain();
  feed_watchdog(monotonic_ns());
  // Blocked in every thread, a stop signal stays pending until control_loop reads its signalfd.
  sigset_t pending;
  sigemptyset(&pending);
  if (::sigpending(&pending) != 0) return true;
  return sigismember(&pending, SIGTERM) != 1 && sigismember(&pending, SIGINT) != 1;
}

}  // namespace hapticd::daemon::detail
