#include "rt.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "periodic.hpp"

namespace hapticd::daemon {

RtResult lock_all_memory() {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return {true, {}};
  return {false, std::string("mlockall: ") + std::strerror(errno)};
}

RtResult set_fifo(pthread_t thread, int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(thread, SCHED_FIFO, &sp);
  if (rc == 0) return {true, {}};
  return {false, "SCHED_FIFO priority " + std::to_string(priority) + ": " + std::strerror(rc)};
}

RtResult set_affinity(pthread_t thread, const std::vector<int>& cpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int c : cpus) {
    if (c < 0 || c >= CPU_SETSIZE) return {false, "CPU " + std::to_string(c) + " out of range"};
    CPU_SET(c, &set);
  }
  const int rc = pthread_setaffinity_np(thread, sizeof set, &set);
  if (rc == 0) return {true, {}};
  std::string list;
  for (int c : cpus)
    list += (list.empty() ? "" : ",") + std::to_string(c);
  return {false, "CPU affinity " + list + ": " + std::strerror(rc)};
}

namespace {
// Each frame touches 32 KiB of stack, page by page; recursion walks down the stack.
__attribute__((noinline)) void touch_stack(unsigned left) noexcept {
  volatile unsigned char buf[32 * 1024];
  for (unsigned i = 0; i < sizeof buf; i += 4096)
    buf[i] = 0;
  if (left > sizeof buf) touch_stack(left - static_cast<unsigned>(sizeof buf));
}
}  // namespace

void prefault_stack(unsigned kib) noexcept {
  if (kib == 0) return;
  touch_stack((kib > 8192 ? 8192 : kib) * 1024u);
}

std::string RtGrant::describe() const {
  std::string s = fifo ? "SCHED_FIFO priority " + std::to_string(priority) : "normal scheduling";
  s += memory_locked ? ", memory locked" : ", memory not locked";
  if (affinity) {
    s += ", CPUs ";
    for (std::size_t i = 0; i < cpus.size(); ++i)
      s += (i ? "," : "") + std::to_string(cpus[i]);
  } else {
    s += ", any CPU";
  }
  return s;
}

RtGrant apply_servo_realtime(const RealtimeConfig& cfg) {
  RtGrant g;
  auto refuse = [&](const std::string& msg) {
    if (cfg.policy == RtPolicy::kEnforce) {
      throw std::runtime_error("real-time set-up refused (realtime.policy = enforce): " + msg);
    }
    g.refused.push_back(msg);
  };
  // One request's outcome: granted or not into the grant's flag, a refusal to the policy.
  auto take = [&](const RtResult& r, bool& granted) {
    granted = r.ok;
    if (!r.ok) refuse(r.message);
    return r.ok;
  };
  if (cfg.lock_memory) take(lock_all_memory(), g.memory_locked);
  if (!cfg.servo_cpus.empty() && take(set_affinity(pthread_self(), cfg.servo_cpus), g.affinity)) {
    g.cpus = cfg.servo_cpus;
  }
  if (cfg.servo_priority > 0 && take(set_fifo(pthread_self(), cfg.servo_priority), g.fifo)) {
    g.priority = cfg.servo_priority;
  }
  prefault_stack(cfg.stack_prefault_kib);
  return g;
}

void sleep_until_ns(std::uint64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000ull);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000ull);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace hapticd::daemon
