#pragma once
// Glue: one arm following a Cartesian segment in position mode, as a loop participant.
// Used for transfer motions (R1 between viewpoints, R2 carrying the plate).
#include "geometry/trajectory.hpp"
#include "hal/arm.hpp"
#include "hal/stream_monitor.hpp"
#include "rt/loop.hpp"

namespace platehand::fsm {

// kGripperFault: the arm carried a plate and its gripper faulted; kUnexpectedContact: the
// force watched during the move passed its limit. Either way it stopped where it was.
// kContact: a move that was to end on contact (R2's insertion) met it, and holds there.
enum class MoveStatus : std::uint8_t {
  kIdle, kMoving, kArrived, kStaleStream, kTimeout, kBadGoal, kGripperFault, kUnexpectedContact, kContact,
};
const char* to_string(MoveStatus status) noexcept;

class ArmMoveCycle final : public rt::CycleParticipant {
 public:
  ArmMoveCycle(hal::ArmInterface& arm, const geometry::MotionLimits& limits, std::int64_t stale_after_ns = 3'000'000)
      : arm_(arm), limits_(limits), monitor_(stale_after_ns) {}

  // Non-RT caller, between cycles: move from wherever the arm is to `goal`, at most at
  // `max_speed_mps` if that is given (> 0) and below the limits'.
  void request_move(const Eigen::Isometry3d& goal, double arrive_tolerance_m = 0.0005, double max_speed_mps = 0.0) noexcept {
    goal_ = goal;
    tolerance_m_ = arrive_tolerance_m;
    max_speed_mps_ = max_speed_mps;
    pending_ = true;
  }
  hal::ReturnType read(const rt::CycleTime& time) noexcept override;    // RT
  hal::ReturnType update(const rt::CycleTime& time) noexcept override;  // RT
  hal::ReturnType write(const rt::CycleTime& time) noexcept override;   // RT

  MoveStatus status() const noexcept { return status_; }
  // RT: a move under way ends with `why` and the arm holds where it measures itself, or
  // `back_off_m` back along its path (to relieve a contact it ran into).
  void stop_here(MoveStatus why, double back_off_m = 0.0) noexcept;
  static constexpr double kContactBackOffM = 0.002;
  // Arrival also needs the orientation within this of the goal's.
  static constexpr double kArriveAngleToleranceRad = 0.5 * 3.14159265358979323846 / 180.0;
  // Commands the driver refused (its checks keep the last safe one latched): counted.
  std::uint64_t write_errors() const noexcept { return write_errors_; }
  const hal::StreamMonitor& monitor() const noexcept { return monitor_; }
  const hal::ArmState& last_state() const noexcept { return state_; }
  void set_limits(const geometry::MotionLimits& limits) noexcept { limits_ = limits; }

 private:
  hal::ArmInterface& arm_;
  geometry::MotionLimits limits_;
  hal::StreamMonitor monitor_;
  geometry::CartesianSegment segment_;
  hal::ArmState state_;
  hal::SampleFreshness freshness_ = hal::SampleFreshness::kNeverReceived;
  hal::ArmCommand command_;
  Eigen::Isometry3d goal_ = Eigen::Isometry3d::Identity();
  double tolerance_m_ = 0.0005;
  double max_speed_mps_ = 0.0;
  geometry::MotionLimits segment_limits_;  // the limits of the move under way
  bool pending_ = false;
  bool have_hold_ = false;
  std::uint64_t write_errors_ = 0;
  std::int64_t start_ns_ = 0;
  MoveStatus status_ = MoveStatus::kIdle;
};

}  // namespace platehand::fsm
