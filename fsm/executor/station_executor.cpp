#include "fsm/executor/station_executor.hpp"

#include "geometry/marker/dictionary_names.hpp"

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

StationExecutor::StationExecutor(const config::RobotConfig& robot, const config::LabConfig& lab,
                                 const ExecutorDevices& devices, Strategy strategy)
    : robot_(robot), lab_(lab), link_(*devices.link), camera_(*devices.camera), base_(*devices.base),
      instruments_(devices.instruments), strategy_(strategy) {
  for (const auto& i : lab_.instruments)
    if (!instruments_.count(i.name) || !instruments_.at(i.name))
      throw std::invalid_argument("station executor: no driver for instrument '" + i.name + "'");
  // One detector per marker family the lab prints (an instrument's own, else the robot's).
  for (const auto& i : lab_.instruments) {
    const std::string family = i.marker_family.empty() ? robot_.vision.dictionary : i.marker_family;
    if (i.marker_id >= geometry::marker::dictionary_size(family))
      throw std::invalid_argument("instrument '" + i.name + "': marker id " + std::to_string(i.marker_id) + " is not in " + family +
                                  " (ids 0 to " + std::to_string(geometry::marker::dictionary_size(family) - 1) +
                                  "); set its marker.family or vision.dictionary");
    if (detectors_.count(family)) continue;
    geometry::marker::DetectorOptions det;
    det.dictionary = family;
    det.refinement = geometry::marker::parse_corner_refinement(robot_.vision.refinement);
    detectors_.emplace(family, std::make_shared<const geometry::marker::MarkerDetector>(det));
  }
  camera_model_ = geometry::marker::CameraModel::from_intrinsics(robot_.vision.camera);
  // R2's gripper is not commanded here: it may hold a plate (check_gripper_against_custody).
}

StationExecutor::~StationExecutor() = default;

void StationExecutor::log(const std::string& line) { trace_.push_back(fmt(now_s(), 3) + " " + line); }

hal::InstrumentInterface& StationExecutor::instrument(const std::string& name) { return *instruments_.at(name); }

void StationExecutor::teach_vl_handover(const std::string& name, const Pose& T_map_inst) {
  (void)lab_.instrument(name);  // throws on an unknown name
  T_map_inst_taught_[name] = T_map_inst;
}

void StationExecutor::assume_plate_in(const std::string& name) {
  (void)lab_.instrument(name);
  plate_held_ = false;
  plate_location_ = name;
}

void StationExecutor::assume_no_plate() {
  plate_held_ = false;
  plate_location_.clear();
}

bool StationExecutor::assume_plate_in_gripper() {
  link_.command_gripper(grip_command());
  link_.hold_for(0.6);
  plate_held_ = link_.status().gripper.grip_detected;
  plate_location_.clear();
  return plate_held_;
}

void StationExecutor::assume_plate_held_by_r2() {
  plate_held_ = true;
  plate_location_.clear();
}

std::string StationExecutor::check_gripper_against_custody(double settle_s) {
  constexpr double kPollS = 0.05;
  // Fresh states only: a network gripper reports a timeout until its first status arrives,
  // and fingers that lost their plate close on to their target before they say so.
  link_.hold_for(kPollS);
  hal::GripperState gs = link_.status().gripper;
  for (double waited = kPollS; (gs.fault || gs.busy) && waited < settle_s; waited += kPollS) {
    link_.hold_for(kPollS);
    gs = link_.status().gripper;
  }
  const std::string width = fmt(gs.width_m * 1e3) + " mm";
  const std::string custody =
      plate_held_ ? "custody says R2 holds the plate"
                  : "custody says R2 holds none (the plate is " +
                        (plate_location_.empty() ? std::string("nowhere known") : "in " + plate_location_) + ")";
  std::string m;
  if (gs.fault)
    m = std::string("R2's gripper reports a fault (") + hal::to_string(gs.fault_cause) + "), so what it holds is unknown; " + custody;
  else if (gs.grip_detected && !plate_held_)
    m = "R2's gripper reports a plate gripped (width " + width + ") but " + custody;
  else if (!gs.grip_detected && plate_held_)
    m = custody + " but R2's gripper reports no grip (width " + width + ")";
  custody_mismatch_ = m;
  log(m.empty() ? "custody agrees with R2's gripper (" + std::string(gs.grip_detected ? "gripped" : "no grip") + ", " + width + ")"
                : "custody mismatch: " + m);
  return m;
}

