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
  custody_ = {PlateCustody{"", name, 0}};
}

void StationExecutor::assume_no_plate() { custody_.clear(); }

bool StationExecutor::assume_plate_in_gripper() {
  link_.command_gripper(grip_command());
  link_.hold_for(0.6);
  custody_.clear();
  if (link_.status().gripper.grip_detected) custody_.push_back(PlateCustody{"", "", 0});
  return plate_in_gripper();
}

void StationExecutor::assume_plate_held_by_r2() { custody_ = {PlateCustody{"", "", 0}}; }

void StationExecutor::assume_plates(const std::vector<PlateCustody>& plates) {
  for (std::size_t i = 0; i < plates.size(); ++i) {
    const PlateCustody& p = plates[i];
    std::string what = "plate ";
    if (p.id.empty()) what.append("#").append(std::to_string(i + 1));
    else what.append(p.id);
    if (p.id.empty()) throw std::invalid_argument(what + ": a batch's plates need ids");
    for (std::size_t j = 0; j < i; ++j)
      if (plates[j].id == p.id) throw std::invalid_argument(what + ": the id is given twice");
    if (p.held()) {
      for (std::size_t j = 0; j < i; ++j)
        if (plates[j].held()) throw std::invalid_argument(what + ": R2 holds " + plates[j].id + " already");
      continue;
    }
    if (!lab_.has_instrument(p.instrument)) throw std::invalid_argument(what + ": no instrument '" + p.instrument + "' in the lab");
    const int slots = lab_.instrument(p.instrument).slots;
    if (p.position < 0 || p.position >= slots)
      throw std::invalid_argument(what + ": " + p.instrument + " has positions 0 to " + std::to_string(slots - 1) + ", not " +
                                  std::to_string(p.position));
    for (std::size_t j = 0; j < i; ++j)
      if (plates[j].instrument == p.instrument && plates[j].position == p.position)
        throw std::invalid_argument(what + ": " + p.instrument + " position " + std::to_string(p.position) + " holds " +
                                    plates[j].id + " already");
  }
  custody_ = plates;
}

const PlateCustody* StationExecutor::held_plate() const noexcept {
  for (const PlateCustody& p : custody_)
    if (p.held()) return &p;
  return nullptr;
}

PlateCustody* StationExecutor::plate_at(const std::string& instrument, const std::string& id) {
  PlateCustody* best = nullptr;
  for (PlateCustody& p : custody_)
    if (p.instrument == instrument && (id.empty() || p.id == id) && (!best || p.position < best->position)) best = &p;
  return best;
}

