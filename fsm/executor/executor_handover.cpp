#include "fsm/executor/station_executor.hpp"

#include "geometry/handover.hpp"
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "fsm/executor/station_visit.hpp"

namespace platehand::fsm::executor {

using namespace detail;  // the parts' shared helpers (station_visit.hpp)
using geometry::Pose;

geometry::HandoverPoses StationExecutor::r2_handover_tcp_targets(const Visit& v) const {
  geometry::HandoverPoses seats;
  geometry::plan_handover(robot_.robot.T_world_R2base.inverse() * v.T_world_handover, v.inst->approach, seats);
  // TCP target: the plate centre above each seat pose, gripper pointing down.
  const double half_height = 0.5 * robot_.robot.plate_height_m;
  auto tcp_for = [&](const Pose& seat) { return seat * Eigen::Translation3d(0, 0, half_height) * Pose(down()); };
  geometry::HandoverPoses tcp;
  tcp.T_R2_0_approach = tcp_for(seats.T_R2_0_approach);
  tcp.T_R2_0_insertion = tcp_for(seats.T_R2_0_insertion);
  tcp.T_R2_0_handover = tcp_for(seats.T_R2_0_handover);
  tcp.T_R2_0_retreat = tcp_for(seats.T_R2_0_retreat);
  return tcp;
}

bool StationExecutor::insert_plate(Visit& v, const geometry::HandoverPoses& tcp) {
  if (!link_.status().r2_state.has_measured_wrench) {
    // R2's robot reports no force: by position to the release height, as commissioned.
    if (move_r2(tcp.T_R2_0_insertion, 0.0005)) return true;
    v.error = "R2 could not reach the handover pose (" + last_move_failure_ + ")";
    return false;
  }
  const config::InsertionConfig& ins = robot_.insertion;
  const Eigen::Vector3d slide = (tcp.T_R2_0_handover.translation() - tcp.T_R2_0_approach.translation()).normalized();
  Pose past_the_seat = tcp.T_R2_0_handover;
  past_the_seat.translation() += slide * ins.search_m;
  const MoveStatus s = link_.insert_r2(past_the_seat, ins.seat_force_n, ins.speed_mps);
  const ControllerStatus& st = link_.status();
  // How far short of the expected seat R2 stopped (negative: past it).
  const double short_m = (tcp.T_R2_0_handover.translation() - st.r2_state.T_base_tcp.translation()).dot(slide);
  const double lip_m = v.inst->nest.lip_m;
  if (s == MoveStatus::kContact && short_m <= 0.5 * lip_m) {
    log("R2 felt the seat " + fmt(-short_m * 1e3, 2) + " mm from where it expected it (" + fmt(st.r2_stop_force_n, 1) + " N)");
    return true;
  }
  if (s == MoveStatus::kContact)
    v.error = "R2 blocked " + fmt(short_m * 1e3, 1) + " mm before the seat in " + v.inst->name + ", " + fmt(st.r2_stop_force_n, 1) +
              " N (the nest's lip is " + fmt(lip_m * 1e3, 1) + " mm high): the plate is kept";
  else if (s == MoveStatus::kArrived)
    v.error = "R2 felt no seat in " + v.inst->name + " down to " + fmt(ins.search_m * 1e3, 1) +
              " mm below where it expected it: the plate is kept";
  else
    v.error = std::string("R2's insertion into ") + v.inst->name + " ended " + to_string(s) + ": the plate is kept";
  log(v.error);
  if (s == MoveStatus::kContact || s == MoveStatus::kArrived) (void)move_r2(tcp.T_R2_0_approach, 0.002);
  return false;
}

StationEvent StationExecutor::job_place(Visit& v, StepRecord& rec) {
  auto& device = instrument(v.inst->name);
  const PlateCustody* held = held_plate();
  if (!held) {
    v.error = "no plate in the gripper to place";
    return StationEvent::kStepFailed;
  }
  if (!v.plate.empty() && held->id != v.plate) {
    v.error = "R2 holds plate " + held->id + ", not " + v.plate + ": not placed";
    return StationEvent::kStepFailed;
  }
  rec.plate = held->id;
  // A store takes the plate into its lowest free slot, as it reports them itself.
  int position = 0;
  if (v.inst->kind != config::InstrumentKind::kProcessor) {
    const hal::InstrumentStatus s = device.status();
    position = -1;
    for (int k = 0; k < v.inst->slots && k < hal::kMaxInstrumentSlots && position < 0; ++k)
      if (!((s.slots_full >> k) & 1u)) position = k;
    if (position < 0) {
      v.error = "instrument " + v.inst->name + " reports all " + std::to_string(v.inst->slots) + " slots full";
      return StationEvent::kStepFailed;
    }
  }
  if (const auto e = device.prepare_for_input(position); e != hal::InstrumentError::kNone) {
    v.error = std::string("instrument ") + v.inst->name + " refused PrepareForInput(" + std::to_string(position) + ") (" +
              hal::to_string(e) + ") in state " + hal::to_string(device.status().state);
    return StationEvent::kStepFailed;
  }
  const geometry::HandoverPoses tcp = r2_handover_tcp_targets(v);
  if (!move_r2_safely(tcp.T_R2_0_approach, v, {tcp.T_R2_0_insertion, tcp.T_R2_0_retreat})) {
    v.error = "R2 could not reach the handover pose (" + last_move_failure_ + ")";
    return StationEvent::kStepFailed;
  }
  if (!insert_plate(v, tcp)) return StationEvent::kStepFailed;  // the plate never left R2
  link_.command_gripper(open_command());
  link_.hold_for(0.4);
  // The plate is let go only when the gripper says it opened: a faulted or silent gripper
  // (a Modbus timeout, a lost link) still holds it, and custody stays with R2.
  if (const hal::GripperState gs = link_.status().gripper; gs.fault || gs.grip_detected) {
    v.error = gs.fault ? std::string("R2's gripper is faulted (") + hal::to_string(gs.fault_cause) + ") at the release in " +
                             v.inst->name + ": the plate is taken to be still in R2"
                       : "R2's gripper did not open at the release in " + v.inst->name + ": it still reports the plate gripped";
    (void)device.report_fault();
    return StationEvent::kStepFailed;
  }
  for (PlateCustody& p : custody_)
    if (p.held()) {
      p.instrument = v.inst->name;
      p.position = position;
    }
  rec.position = position;
  rec.outcome = StepOutcome::kPlaced;
  (void)move_r2(tcp.T_R2_0_retreat, 0.002);
  // The instrument's own sensor says whether a plate sits in its nest.
  const hal::InstrumentError delivered = device.labware_delivered();
  if (delivered != hal::InstrumentError::kNone) {
    (void)device.report_fault();
    v.error = "instrument " + v.inst->name + " does not confirm the plate after the placement (" +
              hal::to_string(delivered) + ")";
    log("placed at " + v.inst->name + ": not confirmed");
    return StationEvent::kStepDone;  // R2 has retracted; the step is marked failed
  }
  log("placed at " + v.inst->name + (v.inst->kind == config::InstrumentKind::kProcessor ? "" : " slot " + std::to_string(position)));
  return StationEvent::kStepDone;
}

StationEvent StationExecutor::job_pick(Visit& v, StepRecord& rec) {
  auto& device = instrument(v.inst->name);
  if (plate_in_gripper()) {
    v.error = "R2 holds plate " + held_plate()->id + " already: nothing picked in " + v.inst->name;
    return StationEvent::kStepFailed;
  }
  PlateCustody* plate = plate_at(v.inst->name, v.plate);
  if (!plate) {
    v.error = v.plate.empty() ? "no plate in " + v.inst->name + " to pick" : "custody has no plate " + v.plate + " in " + v.inst->name;
    return StationEvent::kStepFailed;
  }
  rec.plate = plate->id;
  rec.position = plate->position;
  if (!wait_while_running(v)) return StationEvent::kStepFailed;
  if (const auto e = device.prepare_for_output(plate->position); e != hal::InstrumentError::kNone) {
    v.error = std::string("instrument ") + v.inst->name + " refused PrepareForOutput(" + std::to_string(plate->position) +
              ") (" + hal::to_string(e) + ") in state " + hal::to_string(device.status().state);
    return StationEvent::kStepFailed;
  }
  // Opened only with custody empty and the gripper agreeing: a plate it reports is never let go.
  if (const hal::GripperState gs = link_.status().gripper; gs.grip_detected || gs.fault) {
    v.error = gs.fault ? std::string("R2's gripper is faulted (") + hal::to_string(gs.fault_cause) + ") before the pick in " +
                             v.inst->name + ": not opened"
                       : "R2's gripper reports a plate gripped (width " + fmt(gs.width_m * 1e3) +
                             " mm) though custody says it holds none: not opened before the pick in " + v.inst->name;
    return StationEvent::kStepFailed;
  }
  const geometry::HandoverPoses tcp = r2_handover_tcp_targets(v);
  link_.command_gripper(open_command());
  if (!move_r2_safely(tcp.T_R2_0_approach, v, {tcp.T_R2_0_handover, tcp.T_R2_0_retreat}) ||
      !move_r2(tcp.T_R2_0_handover, 0.0005)) {
    v.error = "R2 could not reach the plate (" + last_move_failure_ + ")";
    return StationEvent::kStepFailed;
  }
  link_.command_gripper(grip_command());
  link_.hold_for(0.6);
  const hal::GripperState gs = link_.status().gripper;
  if (gs.fault) {
    v.error = std::string("R2's gripper is faulted (") + hal::to_string(gs.fault_cause) + ")";
    return StationEvent::kStepFailed;
  }
  if (!gs.grip_detected) {
    v.error = "grip not detected on the plate in " + v.inst->name;
    return StationEvent::kStepFailed;
  }
  plate->instrument.clear();
  plate->position = 0;
  rec.outcome = StepOutcome::kPicked;
  (void)move_r2(tcp.T_R2_0_retreat, 0.002);
  if (const auto e = device.labware_removed(); e != hal::InstrumentError::kNone)
    log(std::string("instrument ") + v.inst->name + " refused LabwareRemoved (" + hal::to_string(e) + ")");
  log("picked from " + v.inst->name);
  return StationEvent::kStepDone;
}

}  // namespace platehand::fsm::executor
