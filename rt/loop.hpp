#pragma once
// Fixed-rate loop: sleep to an absolute deadline, then read -> update -> write.
// Overruns are counted in whole missed periods and the loop skips ahead to the next
// future deadline (it never tries to "catch up" with a burst of cycles).
#include <atomic>
#include <cstdint>

#include "hal/types.hpp"
#include "rt/clock.hpp"
#include "rt/cycle_stats.hpp"

namespace platehand::rt {

struct CycleTime {
  std::uint64_t cycle = 0;         // 0-based count of executed cycles
  std::int64_t deadline_ns = 0;    // the nominal wake-up time of this cycle
  std::int64_t now_ns = 0;         // the measured wake-up time
  double dt_s = 0.0;               // measured time since the previous wake-up (period on the first)
  std::int64_t period_ns = 0;      // the loop's period
  hal::CycleInfo info() const noexcept { return hal::CycleInfo{now_ns, period_ns}; }  // what drivers get
};

// Whatever the loop drives. All three are RT.
class CycleParticipant {
 public:
  virtual ~CycleParticipant() = default;
  virtual hal::ReturnType read(const CycleTime& time) noexcept = 0;
  virtual hal::ReturnType update(const CycleTime& time) noexcept = 0;
  virtual hal::ReturnType write(const CycleTime& time) noexcept = 0;
};

enum class LoopExit : std::uint8_t { kStopRequested, kMaxCycles, kDeactivated, kError };
const char* to_string(LoopExit exit) noexcept;

class FixedRateLoop {
 public:
  // Throws std::invalid_argument on a non-positive period (non-RT constructor).
  FixedRateLoop(Clock& clock, std::int64_t period_ns);

  // RT. Runs cycles until a participant returns kDeactivate/kError, stop is requested,
  // or `max_cycles` have run (0 = unlimited).
  LoopExit run(CycleParticipant& participant, std::uint64_t max_cycles = 0) noexcept;
  // RT. One cycle; returns the worst status of read/update/write.
  hal::ReturnType run_one_cycle(CycleParticipant& participant) noexcept;

  void request_stop() noexcept { stop_requested_.store(true, std::memory_order_release); }  // any thread

  std::int64_t period_ns() const noexcept { return period_ns_; }
  // The deadline the next cycle will wake at (now + period before the first cycle).
  std::int64_t next_deadline_ns() const noexcept { return started_ ? next_deadline_ns_ : clock_.now_ns() + period_ns_; }
  const CycleStats& stats() const noexcept { return stats_; }
  CycleStats& stats() noexcept { return stats_; }
  std::uint64_t cycles() const noexcept { return cycle_; }
  Clock& clock() noexcept { return clock_; }

 private:
  Clock& clock_;
  std::int64_t period_ns_;
  std::int64_t next_deadline_ns_ = 0;
  std::int64_t last_wake_ns_ = 0;
  std::uint64_t cycle_ = 0;
  bool started_ = false;
  CycleStats stats_;
  std::atomic<bool> stop_requested_{false};
};

}  // namespace platehand::rt
