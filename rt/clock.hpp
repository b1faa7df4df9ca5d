#pragma once
// One clock interface, two implementations. Times are nanoseconds on CLOCK_MONOTONIC
// (real) or since start (virtual).
#include <atomic>
#include <cstdint>

namespace platehand::rt {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t now_ns() const noexcept = 0;                 // RT
  virtual void sleep_until(std::int64_t deadline_ns) noexcept = 0;  // RT
  virtual bool is_virtual() const noexcept = 0;
};

// clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) in an EINTR-safe loop.
class MonotonicClock final : public Clock {
 public:
  std::int64_t now_ns() const noexcept override;
  void sleep_until(std::int64_t deadline_ns) noexcept override;
  bool is_virtual() const noexcept override { return false; }
};

// Advances instantly to each deadline: deterministic and faster than real time.
// advance() lets a test model the time a cycle's work "took".
class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(std::int64_t start_ns = 0) noexcept : now_ns_(start_ns) {}
  std::int64_t now_ns() const noexcept override { return now_ns_.load(std::memory_order_acquire); }
  void sleep_until(std::int64_t deadline_ns) noexcept override;
  bool is_virtual() const noexcept override { return true; }
  void advance(std::int64_t delta_ns) noexcept { now_ns_.fetch_add(delta_ns, std::memory_order_acq_rel); }

 private:
  std::atomic<std::int64_t> now_ns_;
};

}  // namespace platehand::rt
