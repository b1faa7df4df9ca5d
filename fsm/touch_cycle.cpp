#include "fsm/touch_cycle.hpp"

namespace platehand::fsm {

hal::ReturnType TouchCycle::read(const rt::CycleTime& time) noexcept {
  const hal::ReturnType r = arm_.read(inputs_.arm);
  inputs_.now_ns = time.now_ns;
  inputs_.freshness = r == hal::ReturnType::kOk ? monitor_.check(inputs_.arm.header, time.now_ns)
                                                : hal::SampleFreshness::kStale;
  return hal::ReturnType::kOk;  // a bad read shows up as a stale stream to the routine
}

hal::ReturnType TouchCycle::update(const rt::CycleTime&) noexcept {
  outputs_ = routine_.step(inputs_);
  inputs_.start = false;
  inputs_.abort = false;
  return hal::ReturnType::kOk;
}

hal::ReturnType TouchCycle::write(const rt::CycleTime&) noexcept {
  if (arm_.write(outputs_.command) != hal::ReturnType::kOk) ++write_errors_;
  return hal::ReturnType::kOk;
}

}  // namespace platehand::fsm
