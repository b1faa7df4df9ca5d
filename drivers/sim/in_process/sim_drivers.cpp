#include "drivers/sim/in_process/sim_drivers.hpp"

#include <chrono>
#include <cmath>
#include <thread>

namespace platehand::drivers::sim {

namespace {
// RT: the newest sample the world's thread handed over (the last one again when none is
// new: its stamp ages and the stream monitor sees it); kError before the first.
template <typename T>
hal::ReturnType latest_from_world(rt::CommandBuffer<T>& samples, T& latest, bool& have, T& out) noexcept {
  if (samples.read_from_rt(latest)) have = true;
  if (!have) return hal::ReturnType::kError;
  out = latest;
  return hal::ReturnType::kOk;
}
}  // namespace

void SimArmDriver::step_on(SimDeviceThread& world) {
  threaded_ = true;
  world.add([this](std::int64_t now) {
    hal::ArmCommand c;
    if (commands_.read_from_non_rt(c)) cell_.latch_arm_command(id_, c);
    cell_.advance_arm(id_, now);
    hal::ArmState s;
    cell_.sample_arm(id_, s);
    samples_.write_from_non_rt(s);
  });
}

hal::CallbackReturn SimArmDriver::on_activate() {
  have_last_ = false;
  if (!threaded_) cell_.advance_arm(id_, clock_.now_ns());
  return hal::CallbackReturn::kSuccess;
}

hal::ReturnType SimArmDriver::read(const hal::CycleInfo& cycle, hal::ArmState& state) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  while (read_blocked_.load(std::memory_order_relaxed)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (threaded_) return latest_from_world(samples_, latest_, have_sample_, state);
  cell_.advance_arm(id_, cycle.now_ns);
  cell_.sample_arm(id_, state);
  return hal::ReturnType::kOk;
}

hal::ReturnType SimArmDriver::write(const hal::CycleInfo& cycle, const hal::ArmCommand& command) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  const std::int64_t now = cycle.now_ns;
  const double dt = have_last_ ? static_cast<double>(now - last_write_ns_) * 1e-9 : 0.0;
  const hal::CommandCheck check = hal::check_arm_command(command, have_last_ ? &last_accepted_ : nullptr, dt, limits_);
  if (check != hal::CommandCheck::kOk) {
    ++rejected_commands_;
    last_rejection_ = check;
    // Keep the previous (safe) command latched: hold, never pass garbage on.
    return hal::ReturnType::kError;
  }
  if (threaded_) commands_.write_from_rt(command);
  else cell_.latch_arm_command(id_, command);
  last_accepted_ = command;
  have_last_ = true;
  last_write_ns_ = now;
  return hal::ReturnType::kOk;
}

void SimForceTorqueDriver::step_on(SimDeviceThread& world) {
  threaded_ = true;
  world.add([this](std::int64_t) {
    hal::ForceTorqueState s;
    cell_.sample_force_torque(id_, s);
    samples_.write_from_non_rt(s);
  });
}

hal::ReturnType SimForceTorqueDriver::read(const hal::CycleInfo&, hal::ForceTorqueState& state) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  if (threaded_) return latest_from_world(samples_, latest_, have_sample_, state);
  // The arm driver's read() has advanced the world to this cycle's time.
  cell_.sample_force_torque(id_, state);
  return hal::ReturnType::kOk;
}

void SimGripperDriver::step_on(SimDeviceThread& world) {
  threaded_ = true;
  world.add([this](std::int64_t now) {
    hal::GripperCommand c;
    if (commands_.read_from_non_rt(c)) cell_.latch_gripper_command(c);
    cell_.advance_gripper(now);
    hal::GripperState s;
    cell_.sample_gripper(s);
    samples_.write_from_non_rt(s);
  });
}

hal::ReturnType SimGripperDriver::read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  if (threaded_) return latest_from_world(samples_, latest_, have_sample_, state);
  cell_.advance_gripper(cycle.now_ns);
  cell_.sample_gripper(state);
  return hal::ReturnType::kOk;
}

hal::ReturnType SimGripperDriver::write(const hal::CycleInfo&, const hal::GripperCommand& command) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  if (command.keep_current) return hal::ReturnType::kOk;
  if (!std::isfinite(command.width_m) || !std::isfinite(command.force_n) || !std::isfinite(command.speed_mps) ||
      command.width_m < 0.0 || command.force_n < 0.0 || command.speed_mps <= 0.0) {
    ++rejected_commands_;
    return hal::ReturnType::kError;
  }
  if (threaded_) commands_.write_from_rt(command);
  else cell_.latch_gripper_command(command);
  return hal::ReturnType::kOk;
}

void SimToolGripperDriver::step_on(SimDeviceThread& world) {
  threaded_ = true;
  world.add([this](std::int64_t now) {
    hal::GripperCommand c;
    if (commands_.read_from_non_rt(c)) cell_.latch_tool_gripper_command(c);
    cell_.advance_tool_gripper(now);
    hal::GripperState s;
    cell_.sample_tool_gripper(s);
    samples_.write_from_non_rt(s);
  });
}

hal::ReturnType SimToolGripperDriver::read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  if (threaded_) return latest_from_world(samples_, latest_, have_sample_, state);
  cell_.advance_tool_gripper(cycle.now_ns);
  cell_.sample_tool_gripper(state);
  return hal::ReturnType::kOk;
}

hal::ReturnType SimToolGripperDriver::write(const hal::CycleInfo&, const hal::GripperCommand& command) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  if (command.keep_current) return hal::ReturnType::kOk;
  if (!std::isfinite(command.width_m) || !std::isfinite(command.force_n) || !std::isfinite(command.speed_mps) ||
      command.width_m < 0.0 || command.force_n < 0.0 || command.speed_mps <= 0.0) {
    ++rejected_commands_;
    return hal::ReturnType::kError;
  }
  if (threaded_) commands_.write_from_rt(command);
  else cell_.latch_tool_gripper_command(command);
  return hal::ReturnType::kOk;
}

}  // namespace platehand::drivers::sim
