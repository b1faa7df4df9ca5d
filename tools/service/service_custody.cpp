// LabService's custody: where the plate is believed to be, checked against R2's gripper
// and against a job's first step, journalled at every change.
#include "tools/service/lab_service.hpp"

#include "tools/service/service_internal.hpp"

namespace platehand::app {

void LabService::place_plate_where_custody_says() {
  // A new session (start, reload, reset) begins where custody says the plate is, not where
  // the lab file stores it: rebuilding the controller moved no plate. The simulated world
  // is rebuilt with the session, so it is told too; platehand hil's world keeps its own.
  // An operator's custody resolution lands here too (on the controller thread).
  const std::string at = journal_->state().plate_at;
  // A batch's plate the journal has in R2 (a batch stopped between its pick and place).
  // The simulated world gets it back when the batch resumes (run_batch puts its plates);
  // platehand hil's world and the real cell hold it already, and the gripper must agree.
  if (!journal_->state().batch_plate_in_r2().empty() && !session_->has_world()) {
    session_->adopt_custody("R2");
  } else if (lab_.has_instrument(at)) {
    if (session_->has_world()) session_->remove_plate();
    session_->put_plate_in(at);
  } else if (at == "R2" && session_->has_world()) {
    session_->remove_plate();
    session_->give_plate_to_r2();
  } else if (at == "none" && session_->has_world()) {
    session_->remove_plate();
  } else if (at == "R2" || at == "none") {
    session_->adopt_custody(at);  // platehand hil's world or the real cell: nothing moves
  }
  // R2's gripper was left as it is; it must agree with the custody before anything moves.
  const std::string mismatch = session_->check_custody();
  {
    const std::lock_guard lock(mismatch_mutex_);
    gripper_mismatch_ = mismatch;
  }
  if (!mismatch.empty()) {
    log(LogLevel::kError, "custody and R2's gripper disagree, nothing will move: " + mismatch +
                              " (remove or hand over the plate, then POST /api/v1/custody/resolve)");
    events_.publish("custody", {{"plate_at", at}, {"mismatch", mismatch}});
  }
}

std::string LabService::gripper_mismatch() const {
  const std::lock_guard lock(mismatch_mutex_);
  return gripper_mismatch_;
}

std::string LabService::starting_plate_location() const {
  const std::string& believed = journal_->state().plate_at;
  if (!believed.empty()) return believed;
  return lab_.storage() ? lab_.storage()->name : "none";
}

std::string LabService::custody_conflict(const std::vector<config::ProtocolStep>& steps) const {
  if (std::string m = gripper_mismatch(); !m.empty()) return "custody and R2's gripper disagree: " + m;
  std::string at = starting_plate_location();
  const std::string storage = lab_.storage() ? lab_.storage()->name : std::string();
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const auto& step = steps[k];
    const std::string inst = lab_.station(step.station).instrument;
    const std::string where = "protocol[" + std::to_string(k) + "] (" + step.station + " " + config::to_string(step.action) + ")";
    switch (step.action) {
      case config::StepAction::kPick:
        // A pick from storage takes a fresh plate once the last one was discarded.
        if (at != inst && !(inst == storage && at == "none"))
          return where + " picks from " + inst + " but the plate is believed " + (at == "none" ? "gone (discarded)" : "at " + at);
        at = "R2";
        break;
      case config::StepAction::kPlace:
        if (at != "R2") return where + " places at " + inst + " but R2 is believed to hold no plate (it is " +
                               (at == "none" ? "gone" : "at " + at) + ")";
        at = lab_.instrument(inst).kind == config::InstrumentKind::kDiscard ? "none" : inst;
        break;
      case config::StepAction::kRun:
        if (at != inst) return where + " runs " + inst + " without the plate in it (it is believed at " + at + ")";
        break;
    }
  }
  return {};
}

void LabService::journal(CustodyRecord r) {
  const std::lock_guard lock(mutex_);
  journal_locked(std::move(r));
}

void LabService::journal_locked(CustodyRecord r) {
  journal_->append(std::move(r));  // fsync'ed before the controller moves again
  events_.publish("custody", {{"plate_at", journal_->state().plate_at}, {"event", journal_->state().last_event}});
}

void LabService::journal_step(Job& job, const StepRecord& rec) {
  refresh_base_facts(rec.station);
  CustodyRecord r;
  r.job = job.id;
  r.at = rec.instrument;
  r.outcome = fsm::executor::to_string(rec.outcome);
  r.score = rec.score;
  const bool holding = session_->plate_in_gripper();
  if (rec.action == config::StepAction::kPick) {
    r.event = holding ? "picked" : "parked";
    if (holding) {
      r.plate_at = "R2";
    } else {
      const std::lock_guard lock(mutex_);
      r.plate_at = starting_plate_location();
    }
    if (!holding) r.detail = rec.error;
  } else if (rec.action == config::StepAction::kPlace) {
    if (holding) {
      r.event = "held_in_r2";
      r.plate_at = "R2";
      r.detail = rec.error;
    } else {
      r.event = "placed";
      r.plate_at = lab_.instrument(rec.instrument).kind == config::InstrumentKind::kDiscard ? "none" : rec.instrument;
    }
  } else {
    return;  // a run does not move the plate
  }
  journal(r);
  if (!rec.ok) {
    CustodyRecord parked;
    parked.job = job.id;
    parked.event = "parked";
    parked.detail = rec.error.empty() ? std::string(fsm::executor::to_string(rec.outcome)) : rec.error;
    const std::lock_guard lock(mutex_);
    parked.plate_at = journal_->state().plate_at;
    journal_locked(parked);
  }
}