Pose StationExecutor::T_world_map_believed() { return base_.pose_estimate().T_map_base.inverse(); }


StationEvent StationExecutor::job_retract(Visit&) {
  (void)park_arms(true);
  return StationEvent::kStepDone;
}

void StationExecutor::job_safe_stop(Visit& v, StepRecord& rec) {
  // R1 out of the way; R2 keeps the plate if it has one (held, parked above the base).
  (void)park_arms(true);
  rec.outcome = StepOutcome::kSafeStop;
  log("SAFE STOP at " + v.station->name + (plate_held_ ? " (plate held by R2)" : ""));
}

StationEvent StationExecutor::run_job(StationJob job, Visit& v, StepRecord& rec) {
  switch (job) {
    case StationJob::kNavigate: return job_navigate(v);
    case StationJob::kDockVl: return job_dock(v);
    case StationJob::kLocalizeMarker: return job_localize_marker(v, false);
    case StationJob::kMarkerSearch: return job_localize_marker(v, true);
    case StationJob::kTouch:  // a re-touch when the last touch job named faces
      return job_touch(v, v.retouch_faces[0] || v.retouch_faces[1] || v.retouch_faces[2]);
    case StationJob::kSolvePose: return job_solve(v);
    case StationJob::kPlacePlate: return job_place(v, rec);
    case StationJob::kPickPlate: return job_pick(v, rec);
    case StationJob::kRetract: return job_retract(v);
    case StationJob::kSafeStop:
    case StationJob::kNone: break;
  }
  return StationEvent::kStepDone;
}

StepRecord StationExecutor::run_instrument(const config::ProtocolStep&, Visit& v, StepRecord rec) {
  auto& device = instrument(v.inst->name);
  if (const auto e = device.start_run(); e != hal::InstrumentError::kNone) {
    rec.error = std::string("instrument ") + v.inst->name + " refused Run (" + hal::to_string(e) + ") in state " +
                hal::to_string(device.status().state);
    rec.duration_s = now_s() - rec.start_s;
    return rec;
  }
  // The arms hold while it runs; look again when it expects to be done.
  for (hal::InstrumentStatus s = device.status(); s.busy && !stop_requested(); s = device.status()) {
    const double left_s = s.busy_until_ns > 0 ? static_cast<double>(s.busy_until_ns - link_.now_ns()) * 1e-9 : 1.0;
    link_.hold_for(std::clamp(left_s, 0.0, 1.0));
  }
  rec.ok = device.status().state == hal::InstrumentState::kLoaded;
  if (stop_requested()) rec.error = stop_cause() + " while " + v.inst->name + " ran";
  else if (!rec.ok) rec.error = std::string("instrument ") + v.inst->name + " ended its run " + hal::to_string(device.status().state);
  rec.outcome = StepOutcome::kRan;
  rec.phases.push_back({"Run", now_s() - rec.start_s});
  rec.duration_s = now_s() - rec.start_s;
  log("ran " + v.inst->name);
  return rec;
}

std::string to_text(const Progress& p) {
  return "run " + std::to_string(p.run) + "  " + p.station + "  " + config::to_string(p.action) + "  " + p.state + "  t=" + fmt(p.t_s) + " s";
}