std::string StationExecutor::check_stores_against_custody() {
  for (const config::InstrumentConfig& inst : lab_.instruments) {
    if (inst.kind == config::InstrumentKind::kProcessor) continue;
    const hal::InstrumentStatus s = instrument(inst.name).status();
    if (s.last_error == hal::InstrumentError::kCommunication)
      return inst.name + " does not answer, so its slots are unknown";
    for (int k = 0; k < inst.slots && k < hal::kMaxInstrumentSlots; ++k) {
      const bool full = (s.slots_full >> k) & 1u;
      const PlateCustody* p = nullptr;
      for (const PlateCustody& c : custody_)
        if (c.instrument == inst.name && c.position == k) p = &c;
      if (full && !p) return inst.name + " reports slot " + std::to_string(k) + " full, but custody has no plate there";
      if (!full && p)
        return inst.name + " reports slot " + std::to_string(k) + " empty, but custody has plate " + p->id + " there";
    }
  }
  return "";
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
  const PlateCustody* held = held_plate();
  const std::string custody =
      held ? "custody says R2 holds the plate" + (held->id.empty() ? std::string() : " " + held->id)
           : "custody says R2 holds none (the plate is " +
                 (custody_.empty() ? std::string("nowhere known") : "in " + custody_.front().instrument) + ")";
  std::string m;
  if (gs.fault)
    m = std::string("R2's gripper reports a fault (") + hal::to_string(gs.fault_cause) + "), so what it holds is unknown; " + custody;
  else if (gs.grip_detected && !held)
    m = "R2's gripper reports a plate gripped (width " + width + ") but " + custody;
  else if (!gs.grip_detected && held)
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
  log("SAFE STOP at " + v.station->name + (plate_in_gripper() ? " (plate held by R2)" : ""));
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

StepRecord StationExecutor::run_instrument(const config::ProtocolStep&, Visit& v, StepRecord rec, bool wait) {
  auto& device = instrument(v.inst->name);
  if (const auto e = device.start_run(); e != hal::InstrumentError::kNone) {
    rec.error = std::string("instrument ") + v.inst->name + " refused Run (" + hal::to_string(e) + ") in state " +
                hal::to_string(device.status().state);
    rec.duration_s = now_s() - rec.start_s;
    return rec;
  }
  rec.outcome = StepOutcome::kRan;
  if (!wait) {
    rec.ok = true;
    rec.duration_s = now_s() - rec.start_s;
    log("started " + v.inst->name);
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
  rec.phases.push_back({"Run", now_s() - rec.start_s});
  rec.duration_s = now_s() - rec.start_s;
  log("ran " + v.inst->name);
  return rec;
}

bool StationExecutor::wait_while_running(Visit& v) {
  auto& device = instrument(v.inst->name);
  const double t0 = now_s();
  hal::InstrumentStatus s = device.status();
  if (!s.busy) return true;
  const double expected_end_s = s.busy_until_ns > 0 ? static_cast<double>(s.busy_until_ns) * 1e-9 : t0;
  log("waiting for " + v.inst->name + "'s run (" + fmt(std::max(0.0, expected_end_s - t0), 1) + " s left by its estimate)");
  for (; s.busy; s = device.status()) {
    if (stop_requested()) {
      v.error = stop_cause() + " while waiting for " + v.inst->name + "'s run";
      break;
    }
    const double end_s = s.busy_until_ns > 0 ? static_cast<double>(s.busy_until_ns) * 1e-9 : now_s() + 1.0;
    if (now_s() > end_s + kRunOverrunS) {
      v.error = "instrument " + v.inst->name + " still runs " + fmt(now_s() - end_s, 0) + " s past its own estimate";
      break;
    }
    link_.hold_for(std::clamp(end_s - now_s(), 0.05, 1.0));
  }
  waited_s_ += now_s() - t0;
  return v.error.empty();
}

std::string to_text(const Progress& p) {
  return "run " + std::to_string(p.run) + "  " + p.station + "  " + config::to_string(p.action) + "  " + p.state + "  t=" + fmt(p.t_s) + " s";
}

StepRecord StationExecutor::start_run(const config::ProtocolStep& step, int run_index, double& run_ends_s) {
  StepRecord rec;
  rec.run = run_index;
  rec.station = step.station;
  rec.action = config::StepAction::kRun;
  rec.strategy = strategy_;
  rec.start_s = now_s();
  const config::StationConfig& station = lab_.station(step.station);
  rec.instrument = station.instrument;
  run_ends_s = now_s();
  if (step.action != config::StepAction::kRun) {
    rec.error = "start_run: the step is a " + std::string(config::to_string(step.action)) + ", not a run";
    return rec;
  }
  Visit v;
  v.station = &station;
  v.inst = &lab_.instrument(station.instrument);
  rec = run_instrument(step, v, rec, false);
  const hal::InstrumentStatus s = instrument(v.inst->name).status();
  run_ends_s = s.busy_until_ns > 0 ? static_cast<double>(s.busy_until_ns) * 1e-9 : now_s() + v.inst->run_s;
  return rec;
}

StepRecord StationExecutor::do_step(const config::ProtocolStep& step, int run_index, const ProgressFn& progress,
                                    const std::string& plate) {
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
  v.plate = plate;
  auto report = [&](const std::string& state) {
    if (progress) progress(Progress{run_index + 1, step.station, rec.action, state, now_s()});
  };
  if (step.action == config::StepAction::kRun) {
    report("Run");
    return run_instrument(step, v, rec, true);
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
    waited_s_ = 0.0;
    const StationEvent event = run_job(job, v, rec);
    // A failed placement still returns step_done so R2 retracts; v.error marks the step failed.
    // Holding for an instrument's run is its own phase, not the job's.
    rec.phases.push_back({to_string(state), now_s() - t0 - waited_s_});
    if (waited_s_ > 0.0) rec.phases.push_back({"WaitForRun", waited_s_});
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
  // A fresh plate waits in storage at the start of each run, once the last is held or done.
  bool live = false;
  for (const PlateCustody& p : custody_) live = live || p.held() || lab_.instrument(p.instrument).kind != config::InstrumentKind::kDiscard;
  if (!live && lab_.storage()) custody_ = {PlateCustody{"", lab_.storage()->name, 0}};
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
