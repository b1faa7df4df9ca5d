#include "fsm/controller_cycle.hpp"

namespace platehand::fsm {

using hal::worst;

ControllerCycle::ControllerCycle(hal::ArmInterface& r1, hal::ForceTorqueInterface& r1_ft, hal::GripperInterface& r1_gripper,
                                 hal::ArmInterface& r2, hal::GripperInterface& r2_gripper, const TouchParams& touch_params,
                                 const geometry::MotionLimits& r1_limits, const geometry::MotionLimits& r2_limits,
                                 std::int64_t stale_after_ns, std::int64_t ft_stale_after_ns) noexcept
    : r1_mover_(r1, r1_limits, stale_after_ns),
      r1_touch_(r1, r1_ft, touch_params, stale_after_ns, ft_stale_after_ns),
      r2_mover_(r2, r2_limits, stale_after_ns),
      r1_gripper_(r1_gripper),
      gripper_(r2_gripper),
      r1_ft_(r1_ft),
      transfer_contact_force_n_(touch_params.transfer_contact_force_n),
      ft_stale_after_ns_(ft_stale_after_ns) {
  command_.r1_gripper.width_m = kR1ToolGripWidthM;
  command_.r1_gripper.force_n = kR1ToolGripForceN;
  // R2's gripper is left as it is until the executor, knowing the custody, commands it.
  command_.gripper.keep_current = true;
}

hal::ReturnType ControllerCycle::read(const rt::CycleTime& time) noexcept {
  events_ = 0;
  ControllerCommand incoming;
  if (commands_.read_from_rt(incoming)) {
    if (incoming.r1_sequence != command_.r1_sequence) {
      status_.r1_sequence = incoming.r1_sequence;
      status_.r1_finished = false;
      status_.r1_stop_force_n = 0.0;
      switch (incoming.r1_request) {
        case R1Request::kMove:
          r1_touching_ = false;
          r1_mover_.request_move(incoming.r1_goal, incoming.r1_tolerance_m);
          // A move that starts in contact (after a touch that pressed) may leave it: only a
          // force rising over the one it started with is a contact it ran into.
          r1_move_start_force_n_ = idle_ft_.wrench_sensor.head<3>().norm();
          break;
        case R1Request::kTouch:
          r1_touching_ = true;
          r1_touch_.request_touch(incoming.touch);
          break;
        case R1Request::kAbortTouch:
          if (r1_touching_) r1_touch_.request_abort();
          else status_.r1_finished = true;
          break;
      }
    }
    if (incoming.r2_sequence != command_.r2_sequence) {
      status_.r2_sequence = incoming.r2_sequence;
      status_.r2_finished = false;
      status_.r2_stop_force_n = 0.0;
      r2_mover_.request_move(incoming.r2_goal, incoming.r2_tolerance_m, incoming.r2_max_speed_mps);
      // As R1's: a move that starts in contact (a plate just gripped in its nest) may leave it.
      const hal::ArmState& s2 = r2_mover_.last_state();
      r2_move_start_force_n_ = s2.has_measured_wrench ? s2.measured_wrench.head<3>().norm() : 0.0;
    }
    command_ = incoming;
  }
  hal::ReturnType r = r1_touching_ ? r1_touch_.read(time) : r1_mover_.read(time);
  r = worst(r, r2_mover_.read(time));
  if (r1_touching_) {
    idle_ft_ = r1_touch_.last_force_torque();  // the newest, for the next move's start force
    status_.r1_ft_stamp_ns = idle_ft_.header.stamp_ns;
  } else if (r1_ft_.read(time.info(), idle_ft_) == hal::ReturnType::kOk) {
    status_.r1_ft_stamp_ns = idle_ft_.header.stamp_ns;  // a bad read leaves the stamp to age
  }
  // A gripper fault shows in its state (fault and cause) and the executor checks it.
  if (gripper_.read(time.info(), status_.gripper) != hal::ReturnType::kOk) {
    r = worst(r, hal::ReturnType::kError);
    ++status_.gripper_read_errors;
  }
  if (r1_gripper_.read(time.info(), status_.r1_gripper) != hal::ReturnType::kOk) {
    r = worst(r, hal::ReturnType::kError);
    ++status_.r1_gripper_read_errors;
  }
  cycle_status_ = r;
  return hal::ReturnType::kOk;  // one device's bad read must not stop the others streaming
}

hal::ReturnType ControllerCycle::update(const rt::CycleTime& time) noexcept {
  const hal::ReturnType r1 = r1_touching_ ? r1_touch_.update(time) : r1_mover_.update(time);
  // Every transfer move watches force: R1 through its F/T sensor (read each cycle), R2
  // through its robot's own measurement where it reports one.
  if (!r1_touching_ && r1_mover_.status() == MoveStatus::kMoving) {
    const double f = idle_ft_.wrench_sensor.head<3>().norm();
    if (status_.r1_ft_stamp_ns <= 0 || time.now_ns - status_.r1_ft_stamp_ns > ft_stale_after_ns_) {
      r1_mover_.stop_here(MoveStatus::kStaleStream);  // no force watch, no move
    } else if (f > transfer_contact_force_n_ + r1_move_start_force_n_) {
      r1_mover_.stop_here(MoveStatus::kUnexpectedContact, ArmMoveCycle::kContactBackOffM);
      status_.r1_stop_force_n = f;
    }
  }
  if (const hal::ArmState& s2 = r2_mover_.last_state(); s2.has_measured_wrench && r2_mover_.status() == MoveStatus::kMoving) {
    const double f = s2.measured_wrench.head<3>().norm();
    if (command_.r2_stop_on_contact_n > 0.0 && f > command_.r2_stop_on_contact_n) {
      r2_mover_.stop_here(MoveStatus::kContact);  // on the seat (or whatever it met): hold there
      status_.r2_stop_force_n = f;
    } else if (f > transfer_contact_force_n_ + r2_move_start_force_n_) {
      r2_mover_.stop_here(MoveStatus::kUnexpectedContact, ArmMoveCycle::kContactBackOffM);
      status_.r2_stop_force_n = f;
    }
  }
  const hal::ReturnType r2 = r2_mover_.update(time);
  // R2 carrying a plate watches its gripper every cycle: a fault stops the arm at once.
  if (!status_.gripper.fault) status_.r2_holds_plate = status_.gripper.grip_detected;
  if (status_.r2_holds_plate && status_.gripper.fault) r2_mover_.stop_here(MoveStatus::kGripperFault);
  cycle_status_ = worst(cycle_status_, worst(r1, r2));
  return hal::ReturnType::kOk;
}

hal::ReturnType ControllerCycle::write(const rt::CycleTime& time) noexcept {
  const hal::ReturnType r1 = r1_touching_ ? r1_touch_.write(time) : r1_mover_.write(time);
  const hal::ReturnType r2 = r2_mover_.write(time);
  const hal::ReturnType g = worst(gripper_.write(time.info(), command_.gripper),
                                  r1_gripper_.write(time.info(), command_.r1_gripper));
  cycle_status_ = worst(cycle_status_, worst(r1, worst(r2, g)));
  if (g != hal::ReturnType::kOk) ++gripper_rejections_;

  // Progress of the current requests.
  if (!status_.r1_finished && status_.r1_sequence != 0) {
    if (r1_touching_) {
      if (r1_touch_.last_outputs().finished) {
        status_.touch = r1_touch_.routine().result();
        status_.r1_finished = true;
        if (status_.touch.has_contact) ++status_.contacts_detected;
      }
    } else if (r1_mover_.status() != MoveStatus::kMoving && r1_mover_.status() != MoveStatus::kIdle) {
      status_.r1_finished = true;
    }
    if (status_.r1_finished) events_ |= kEventR1Finished;
  }
  if (!status_.r2_finished && status_.r2_sequence != 0 && r2_mover_.status() != MoveStatus::kMoving &&
      r2_mover_.status() != MoveStatus::kIdle) {
    status_.r2_finished = true;
    events_ |= kEventR2Finished;
  }
  status_.r1_move = r1_mover_.status();
  status_.r2_move = r2_mover_.status();
  status_.r1_state = r1_touching_ ? r1_touch_.last_state() : r1_mover_.last_state();
  status_.r2_state = r2_mover_.last_state();
  if (const hal::ArmState& r1 = status_.r1_state; r1.header.sequence != r1_history_sequence_) {
    r1_history_sequence_ = r1.header.sequence;
    const Eigen::Quaterniond q(r1.T_base_tcp.linear());
    const Eigen::Vector3d p = r1.T_base_tcp.translation();
    r1_pose_history_.push_from_rt(r1.header.stamp_ns, ToolPoseWords{{p.x(), p.y(), p.z()}, {q.w(), q.x(), q.y(), q.z()}});
  }
  status_.gripper_sequence = command_.gripper_sequence;
  status_.cycle = time.cycle;
  status_.now_ns = time.now_ns;
  status_.rejected_commands =
      r1_mover_.write_errors() + r2_mover_.write_errors() + r1_touch_.write_errors() + gripper_rejections_;
  status_.r1_stale_cycles = r1_mover_.monitor().stale_count() + r1_touch_.monitor().stale_count();
  status_.r2_stale_cycles = r2_mover_.monitor().stale_count();
  status_.r1_ft_stale_cycles = r1_touch_.force_torque_monitor().stale_count();
  if (cycle_status_ != hal::ReturnType::kOk) {
    ++status_.failed_cycles;
    events_ |= kEventCycleFailed;
  }
  status_out_.write_from_rt(status_);
  monitor_out_.write_from_rt(status_);
  return cycle_status_;
}

}  // namespace platehand::fsm
