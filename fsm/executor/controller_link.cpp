#include "fsm/executor/controller_link.hpp"

#include <algorithm>
#include <cstdio>

namespace platehand::fsm::executor {

void ControllerLink::advance_to(std::int64_t until_ns, std::uint32_t stop_events) {
  // At least one cycle, so a wait always makes progress.
  (void)loop_.advance_virtual(std::max(until_ns, now_ns() + loop_.period_ns()), stop_events);
}

namespace {
Eigen::Isometry3d to_pose(const ToolPoseWords& w) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(w.quaternion_wxyz[0], w.quaternion_wxyz[1], w.quaternion_wxyz[2], w.quaternion_wxyz[3])
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(w.position_m[0], w.position_m[1], w.position_m[2]);
  return T;
}
std::string ms(std::int64_t ns) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f ms", static_cast<double>(ns) * 1e-6);
  return text;
}
}  // namespace

std::optional<Eigen::Isometry3d> ControllerLink::r1_tcp_at(std::int64_t stamp_ns, std::string& why) const {
  rt::StampedSample<ToolPoseWords> before, after;
  switch (cycle_.r1_pose_history().find_from_non_rt(stamp_ns, before, after)) {
    case R1PoseHistory::Lookup::kEmpty:
      why = "R1 has sent no pose yet";
      return std::nullopt;
    case R1PoseHistory::Lookup::kTooOld:
      why = "the stamp is older than R1's pose history (" + ms(now_ns() - stamp_ns) + " before now)";
      return std::nullopt;
    case R1PoseHistory::Lookup::kTooNew:
      if (stamp_ns - after.stamp_ns <= kPoseHoldNs) return to_pose(after.value);
      why = "the stamp is " + ms(stamp_ns - after.stamp_ns) + " after R1's newest pose";
      return std::nullopt;
    case R1PoseHistory::Lookup::kFound:
      break;
  }
  const Eigen::Isometry3d A = to_pose(before.value), B = to_pose(after.value);
  if (after.stamp_ns == before.stamp_ns) return A;
  const double s = static_cast<double>(stamp_ns - before.stamp_ns) / static_cast<double>(after.stamp_ns - before.stamp_ns);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(A.linear()).slerp(s, Eigen::Quaterniond(B.linear())).toRotationMatrix();
  T.translation() = (1.0 - s) * A.translation() + s * B.translation();
  return T;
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
  return r2_request(goal, tolerance_m, 0.0, 0.0, timeout_s);
}

MoveStatus ControllerLink::insert_r2(const Eigen::Isometry3d& goal, double stop_force_n, double speed_mps, double timeout_s) {
  return r2_request(goal, 0.0005, stop_force_n, speed_mps, timeout_s);
}

MoveStatus ControllerLink::r2_request(const Eigen::Isometry3d& goal, double tolerance_m, double stop_force_n, double speed_mps,
                                      double timeout_s) {
  command_.r2_sequence = ++sequence_;
  command_.r2_goal = goal;
  command_.r2_tolerance_m = tolerance_m;
  command_.r2_stop_on_contact_n = stop_force_n;
  command_.r2_max_speed_mps = speed_mps;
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