StepRecord StationExecutor::do_step(const config::ProtocolStep& step, int run_index, const ProgressFn& progress) {
  StepRecord rec;
  rec.run = run_index;
  rec.station = step.station;
  rec.action = step.action;
  rec.strategy = strategy_;
  rec.start_s = now_s();
  const config::StationConfig& station = lab_.station(step.station);
  rec.instrument = station.instrument;
  if (!custody_mismatch_.empty()) {  // nothing moves until the operator resolves it
    rec.ok = false;
    rec.outcome = StepOutcome::kRefused;
    rec.error = "refused to move: " + custody_mismatch_ + "; resolve the custody first";
    return rec;
  }
  Visit v;
  v.station = &station;
  v.inst = &lab_.instrument(station.instrument);
  auto report = [&](const std::string& state) {
    if (progress) progress(Progress{run_index + 1, step.station, rec.action, state, now_s()});
  };
  if (step.action == config::StepAction::kRun) {
    report("Run");
    return run_instrument(step, v, rec);
  }
  v.action = step.action == config::StepAction::kPlace ? StationAction::kPlace : StationAction::kPick;
  auto [memory, out] = station_start(strategy_, v.action, limits_, lab_.cv_tf_docks);
  StationJob job = out.job;
  while (memory.state != StationState::kDone && memory.state != StationState::kSafeStop) {
    if (stop_requested()) {  // between jobs: the last motion has ended
      v.error = stop_cause() + " in " + to_string(memory.state);
      memory.safe_stop_state = memory.state;
      memory.state = StationState::kSafeStop;
      break;
    }
    report(to_string(memory.state));
    const double t0 = now_s();
    const StationState state = memory.state;
    const StationEvent event = run_job(job, v, rec);
    // A failed placement still returns step_done so R2 retracts; v.error marks the step failed.
    rec.phases.push_back({to_string(state), now_s() - t0});
    log(std::string(to_string(state)) + " -> " + to_string(event));
    auto [next, o] = station_step(memory, event);
    if (o.recovery != Recovery::kNone) {
      rec.recoveries.push_back(to_string(o.recovery));
      log(std::string("recovery: ") + to_string(o.recovery) + " (after " + to_string(event) + " in " + to_string(state) + ")" +
          (v.last_fault.empty() ? "" : ": " + v.last_fault));
    }
    memory = next;
    job = o.job;
  }
  // A visit that failed forgets the instrument's touch pose: the next one touches.
  if (memory.state == StationState::kSafeStop || !v.error.empty()) touch_memory_.erase(v.station->name);
  if (memory.state == StationState::kSafeStop) {
    job_safe_stop(v, rec);
    rec.ok = false;
    if (v.error.empty())
      v.error = std::string("unrecoverable in ") + to_string(memory.safe_stop_state) + ": " + to_string(memory.safe_stop_cause) +
                (v.last_fault.empty() ? "" : " (last: " + v.last_fault + ")");
  } else {
    rec.ok = v.error.empty();
  }
  rec.error = v.error;
  rec.duration_s = now_s() - rec.start_s;
  return rec;
}

RunRecord StationExecutor::run_protocol(int run_index, const ProgressFn& progress, const StepJudge& judge) {
  return run_steps(lab_.protocol, run_index, progress, judge);
}

RunRecord StationExecutor::run_steps(const std::vector<config::ProtocolStep>& steps, int run_index,
                                     const ProgressFn& progress, const StepJudge& judge) {
  RunRecord run;
  run.index = run_index;
  const double t0 = now_s();
  if (!plate_held_ && plate_location_.empty() && lab_.storage())
    plate_location_ = lab_.storage()->name;  // a fresh plate waits in storage at the start of each run
  run.completed = true;
  for (const auto& step : steps) {
    if (stop_requested()) {
      run.completed = false;
      run.failure = stop_cause() + " before " + step.station + " " + config::to_string(step.action);
      break;
    }
    StepRecord rec = do_step(step, run_index, progress);
    if (judge) judge(rec);
    const bool ok = rec.ok;
    run.steps.push_back(std::move(rec));
    if (!ok) {
      run.completed = false;
      run.failure = run.steps.back().station + " " + config::to_string(run.steps.back().action) + ": " +
                    (run.steps.back().error.empty() ? std::string(to_string(run.steps.back().outcome)) : run.steps.back().error);
      break;
    }
  }
  run.sim_time_s = now_s() - t0;
  return run;
}

}  // namespace platehand::fsm::executor
