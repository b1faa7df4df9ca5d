#include "fsm/arm_move_cycle.hpp"

#include <algorithm>

namespace platehand::fsm {

const char* to_string(MoveStatus s) noexcept {
  switch (s) {
    case MoveStatus::kIdle: return "idle";
    case MoveStatus::kMoving: return "moving";
    case MoveStatus::kArrived: return "arrived";
    case MoveStatus::kStaleStream: return "stale_stream";
    case MoveStatus::kTimeout: return "timeout";
    case MoveStatus::kBadGoal: return "bad_goal";
    case MoveStatus::kGripperFault: return "gripper_fault";
    case MoveStatus::kUnexpectedContact: return "unexpected_contact";
    case MoveStatus::kContact: return "contact";
  }
  return "?";
}

hal::ReturnType ArmMoveCycle::read(const rt::CycleTime& time) noexcept {
  const hal::ReturnType r = arm_.read(time.info(), state_);
  freshness_ = r == hal::ReturnType::kOk ? monitor_.check(state_.header, time.now_ns) : hal::SampleFreshness::kStale;
  return hal::ReturnType::kOk;
}

hal::ReturnType ArmMoveCycle::update(const rt::CycleTime& time) noexcept {
  if (pending_) {
    pending_ = false;
    segment_limits_ = limits_;
    if (max_speed_mps_ > 0.0) segment_limits_.max_speed_mps = std::min(segment_limits_.max_speed_mps, max_speed_mps_);
    status_ = segment_.plan(state_.T_base_tcp, goal_, segment_limits_) ? MoveStatus::kMoving : MoveStatus::kBadGoal;
    start_ns_ = time.now_ns;
  }
  if (status_ == MoveStatus::kMoving) {
    if (freshness_ == hal::SampleFreshness::kStale || freshness_ == hal::SampleFreshness::kNeverReceived) {
      status_ = MoveStatus::kStaleStream;
    } else {
      const double t = static_cast<double>(time.now_ns - start_ns_) * 1e-9;
      const geometry::CartesianSample s = segment_.evaluate(t);
      command_.mode = hal::ArmMode::kPosition;
      command_.position.T_base_tcp = s.T_base_tcp;
      command_.position.max_linear_speed_mps = segment_limits_.max_speed_mps * 1.5;
      command_.position.max_angular_speed_radps = segment_limits_.max_angular_speed_radps * 1.5;
      have_hold_ = true;
      if (s.finished && (state_.T_base_tcp.translation() - goal_.translation()).norm() <= tolerance_m_ &&
          Eigen::AngleAxisd(state_.T_base_tcp.linear().transpose() * goal_.linear()).angle() <= kArriveAngleToleranceRad)
        status_ = MoveStatus::kArrived;
      else if (t > segment_.duration() + 3.0)
        status_ = MoveStatus::kTimeout;
    }
  }
  if (!have_hold_) {
    command_.mode = hal::ArmMode::kPosition;
    command_.position.T_base_tcp = state_.T_base_tcp;
    have_hold_ = true;
  }
  return hal::ReturnType::kOk;
}

void ArmMoveCycle::stop_here(MoveStatus why, double back_off_m) noexcept {
  if (status_ != MoveStatus::kMoving) return;
  status_ = why;
  command_.mode = hal::ArmMode::kPosition;
  command_.position.T_base_tcp = state_.T_base_tcp;
  const Eigen::Vector3d ahead = goal_.translation() - state_.T_base_tcp.translation();
  if (back_off_m > 0.0 && ahead.norm() > 1e-6) command_.position.T_base_tcp.translation() -= ahead.normalized() * back_off_m;
  have_hold_ = true;
}

hal::ReturnType ArmMoveCycle::write(const rt::CycleTime& time) noexcept {
  if (arm_.write(time.info(), command_) != hal::ReturnType::kOk) ++write_errors_;
  return hal::ReturnType::kOk;
}

}  // namespace platehand::fsm
