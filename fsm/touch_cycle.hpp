#pragma once
// Glue: one arm + the touch routine as a loop participant (read -> update -> write).
#include <cstdint>

#include "fsm/touch_routine.hpp"
#include "hal/arm.hpp"
#include "hal/stream_monitor.hpp"
#include "rt/loop.hpp"

namespace platehand::fsm {

class TouchCycle final : public rt::CycleParticipant {
 public:
  TouchCycle(hal::ArmInterface& arm, const TouchParams& params, std::int64_t stale_after_ns = 3'000'000) noexcept
      : arm_(arm), routine_(params), monitor_(stale_after_ns) {}

  // Non-RT caller, between cycles: the next cycle starts this touch.
  void request_touch(const TouchRequest& request) noexcept {
    inputs_.request = request;
    inputs_.start = true;
  }
  void request_abort() noexcept { inputs_.abort = true; }

  hal::ReturnType read(const rt::CycleTime& time) noexcept override;
  hal::ReturnType update(const rt::CycleTime& time) noexcept override;
  hal::ReturnType write(const rt::CycleTime& time) noexcept override;

  const TouchRoutine& routine() const noexcept { return routine_; }
  const hal::ArmState& last_state() const noexcept { return inputs_.arm; }
  const TouchOutputs& last_outputs() const noexcept { return outputs_; }
  const hal::StreamMonitor& monitor() const noexcept { return monitor_; }
  std::uint64_t write_errors() const noexcept { return write_errors_; }

 private:
  hal::ArmInterface& arm_;
  TouchRoutine routine_;
  hal::StreamMonitor monitor_;
  TouchInputs inputs_;
  TouchOutputs outputs_;
  std::uint64_t write_errors_ = 0;
};

}  // namespace platehand::fsm
