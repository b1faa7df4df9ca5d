#include "rt/clock.hpp"

#include <cerrno>
#include <ctime>

namespace platehand::rt {

std::int64_t MonotonicClock::now_ns() const noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void MonotonicClock::sleep_until(std::int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
  // clock_nanosleep returns the error number (not -1/errno); retry on signal interruption.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

void VirtualClock::sleep_until(std::int64_t deadline_ns) noexcept {
  std::int64_t current = now_ns_.load(std::memory_order_acquire);
  while (current < deadline_ns &&
         !now_ns_.compare_exchange_weak(current, deadline_ns, std::memory_order_acq_rel)) {
  }
}

}  // namespace platehand::rt
