#pragma once
// Glue: one arm, its wrist force/torque sensor and the touch routine as a loop
// participant (read -> update -> write).
#include <cstdint>

#include "fsm/touch_routine.hpp"
#include "hal/arm.hpp"
#include "hal/force_torque.hpp"
#include "hal/stream_monitor.hpp"
#include "rt/loop.hpp"

namespace platehand::fsm {

class TouchCycle final : public rt::CycleParticipant {
 public:
  // R_tcp_sensor: the sensor's mounting rotation on the TCP (identity: axes aligned).
  TouchCycle(hal::ArmInterface& arm, hal::ForceTorqueInterface& force_torque, const TouchParams& params,
             std::int64_t stale_after_ns = 3'000'000, std::int64_t ft_stale_after_ns = 5'000'000,
             const Eigen::Matrix3d& R_tcp_sensor = Eigen::Matrix3d::Identity()) noexcept
      : arm_(arm), force_torque_(force_torque), routine_(params), monitor_(stale_after_ns),
        ft_monitor_(ft_stale_after_ns), R_tcp_sensor_(R_tcp_sensor) {}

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
  const hal::StreamMonitor& force_torque_monitor() const noexcept { return ft_monitor_; }
  const hal::ForceTorqueState& last_force_torque() const noexcept { return ft_; }
  std::uint64_t write_errors() const noexcept { return write_errors_; }

 private:
  hal::ArmInterface& arm_;
  hal::ForceTorqueInterface& force_torque_;
  TouchRoutine routine_;
  hal::StreamMonitor monitor_;
  hal::StreamMonitor ft_monitor_;
  Eigen::Matrix3d R_tcp_sensor_;
  hal::ForceTorqueState ft_;
  TouchInputs inputs_;
  TouchOutputs outputs_;
  std::uint64_t write_errors_ = 0;
};

}  // namespace platehand::fsm
