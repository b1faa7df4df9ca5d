#include "fsm/touch_cycle.hpp"

namespace platehand::fsm {

namespace {
// The worse of two streams: the routine may only act when both are fresh enough.
hal::SampleFreshness worse(hal::SampleFreshness a, hal::SampleFreshness b) noexcept {
  auto rank = [](hal::SampleFreshness f) {
    switch (f) {
      case hal::SampleFreshness::kFresh: return 0;
      case hal::SampleFreshness::kRepeated: return 1;
      case hal::SampleFreshness::kOutOfOrder: return 2;
      case hal::SampleFreshness::kNeverReceived: return 3;
      case hal::SampleFreshness::kStale: return 4;
    }
    return 4;
  };
  return rank(a) >= rank(b) ? a : b;
}
}  // namespace

hal::ReturnType TouchCycle::read(const rt::CycleTime& time) noexcept {
  // Arm first: in the simulated world its read() advances the world to this cycle.
  const hal::ReturnType arm_read = arm_.read(time.info(), inputs_.arm);
  const hal::ReturnType ft_read = force_torque_.read(time.info(), ft_);
  inputs_.now_ns = time.now_ns;
  const hal::SampleFreshness arm_fresh =
      arm_read == hal::ReturnType::kOk ? monitor_.check(inputs_.arm.header, time.now_ns) : hal::SampleFreshness::kStale;
  // A faulted sensor (bus-off, lost device) is as good as no sensor.
  hal::SampleFreshness ft_fresh = ft_read == hal::ReturnType::kOk ? ft_monitor_.check(ft_.header, time.now_ns)
                                                                  : hal::SampleFreshness::kStale;
  if (ft_.status.bus_fault || ft_.status.device_fault) ft_fresh = hal::SampleFreshness::kStale;
  // The arm's freshness gates the detector; a wrench repeated for a cycle (a sensor
  // slower than the loop) is fine, a stale or faulted one is not.
  const bool ft_usable = ft_fresh == hal::SampleFreshness::kFresh || ft_fresh == hal::SampleFreshness::kRepeated;
  inputs_.freshness = ft_usable ? arm_fresh : worse(arm_fresh, ft_fresh);
  const Eigen::Matrix3d R_base_sensor = inputs_.arm.T_base_tcp.linear() * R_tcp_sensor_;
  inputs_.wrench_base.head<3>() = R_base_sensor * ft_.wrench_sensor.head<3>();
  inputs_.wrench_base.tail<3>() = R_base_sensor * ft_.wrench_sensor.tail<3>();
  return hal::ReturnType::kOk;  // a bad read shows up as a stale stream to the routine
}

hal::ReturnType TouchCycle::update(const rt::CycleTime&) noexcept {
  outputs_ = routine_.step(inputs_);
  inputs_.start = false;
  inputs_.abort = false;
  return hal::ReturnType::kOk;
}

hal::ReturnType TouchCycle::write(const rt::CycleTime& time) noexcept {
  outputs_.command.impedance.measured_wrench_base = inputs_.wrench_base;
  if (arm_.write(time.info(), outputs_.command) != hal::ReturnType::kOk) ++write_errors_;
  if (outputs_.zero_force_torque && force_torque_.request_bias() != hal::ReturnType::kOk) ++write_errors_;
  return hal::ReturnType::kOk;
}

}  // namespace platehand::fsm
