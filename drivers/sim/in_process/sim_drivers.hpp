#pragma once
// HAL glue over SimCell. read() advances the simulated world to the clock's now and
// samples it; write() validates and latches the command for the coming period.
//
// Or, after step_on(world) (non-RT, before activation): the world's thread steps and
// samples the cell, and read() and write() only pass a sample and a command through
// wait-free hand-offs, as a real device's driver would (a composition with a simulated
// peer on the real clock, where one thread must own the cell).
#include <atomic>
#include <cstdint>

#include "drivers/sim/world/device_thread.hpp"
#include "drivers/sim/world/sim_cell.hpp"
#include "hal/arm.hpp"
#include "hal/command_check.hpp"
#include "hal/force_torque.hpp"
#include "hal/gripper.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::sim {

class SimArmDriver final : public hal::ArmInterface {
 public:
  SimArmDriver(SimCell& cell, ArmId id, const rt::Clock& clock, hal::CommandLimits limits = {}) noexcept
      : cell_(cell), id_(id), clock_(clock), limits_(limits) {}

  hal::ReturnType read(const hal::CycleInfo& cycle, hal::ArmState& state) noexcept override;         // RT
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::ArmCommand& command) noexcept override;  // RT

  // Faults are counted, not thrown.
  std::uint64_t rejected_commands() const noexcept { return rejected_commands_; }
  // A simulated fault for tests of the watchdog: read() blocks, as a driver stuck in a
  // system call would, until released. Non-RT.
  void set_read_blocked(bool blocked) noexcept { read_blocked_.store(blocked); }
  hal::CommandCheck last_rejection() const noexcept { return last_rejection_; }
  void step_on(SimDeviceThread& world);  // non-RT, before activation

 private:
  hal::CallbackReturn on_activate() override;
  SimCell& cell_;
  ArmId id_;
  bool threaded_ = false;
  rt::CommandBuffer<hal::ArmState> samples_;    // the world's thread -> RT
  rt::StateBuffer<hal::ArmCommand> commands_;   // RT -> the world's thread
  hal::ArmState latest_;
  bool have_sample_ = false;
  const rt::Clock& clock_;
  hal::CommandLimits limits_;
  hal::ArmCommand last_accepted_;
  bool have_last_ = false;
  std::int64_t last_write_ns_ = 0;
  std::uint64_t rejected_commands_ = 0;
  hal::CommandCheck last_rejection_ = hal::CommandCheck::kOk;
  std::atomic<bool> read_blocked_{false};
};

// The wrist force/torque sensor read straight from the world (no bus): type `sim`.
class SimForceTorqueDriver final : public hal::ForceTorqueInterface {
 public:
  SimForceTorqueDriver(SimCell& cell, ArmId id) noexcept : cell_(cell), id_(id) {}
  [[nodiscard]] hal::ReturnType read(const hal::CycleInfo& cycle, hal::ForceTorqueState& state) noexcept override;  // RT
  // The world's wrench has no offset to remove.
  [[nodiscard]] hal::ReturnType request_bias() noexcept override { return hal::ReturnType::kOk; }
  void step_on(SimDeviceThread& world);  // after the arm's: it samples where the arm was stepped to

 private:
  SimCell& cell_;
  ArmId id_;
  bool threaded_ = false;
  rt::CommandBuffer<hal::ForceTorqueState> samples_;
  hal::ForceTorqueState latest_;
  bool have_sample_ = false;
};

// R1's gripper holding the probe tool: type `sim` for drivers.r1_gripper.
class SimToolGripperDriver final : public hal::GripperInterface {
 public:
  explicit SimToolGripperDriver(SimCell& cell) noexcept : cell_(cell) {}
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept override;
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::GripperCommand& command) noexcept override;
  std::uint64_t rejected_commands() const noexcept { return rejected_commands_; }
  void step_on(SimDeviceThread& world);

 private:
  SimCell& cell_;
  std::uint64_t rejected_commands_ = 0;
  bool threaded_ = false;
  rt::CommandBuffer<hal::GripperState> samples_;
  rt::StateBuffer<hal::GripperCommand> commands_;
  hal::GripperState latest_;
  bool have_sample_ = false;
};

class SimGripperDriver final : public hal::GripperInterface {
 public:
  explicit SimGripperDriver(SimCell& cell) noexcept : cell_(cell) {}  // timed by each cycle's CycleInfo
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept override;
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::GripperCommand& command) noexcept override;
  std::uint64_t rejected_commands() const noexcept { return rejected_commands_; }
  void step_on(SimDeviceThread& world);

 private:
  SimCell& cell_;
  std::uint64_t rejected_commands_ = 0;
  bool threaded_ = false;
  rt::CommandBuffer<hal::GripperState> samples_;
  rt::StateBuffer<hal::GripperCommand> commands_;
  hal::GripperState latest_;
  bool have_sample_ = false;
};

}  // namespace platehand::drivers::sim
