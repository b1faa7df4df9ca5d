#include "fsm/executor/controller_link.hpp"

#include <algorithm>

namespace platehand::fsm::executor {

void ControllerLink::advance_to(std::int64_t until_ns, std::uint32_t stop_events) {
  // At least one cycle, so a wait always makes progress.
  (void)loop_.advance_virtual(std::max(until_ns, now_ns() + loop_.period_ns()), stop_events);
}

MoveStatus ControllerLink::move_r1(const Eigen::Isometry3d& goal, double tolerance_m, double timeout_s) {
  command_.r1_sequence = ++sequence_;
  command_.r1_request = R1Request::kMove;
  command_.r1_goal = goal;
  command_.r1_tolerance_m = tolerance_m;
  send();
  const std::uint64_t seq = command_.r1_sequence;
  if (!wait_for([seq](const ControllerStatus& s) { return s.r1_sequence == seq && s.r1_finished; }, timeout_s,
                kEventR1Finished))
    return MoveStatus::kTimeout;
  return status_.r1_move;
}

MoveStatus ControllerLink::move_r2(const Eigen::Isometry3d& goal, double tolerance_m, double timeout_s) {
  command_.r2_sequence = ++sequence_;
  command_.r2_goal = goal;
  command_.r2_tolerance_m = tolerance_m;
  send();
  const std::uint64_t seq = command_.r2_sequence;
  if (!wait_for([seq](const ControllerStatus& s) { return s.r2_sequence == seq && s.r2_finished; }, timeout_s,
                kEventR2Finished))
    return MoveStatus::kTimeout;
  return status_.r2_move;
}

TouchResult ControllerLink::touch_r1(const TouchRequest& request, double timeout_s) {
  command_.r1_sequence = ++sequence_;
  command_.r1_request = R1Request::kTouch;
  command_.touch = request;
  send();
  const std::uint64_t seq = command_.r1_sequence;
  if (!wait_for([seq](const ControllerStatus& s) { return s.r1_sequence == seq && s.r1_finished; }, timeout_s,
                kEventR1Finished)) {
    // Stop the routine where it is; it holds.
    command_.r1_sequence = ++sequence_;
    command_.r1_request = R1Request::kAbortTouch;
    send();
    hold_for(0.01);
    TouchResult timed_out;
    timed_out.failure = TouchFailure::kTimeout;
    return timed_out;
  }
  return status_.touch;
}

void ControllerLink::command_gripper(const hal::GripperCommand& command) {
  command_.gripper_sequence = ++sequence_;
  command_.gripper = command;
  send();
}

void ControllerLink::hold_for(double seconds) {
  if (loop_.is_virtual()) {
    advance_to(now_ns() + to_ns(seconds), 0);
  } else {
    std::this_thread::sleep_for(std::chrono::nanoseconds(std::max<std::int64_t>(to_ns(seconds), loop_.period_ns())));
  }
  refresh();
}

}  // namespace platehand::fsm::executor
