#pragma once
// The controller's one RT participant: both arms, R1's touch routine, R1's tool gripper
// (it holds the probe) and R2's plate gripper,
// streamed every cycle from activation to shutdown. The non-RT side (the station
// executor) sends requests through a CommandBuffer and reads progress from a
// StateBuffer; both are wait-free. Between requests every arm holds its last target:
// position hold after a move, the touch routine's own hold after a touch.
#include <cstdint>

#include "fsm/arm_move_cycle.hpp"
#include "fsm/touch_cycle.hpp"
#include "hal/gripper.hpp"
#include "rt/handoff.hpp"
#include "rt/loop_thread.hpp"
#include "rt/stamped_history.hpp"

namespace platehand::fsm {

enum class R1Request : std::uint8_t { kMove, kTouch, kAbortTouch };

// What the non-RT side asks for. Each part carries its own sequence number; the RT side
// starts a request when its number changes.
struct ControllerCommand {
  std::uint64_t r1_sequence = 0;
  R1Request r1_request = R1Request::kMove;
  Eigen::Isometry3d r1_goal = Eigen::Isometry3d::Identity();  // R1 base frame
  double r1_tolerance_m = 0.0005;
  TouchRequest touch;
  std::uint64_t r2_sequence = 0;
  Eigen::Isometry3d r2_goal = Eigen::Isometry3d::Identity();  // R2 base frame
  double r2_tolerance_m = 0.0005;
  // > 0: the R2 move is an insertion that ends on a measured force above this (kContact).
  double r2_stop_on_contact_n = 0.0;
  double r2_max_speed_mps = 0.0;  // > 0: slower than R2's limits
  std::uint64_t gripper_sequence = 0;
  hal::GripperCommand gripper;
  hal::GripperCommand r1_gripper;  // holds the probe tool: closed on it from start to end
};

// What the RT side reports, every cycle.
struct ControllerStatus {
  std::uint64_t cycle = 0;
  std::int64_t now_ns = 0;
  std::uint64_t r1_sequence = 0;          // the R1 request this status is about
  bool r1_finished = false;               // that request ended (arrived, failed or touched)
  MoveStatus r1_move = MoveStatus::kIdle;
  TouchResult touch;                      // the last finished touch
  hal::ArmState r1_state;
  std::uint64_t r2_sequence = 0;
  bool r2_finished = false;
  MoveStatus r2_move = MoveStatus::kIdle;
  hal::ArmState r2_state;
  std::uint64_t gripper_sequence = 0;     // the gripper command being written
  hal::GripperState gripper;
  hal::GripperState r1_gripper;           // R1's tool gripper: grip_detected while it holds the probe
  std::uint64_t failed_cycles = 0;
  std::uint64_t rejected_commands = 0;    // arm and gripper writes the drivers refused
  // Counters for monitoring (the service's /metrics).
  std::uint64_t contacts_detected = 0;    // touches that ended with a contact
  std::uint64_t r1_stale_cycles = 0, r2_stale_cycles = 0, r1_ft_stale_cycles = 0;
  std::uint64_t gripper_read_errors = 0, r1_gripper_read_errors = 0;
  // R1's F/T sensor is read every cycle, touching or not (its health is watched idle too).
  std::int64_t r1_ft_stamp_ns = 0;         // the newest F/T sample's stamp (0: none yet)
  bool r2_holds_plate = false;             // R2's gripper reported a grip when last healthy
  // The force that stopped an arm's last move on an unexpected contact (N; 0 if none).
  double r1_stop_force_n = 0.0, r2_stop_force_n = 0.0;
};

// R1's measured tool pose (R1 base frame) as plain words, for the pose history.
struct ToolPoseWords {
  double position_m[3];
  double quaternion_wxyz[4];
};
// Enough for a camera's latency: 1 s of samples at 1 kHz, 4 s at EGM's 250 Hz.
inline constexpr std::size_t kR1PoseHistoryCapacity = 1024;
using R1PoseHistory = rt::StampedHistory<ToolPoseWords, kR1PoseHistoryCapacity>;

enum ControllerEvent : std::uint32_t {
  kEventR1Finished = 1u << 0,
  kEventR2Finished = 1u << 1,
  kEventCycleFailed = 1u << 2,
};

class ControllerCycle final : public rt::LockstepParticipant {
 public:
  // R1 keeps the probe tool (a 50 mm block) gripped from activation on.
  static constexpr double kR1ToolGripWidthM = 0.040;
  static constexpr double kR1ToolGripForceN = 20.0;

  // Non-RT construction. `r2_limits`: R2 carries plates, so its moves are gentler.
  ControllerCycle(hal::ArmInterface& r1, hal::ForceTorqueInterface& r1_ft, hal::GripperInterface& r1_gripper,
                  hal::ArmInterface& r2, hal::GripperInterface& r2_gripper, const TouchParams& touch_params,
                  const geometry::MotionLimits& r1_limits, const geometry::MotionLimits& r2_limits,
                  std::int64_t stale_after_ns, std::int64_t ft_stale_after_ns) noexcept;

  hal::ReturnType read(const rt::CycleTime& time) noexcept override;    // RT
  hal::ReturnType update(const rt::CycleTime& time) noexcept override;  // RT
  hal::ReturnType write(const rt::CycleTime& time) noexcept override;   // RT
  std::uint32_t last_cycle_events() const noexcept override { return events_; }  // RT

  rt::CommandBuffer<ControllerCommand>& commands() noexcept { return commands_; }
  rt::StateBuffer<ControllerStatus>& status() noexcept { return status_out_; }
  // The same status for a second non-RT reader (monitoring), so it never shares a reader
  // side with the executor's link.
  rt::StateBuffer<ControllerStatus>& monitor() noexcept { return monitor_out_; }
  // Every new R1 arm sample, by its acquisition stamp: the non-RT side looks up where
  // R1 was when a camera frame was exposed.
  const R1PoseHistory& r1_pose_history() const noexcept { return r1_pose_history_; }

 private:
  ArmMoveCycle r1_mover_;
  TouchCycle r1_touch_;
  ArmMoveCycle r2_mover_;
  hal::GripperInterface& r1_gripper_;
  hal::GripperInterface& gripper_;
  hal::ForceTorqueInterface& r1_ft_;  // read here while R1 is not touching (TouchCycle reads it then)
  hal::ForceTorqueState idle_ft_;
  double transfer_contact_force_n_;
  double r1_move_start_force_n_ = 0.0;  // |F| when the R1 move was requested
  double r2_move_start_force_n_ = 0.0;  // R2's measured |F| when its move was requested
  std::int64_t ft_stale_after_ns_;
  rt::CommandBuffer<ControllerCommand> commands_;
  rt::StateBuffer<ControllerStatus> status_out_;
  rt::StateBuffer<ControllerStatus> monitor_out_;
  R1PoseHistory r1_pose_history_;
  std::uint64_t r1_history_sequence_ = 0;  // RT-owned: the last R1 sample pushed
  ControllerCommand command_;   // RT-owned copy of the newest command
  ControllerStatus status_;     // RT-owned
  bool r1_touching_ = false;
  std::uint64_t gripper_rejections_ = 0;
  std::uint32_t events_ = 0;
  hal::ReturnType cycle_status_ = hal::ReturnType::kOk;
};

}  // namespace platehand::fsm
