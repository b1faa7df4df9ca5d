#include "rt/loop.hpp"

#include <stdexcept>
#include <string>

namespace platehand::rt {

const char* to_string(LoopExit exit) noexcept {
  switch (exit) {
    case LoopExit::kStopRequested: return "stop_requested";
    case LoopExit::kMaxCycles: return "max_cycles";
    case LoopExit::kDeactivated: return "deactivated";
    case LoopExit::kError: return "error";
  }
  return "?";
}

FixedRateLoop::FixedRateLoop(Clock& clock, std::int64_t period_ns) : clock_(clock), period_ns_(period_ns) {
  if (period_ns <= 0)
    throw std::invalid_argument("loop period must be positive, got " + std::to_string(period_ns) + " ns");
}

using hal::worst;

hal::ReturnType FixedRateLoop::run_one_cycle(CycleParticipant& participant) noexcept {
  const bool first = !started_;
  if (!started_) {
    next_deadline_ns_ = clock_.now_ns() + period_ns_;
    last_wake_ns_ = next_deadline_ns_ - period_ns_;
    started_ = true;
  }
  clock_.sleep_until(next_deadline_ns_);
  const std::int64_t wake_ns = clock_.now_ns();
  if (!first) stats_.record_gap(wake_ns - last_wake_ns_);
  CycleTime time;
  time.cycle = cycle_;
  time.deadline_ns = next_deadline_ns_;
  time.now_ns = wake_ns;
  time.dt_s = static_cast<double>(wake_ns - last_wake_ns_) * 1e-9;
  time.period_ns = period_ns_;
  last_wake_ns_ = wake_ns;

  hal::ReturnType status = participant.read(time);
  if (status == hal::ReturnType::kOk) status = worst(status, participant.update(time));
  // write() runs even after an update error so the participant can command a safe stop.
  if (status != hal::ReturnType::kDeactivate) status = worst(status, participant.write(time));

  const std::int64_t done_ns = clock_.now_ns();
  stats_.record_cycle(wake_ns - next_deadline_ns_, done_ns - wake_ns);
  next_deadline_ns_ += period_ns_;
  if (done_ns > next_deadline_ns_) {
    const auto missed = static_cast<std::uint64_t>((done_ns - next_deadline_ns_) / period_ns_ + 1);
    stats_.record_overrun(missed);
    next_deadline_ns_ += static_cast<std::int64_t>(missed) * period_ns_;
  }
  ++cycle_;
  return status;
}

LoopExit FixedRateLoop::run(CycleParticipant& participant, std::uint64_t max_cycles) noexcept {
  stop_requested_.store(false, std::memory_order_release);
  for (std::uint64_t n = 0; max_cycles == 0 || n < max_cycles; ++n) {
    if (stop_requested_.load(std::memory_order_acquire)) return LoopExit::kStopRequested;
    const hal::ReturnType status = run_one_cycle(participant);
    if (status == hal::ReturnType::kDeactivate) return LoopExit::kDeactivated;
    if (status == hal::ReturnType::kError) return LoopExit::kError;
  }
  return LoopExit::kMaxCycles;
}

}  // namespace platehand::rt