void LabService::journal_batch_step(Job& job, const StepRecord& rec) {
  refresh_base_facts(rec.station);
  if (rec.plate.empty()) return;
  if (rec.action == config::StepAction::kRun) {  // moves no plate; a resumed batch must know it started
    if (!rec.ok) return;
    const std::lock_guard lock(mutex_);
    const auto it = journal_->state().plates.find(rec.plate);
    if (it == journal_->state().plates.end()) return;
    CustodyRecord r;
    r.job = job.id;
    r.plate = rec.plate;
    r.event = "run_started";
    r.at = rec.instrument;
    r.plate_at = it->second.at;
    r.stage = it->second.stage;
    journal_locked(r);
    return;
  }
  // Where the controller's custody has the plate now (it moved it only as far as it sensed).
  const fsm::executor::PlateCustody* c = nullptr;
  for (const auto& k : session_->custody())
    if (k.id == rec.plate) c = &k;
  if (!c) return;
  CustodyRecord r;
  r.job = job.id;
  r.plate = rec.plate;
  r.at = rec.instrument;
  r.outcome = fsm::executor::to_string(rec.outcome);
  r.score = rec.score;
  r.detail = rec.error;
  int stage = 0;
  std::vector<std::string> workflow;
  for (const auto& p : job.batch->plates)
    if (p.id == rec.plate) workflow = p.workflow;
  {
    const std::lock_guard lock(mutex_);
    const auto it = journal_->state().plates.find(rec.plate);
    if (it != journal_->state().plates.end()) stage = it->second.stage;
  }
  if (c->held()) {
    r.plate_at = "R2";
    r.event = rec.action == config::StepAction::kPick ? "picked" : "held_in_r2";
  } else {
    const bool store = lab_.instrument(c->instrument).kind != config::InstrumentKind::kProcessor;
    r.plate_at = store ? c->instrument + "[" + std::to_string(c->position) + "]" : c->instrument;
    r.event = rec.action == config::StepAction::kPick ? "parked" : "placed";
    // Its stage: the next station of its workflow at that instrument.
    for (std::size_t k = static_cast<std::size_t>(stage); k < workflow.size(); ++k)
      if (lab_.station(workflow[k]).instrument == c->instrument) {
        stage = static_cast<int>(k);
        break;
      }
  }
  r.stage = stage;
  journal(r);
}

ApiAnswer LabService::resolve_custody(const std::string& text) {
  nlohmann::json body;
  try {
    body = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    return api_error(400, "bad_json", "the body is not valid JSON");
  }
  if (!body.is_object() || !body.contains("plate_at") || !body["plate_at"].is_string())
    return api_error(400, "bad_request", "give {\"plate_at\": an instrument, \"R2\" or \"none\"}", "plate_at");
  const std::string at = body["plate_at"].get<std::string>();
  const std::lock_guard lock(mutex_);
  if (at != "R2" && at != "none" && !lab_.has_instrument(at)) return api_error(400, "bad_request", "unknown place '" + at + "'", "plate_at");
  if (current_) return api_error(409, "busy", "a job is running");
  CustodyRecord r;
  r.event = "resolved";
  r.plate_at = at;
  r.detail = "operator";
  if (!journal_->state().open_job.empty()) {
    CustodyRecord closed;
    closed.job = journal_->state().open_job;
    closed.event = "job_finished";
    closed.plate_at = at;
    closed.outcome = "interrupted";
    closed.detail = "closed by the operator's custody resolution";
    journal_locked(closed);
  }
  journal_locked(r);
  // A batch's plate custody had in R2: the operator's word about R2 covers it too.
  std::vector<std::pair<std::string, int>> held;
  for (const auto& [plate, place] : journal_->state().plates)
    if (place.at == "R2" && at != "R2") held.emplace_back(plate, place.stage);
  for (const auto& [plate, stage] : held) {
    CustodyRecord gone;
    gone.event = "resolved";
    gone.plate = plate;
    gone.stage = stage;
    gone.plate_at = "none";
    gone.detail = "operator: R2 holds no plate";
    journal_locked(gone);
  }
  custody_resolved_ = true;  // the controller thread tells the session before the next job
  work_.notify_all();
  return {200, {{"plate_at", at}}};
}

}  // namespace platehand::app
