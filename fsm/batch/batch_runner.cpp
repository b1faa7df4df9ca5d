#include "fsm/batch/batch_runner.hpp"

#include <stdexcept>

#include "fsm/scheduler/lab_from_config.hpp"

namespace platehand::fsm::batch {

double BatchRecord::plates_per_hour() const noexcept {
  int done = 0;
  for (const PlateResult& p : plates) done += p.done ? 1 : 0;
  return makespan_s() > 0.0 ? done * 3600.0 / makespan_s() : 0.0;
}

scheduler::LabModel batch_lab_model(const config::LabConfig& lab, const scheduler::ActionTimes& times) {
  scheduler::LabModel m = scheduler::lab_model(lab, times);
  for (scheduler::Site& site : m.sites) {
    const config::InstrumentConfig& inst = lab.instrument(lab.station(site.name).instrument);
    if (inst.kind == config::InstrumentKind::kProcessor) site.run_s = inst.run_s;
  }
  return m;
}

scheduler::Batch scheduler_batch(const config::BatchConfig& batch, const scheduler::LabModel& model) {
  scheduler::Batch b;
  for (const config::BatchPlateConfig& p : batch.plates) {
    scheduler::PlateSpec spec;
    spec.id = p.id;
    for (const std::string& station : p.workflow) spec.route.push_back(model.site(station));
    b.plates.push_back(std::move(spec));
  }
  scheduler::validate(model, b);
  return b;
}

int world_slot(const executor::PlateCustody& plate, const config::LabConfig& lab) {
  return lab.instrument(plate.instrument).kind != config::InstrumentKind::kProcessor ? plate.position : -1;
}

std::vector<executor::PlateCustody> start_custody(const config::BatchConfig& batch, const config::LabConfig& lab) {
  std::vector<executor::PlateCustody> out;
  for (const config::BatchPlateConfig& p : batch.plates)
    out.push_back({p.id, p.in_r2 ? std::string() : lab.station(p.workflow[static_cast<std::size_t>(p.stage)]).instrument,
                   p.in_r2 || p.slot < 0 ? 0 : p.slot});
  return out;
}

namespace {

// When the pick step had docked and looked, and when it stopped waiting for the run.
void arrival_times(const StepRecord& pick, double& arrive_s, double& ready_s) {
  double t = pick.start_s;
  arrive_s = ready_s = -1.0;
  for (std::size_t i = 0; i < pick.phases.size(); ++i) {
    const executor::PhaseTime& p = pick.phases[i];
    if (p.state == "WaitForRun") {  // it held at the start of the phase before it
      const double waited_in = i > 0 ? pick.phases[i - 1].seconds : 0.0;
      arrive_s = t - waited_in;
      ready_s = arrive_s + p.seconds;
      return;
    }
    if (arrive_s < 0.0 && (p.state == "Touch" || p.state == "PickPlate" || p.state == "SolvePose")) arrive_s = t;
    t += p.seconds;
  }
  if (arrive_s < 0.0) arrive_s = t;
  ready_s = arrive_s;
}

std::string step_failure(const StepRecord& rec) {
  return (rec.plate.empty() ? std::string() : "plate " + rec.plate + ": ") + rec.station + " " + config::to_string(rec.action) +
         ": " + (rec.error.empty() ? std::string(executor::to_string(rec.outcome)) : rec.error);
}

}  // namespace

BatchRecord run_batch(executor::StationExecutor& ex, const config::LabConfig& lab, const config::BatchConfig& batch,
                      scheduler::Policy policy, const scheduler::ActionTimes& times, const executor::ProgressFn& progress,
                      const StepJudge& judge) {
  BatchRecord out;
  out.policy = policy;
  out.start_s = out.end_s = ex.now_s();
  scheduler::LabModel model = batch_lab_model(lab, times);
  const scheduler::Batch plan_batch = scheduler_batch(batch, model);
  for (const config::BatchPlateConfig& p : batch.plates) out.plates.push_back({p.id, false, "", -1.0, -1.0});

  ex.assume_plates(start_custody(batch, lab));
  if (const std::string mismatch = ex.check_stores_against_custody(); !mismatch.empty()) {
    out.failure = "refused to start: " + mismatch;
    return out;
  }
  scheduler::LabState state = scheduler::initial_state(model, plan_batch);
  state.now_s = ex.now_s();
  for (scheduler::PlateState& p : state.plates) p.ready_s = state.now_s;
  // A resumed batch: each plate where it got to (one may be in R2, on its way on).
  int held = -1;
  for (std::size_t i = 0; i < batch.plates.size(); ++i) {
    const config::BatchPlateConfig& p = batch.plates[i];
    if (p.stage == 0 && !p.in_r2) continue;
    --state.occupancy[static_cast<std::size_t>(plan_batch.plates[i].route[0])];
    state.plates[i].stage = p.stage;
    if (p.in_r2) held = static_cast<int>(i);
    else ++state.occupancy[static_cast<std::size_t>(plan_batch.plates[i].route[static_cast<std::size_t>(p.stage)])];
  }
  scheduler::ActionTimeEstimator estimator(times);
  std::string last_station;

  auto finish_step = [&](StepRecord rec) -> bool {
    if (judge) judge(rec);
    const bool ok = rec.ok;
    if (ok && rec.action != config::StepAction::kRun) {
      estimator.observe(model, rec, last_station);
      last_station = rec.station;
    }
    if (!ok) out.failure = step_failure(rec);
    out.steps.push_back(std::move(rec));
    return ok;
  };

  // A resumed batch's plates whose run was never started where they stand: started first.
  for (std::size_t i = 0; i < batch.plates.size(); ++i) {
    if (!batch.plates[i].needs_run) continue;
    const std::string station = batch.plates[i].workflow[static_cast<std::size_t>(batch.plates[i].stage)];
    StepRecord run = ex.start_run({station, config::StepAction::kRun}, static_cast<int>(i), state.plates[i].ready_s);
    run.plate = out.plates[i].id;
    if (!finish_step(std::move(run))) {
      out.end_s = ex.now_s();
      return out;
    }
  }
  // The plate R2 holds goes to its next station first: the scheduler had reserved it.
  if (held >= 0) {
    const auto p = static_cast<std::size_t>(held);
    const scheduler::SiteIndex to = plan_batch.plates[p].route[static_cast<std::size_t>(state.plates[p].stage) + 1];
    if (state.occupancy[static_cast<std::size_t>(to)] >= model.sites[static_cast<std::size_t>(to)].capacity) {
      out.failure = "refused to start: R2 holds " + out.plates[p].id + " for " + model.sites[static_cast<std::size_t>(to)].name +
                    ", which is full";
      return out;
    }
    ExecutedTransfer done;
    done.plate = held;
    done.from = "R2";
    done.to = model.sites[static_cast<std::size_t>(to)].name;
    done.start_s = done.arrive_s = done.ready_s = done.pick_end_s = ex.now_s();
    StepRecord place = ex.do_step({done.to, config::StepAction::kPlace}, held, progress, out.plates[p].id);
    out.plates[p].last_place_s = place.start_s + place.duration_s;
    if (!finish_step(std::move(place))) {
      out.end_s = ex.now_s();
      return out;
    }
    done.end_s = done.run_end_s = ex.now_s();
    if (lab.instrument(lab.station(done.to).instrument).kind == config::InstrumentKind::kProcessor) {
      StepRecord run = ex.start_run({done.to, config::StepAction::kRun}, held, done.run_end_s);
      run.plate = out.plates[p].id;
      if (!finish_step(std::move(run))) {
        out.end_s = ex.now_s();
        return out;
      }
    }
    out.transfers.push_back(done);
    ++state.plates[p].stage;
    state.plates[p].ready_s = done.run_end_s;
    ++state.occupancy[static_cast<std::size_t>(to)];
    state.now_s = ex.now_s();
    state.robot_site = to;
  }

  while (true) {
    if (ex.stop_requested()) {
      out.failure = ex.stop_cause() + " between transfers";
      break;
    }
    const scheduler::Decision d = scheduler::next_transfer(model, plan_batch, state, policy);
    if (d.kind == scheduler::DecisionKind::kDone) {
      out.completed = true;
      break;
    }
    if (d.kind == scheduler::DecisionKind::kBlocked) {
      out.failure = "the scheduler found no safe transfer (the lab's slots cannot take the batch)";
      break;
    }
    const scheduler::Transfer& t = d.transfer;
    const auto p = static_cast<std::size_t>(t.plate);
    ExecutedTransfer done;
    done.plate = t.plate;
    done.from = model.sites[static_cast<std::size_t>(t.from)].name;
    done.to = model.sites[static_cast<std::size_t>(t.to)].name;
    done.planned = t;
    done.start_s = ex.now_s();
    PlateResult& result = out.plates[p];

    StepRecord pick = ex.do_step({done.from, config::StepAction::kPick}, t.plate, progress, result.id);
    if (result.first_pick_s < 0.0) result.first_pick_s = pick.start_s;
    arrival_times(pick, done.arrive_s, done.ready_s);
    if (!finish_step(std::move(pick))) break;
    done.pick_end_s = ex.now_s();
    StepRecord place = ex.do_step({done.to, config::StepAction::kPlace}, t.plate, progress, result.id);
    result.last_place_s = place.start_s + place.duration_s;
    if (!finish_step(std::move(place))) break;
    done.end_s = done.run_end_s = ex.now_s();
    const config::InstrumentConfig& to_inst = lab.instrument(lab.station(done.to).instrument);
    if (to_inst.kind == config::InstrumentKind::kProcessor) {
      if (progress) progress(executor::Progress{t.plate + 1, done.to, config::StepAction::kRun, "Run", ex.now_s()});
      StepRecord run = ex.start_run({done.to, config::StepAction::kRun}, t.plate, done.run_end_s);
      run.plate = result.id;
      if (!finish_step(std::move(run))) break;
    }
    out.transfers.push_back(done);

    // The state as the robot found it: measured times, the instrument's own run estimate.
    scheduler::apply(model, plan_batch, t, state);
    state.now_s = ex.now_s();
    state.plates[p].ready_s = done.run_end_s;
    model = batch_lab_model(lab, estimator.estimate());  // the drives' overhead is in its travel table
  }
  out.end_s = ex.now_s();
  out.measured_mean = estimator.estimate();
  out.measured_min = estimator.minimum();
  for (std::size_t i = 0; i < out.plates.size(); ++i) {
    PlateResult& r = out.plates[i];
    r.done = scheduler::plate_done(plan_batch, state, static_cast<scheduler::PlateIndex>(i));
    for (const executor::PlateCustody& c : ex.custody())
      if (c.id == r.id) r.at = c.held() ? "R2" : c.instrument;
  }
  return out;
}

}  // namespace platehand::fsm::batch
