#include "fsm/executor/station_executor.hpp"

#include <csignal>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "fsm/executor/station_visit.hpp"

namespace platehand::fsm::executor {

using namespace detail;  // the parts' shared helpers (station_visit.hpp)
using geometry::Pose;

// A stream that went stale for a moment (a late packet burst on a network arm) stops the
// move where it is; the arm holds. Once the stream is back the move is planned again from
// where the arm stands. A stream that stays dead fails the move after the retries.
constexpr int kStaleMoveRetries = 2;
constexpr double kStaleRetryHoldS = 0.1;

bool StationExecutor::move_with_retries(const char* arm, const Pose& goal, const std::function<MoveStatus()>& move) {
  for (int attempt = 0;; ++attempt) {
    const MoveStatus s = move();
    if (s == MoveStatus::kArrived) return true;
    const bool retry = s == MoveStatus::kStaleStream && attempt < kStaleMoveRetries;
    log(std::string(arm) + " move ended " + to_string(s) + (retry ? ", trying it again" : ""));
    if (!retry) {
      last_move_failure_ = std::string(arm) + " move ended " + to_string(s);
      const ControllerStatus& st = link_.status();
      if (s == MoveStatus::kGripperFault)
        last_move_failure_ = std::string(arm) + " stopped where it was: its gripper faulted (" +
                             hal::to_string(st.gripper.fault_cause) + ") while it carried the plate";
      if (s == MoveStatus::kUnexpectedContact) {
        const bool r1 = std::string(arm) == "R1";
        const double left_m = ((r1 ? st.r1_state : st.r2_state).T_base_tcp.translation() - goal.translation()).norm();
        last_move_failure_ = std::string(arm) + " stopped on an unexpected contact, " + fmt(r1 ? st.r1_stop_force_n : st.r2_stop_force_n) +
                             " N, " + fmt(left_m * 1e3, 0) + " mm before its goal";
      }
      return false;
    }
    link_.hold_for(kStaleRetryHoldS);
  }
}

bool StationExecutor::move_r1(const Pose& goal, double tolerance_m) {
  return move_with_retries("R1", goal, [&] { return link_.move_r1(goal, tolerance_m); });
}

bool StationExecutor::move_r2(const Pose& goal, double tolerance_m) {
  return move_with_retries("R2", goal, [&] { return link_.move_r2(goal, tolerance_m); });
}

// What each arm carries through space, in its TCP frame (tool z points down, so "up" is -z).
geometry::ArmBody StationExecutor::r1_body() const {
  const double r = robot_.robot.probe_radius_m;
  geometry::ArmBody b;
  b.parts.push_back({Pose(Eigen::Translation3d(0, 0, -0.025)), Eigen::Vector3d(r, r, 0.025)});    // the probe below the fingers
  b.parts.push_back({Pose(Eigen::Translation3d(0, 0, -0.12)), Eigen::Vector3d(0.045, 0.045, 0.07)});  // fingers, wrist, camera
  return b;
}

geometry::ArmBody StationExecutor::r2_body(bool with_plate) const {
  const double h = robot_.robot.plate_height_m;
  geometry::ArmBody b;
  b.parts.push_back({Pose(Eigen::Translation3d(0, 0, -(0.5 * h + 0.05))), Eigen::Vector3d(0.03, 0.07, 0.05)});  // the gripper
  if (with_plate)
    b.parts.push_back({Pose::Identity(), Eigen::Vector3d(0.5 * robot_.robot.plate_length_m, 0.5 * robot_.robot.plate_width_m, 0.5 * h)});
  else
    b.parts.push_back({Pose::Identity(), Eigen::Vector3d(0.015, 0.055, 0.02)});  // the fingers
  return b;
}

geometry::CellPlanner StationExecutor::instrument_cell() {
  geometry::CellPlanner cell;
  if (current_station_.empty()) return cell;
  const auto& inst = lab_.instrument(lab_.station(current_station_).instrument);
  // The newest estimate: the touches', else the marker's (the touch targets come from it),
  // else where the robot believes the instrument stands.
  const Pose T_world_inst = T_world_inst_localised_ ? *T_world_inst_localised_ : T_world_map_believed() * inst.T_map_inst;
  for (std::size_t i = 0; i < inst.boxes.size(); ++i) {
    const auto& b = inst.boxes[i];
    cell.add_box({inst.name + " box " + std::to_string(i), T_world_inst * b.T_inst_box, 0.5 * b.size_m});
  }
  return cell;
}

bool StationExecutor::move_planned(const char* arm, const Pose& T_world_tcp) {
  // Every segment is checked before it is sent: up to a transfer height over the
  // instrument, across, then down, never through it nor through the other arm; a blocked
  // path goes higher, and with no height clear the motion is refused naming the obstacle.
  const bool r1 = std::string(arm) == "R1";
  last_move_failure_.clear();
  last_blocked_by_.clear();
  const auto t0 = std::chrono::steady_clock::now();
  geometry::CellPlanner cell = instrument_cell();
  const double instrument_top = cell.top_z();  // before the other arm joins the obstacles
  const ControllerStatus& st = link_.status();
  if (r1) cell.add_arm("R2", r2_body(plate_in_gripper()), robot_.robot.T_world_R2base * st.r2_state.T_base_tcp);
  else cell.add_arm("R1", r1_body(), robot_.robot.T_world_R1base * st.r1_state.T_base_tcp);
  const Pose T_world_base = r1 ? robot_.robot.T_world_R1base : robot_.robot.T_world_R2base;
  const Pose start = T_world_base * (r1 ? st.r1_state : st.r2_state).T_base_tcp;
  const double low = std::min(start.translation().z(), T_world_tcp.translation().z());
  const double transfer_z = std::isfinite(instrument_top) ? instrument_top + 0.05 : low;
  const double max_z = std::max(transfer_z, std::max(start.translation().z(), T_world_tcp.translation().z())) + 0.20;
  const geometry::ArmBody body = r1 ? r1_body() : r2_body(plate_in_gripper());
  const geometry::PlannedPath path = cell.plan(body, start, T_world_tcp, transfer_z, max_z);
  const double plan_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  log(std::string("plan ") + arm + ": " + (path.ok ? std::to_string(path.waypoints.size()) + " legs" : "refused") + ", " +
      std::to_string(path.checks) + " checks, " + fmt(plan_ms, 3) + " ms" +
      (path.ok && path.transfer_z_m > transfer_z + 1e-9 ? ", over at " + fmt(path.transfer_z_m * 1e3, 0) + " mm" : ""));
  if (!path.ok) {
    auto mm = [](const Eigen::Vector3d& p) {
      std::string out = "(";  // appended, not chained: GCC 12's -Wrestrict misreads the chain once inlined here
      out.append(fmt(p.x() * 1e3, 0)).append(", ").append(fmt(p.y() * 1e3, 0)).append(", ").append(fmt(p.z() * 1e3, 0));
      return out.append(") mm");
    };
    last_move_failure_ = std::string(arm) + "'s path from " + mm(start.translation()) + " to " + mm(T_world_tcp.translation()) +
                         " (world) is blocked by " + path.blocked_by + " at every transfer height up to " + fmt(max_z * 1e3, 0) +
                         " mm: the motion was refused";
    last_blocked_by_ = path.blocked_by;
    log(last_move_failure_);
    return false;
  }
  const Pose T_base_world = T_world_base.inverse();
  for (std::size_t i = 0; i < path.waypoints.size(); ++i) {
    const bool last = i + 1 == path.waypoints.size();
    const Pose goal = T_base_world * path.waypoints[i];
    if (!(r1 ? move_r1(goal, last ? 0.0005 : 0.002) : move_r2(goal, last ? 0.001 : 0.002))) return false;
  }
  return true;
}

bool StationExecutor::move_r1_safely(const Pose& T_world_tcp) { return move_planned("R1", T_world_tcp); }

bool StationExecutor::move_r2_safely(const Pose& T_R2_0_goal, const Visit& v, const std::vector<Pose>& then) {
  // R2's whole handover (the approach, into the nest, the retreat) must stay clear of R1,
  // which may still stand by the instrument after its touches: if not, R1 parks first.
  {
    geometry::CellPlanner r1_only;
    r1_only.add_arm("R1", r1_body(), robot_.robot.T_world_R1base * link_.status().r1_state.T_base_tcp);
    const Pose& T_world_R2_0 = robot_.robot.T_world_R2base;
    Pose from = T_world_R2_0 * link_.status().r2_state.T_base_tcp;
    std::vector<Pose> legs{T_R2_0_goal};
    legs.insert(legs.end(), then.begin(), then.end());
    for (const Pose& leg : legs) {
      // With the plate on every leg: a pick's retreat carries it, a place's approach does.
      const geometry::SegmentCheck c = r1_only.check_segment(r2_body(true), from, T_world_R2_0 * leg);
      from = T_world_R2_0 * leg;
      if (c.clear) continue;
      log("R1 is in the way of R2's handover at " + v.inst->name + ": R1 parks first");
      if (!move_r1_safely(robot_.robot.T_world_R1base * geometry::make_pose(down(), kHomeTcp))) return false;
      break;
    }
  }
  return move_planned("R2", robot_.robot.T_world_R2base * T_R2_0_goal);
}

bool StationExecutor::park_arms(bool keep_r2_high) {
  const Pose home1 = robot_.robot.T_world_R1base * geometry::make_pose(down(), kHomeTcp);
  auto park_r2 = [&] {
    const Pose r2_now = link_.status().r2_state.T_base_tcp;
    Pose target = geometry::make_pose(down(), kHomeTcp);
    if (keep_r2_high) {
      target = r2_now;
      target.translation().z() = std::max(target.translation().z(), 0.40);
    } else if ((r2_now.translation() - target.translation()).norm() <= 0.002) {
      return true;
    }
    return move_planned("R2", robot_.robot.T_world_R2base * target);
  };
  if (move_r1_safely(home1)) return park_r2();
  // R2 (with the plate, over the instrument R1 touched) in R1's way: R2 goes first.
  if (last_blocked_by_ != "R2") {
    (void)park_r2();
    return false;
  }
  log("R2 is in R1's way: R2 parks first");
  const bool r2_ok = park_r2();
  return move_r1_safely(home1) && r2_ok;
}

std::string StationExecutor::stop_cause() const {
  const int s = stop_requested();
  if (s == kStopByOperator) return operator_abort_cause_.empty() ? std::string("aborted by the operator") : operator_abort_cause_;
  const std::string name = s == SIGINT ? "SIGINT" : s == SIGTERM ? "SIGTERM" : s == SIGHUP ? "SIGHUP" : "signal " + std::to_string(s);
  return "interrupted (" + name + ")";
}

bool StationExecutor::wait_for_base(std::string& error) {
  for (;;) {
    if (stop_requested()) {
      error = stop_cause() + " while the base drove";
      return false;
    }
    const hal::BaseMotion m = base_.motion();
    if (m.state == hal::BaseMotionState::kArrived) return true;
    if (m.state != hal::BaseMotionState::kMoving) {
      error = std::string("the base's motion ended ") + hal::to_string(m.state);
      if (m.failure_text()[0] != '\0') error += std::string(": ") + m.failure_text();
      return false;
    }
    // The arms hold while it drives; look again when the base expects to be there, and
    // at least every 0.1 s while R2 carries a plate: its gripper is watched all the way.
    const double left_s = static_cast<double>(m.expected_end_ns - link_.now_ns()) * 1e-9;
    link_.hold_for(std::clamp(left_s, 0.0, plate_in_gripper() ? 0.1 : 1.0));
    if (const hal::GripperState gs = link_.status().gripper; plate_in_gripper() && gs.fault) {
      error = std::string("R2's gripper faulted (") + hal::to_string(gs.fault_cause) +
              ") while the base drove with the plate: the plate is taken to be still in R2";
      return false;
    }
  }
}

}  // namespace platehand::fsm::executor
