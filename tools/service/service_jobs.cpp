// LabService's job API: a submitted job's JSON checked field by field, the queue, resume
// and abort, and the job history kept in the state dir.
#include "tools/service/lab_service.hpp"

#include <filesystem>
#include <fstream>

#include "tools/session/records_json.hpp"
#include "tools/service/service_internal.hpp"

namespace platehand::app {

namespace {
// A batch in the job history: every plate with its workflow, slot and how far it got.
nlohmann::json batch_to_json(const config::BatchConfig& b) {
  nlohmann::json plates = nlohmann::json::array();
  for (const auto& p : b.plates)
    plates.push_back({{"id", p.id}, {"workflow", p.workflow}, {"slot", p.slot}, {"stage", p.stage}, {"in_r2", p.in_r2},
                      {"needs_run", p.needs_run}});
  return {{"plates", plates}};
}

std::optional<config::BatchConfig> batch_from_json(const nlohmann::json& j, const config::LabConfig& lab) {
  if (!j.is_object() || !j.contains("plates") || !j["plates"].is_array()) return std::nullopt;
  config::BatchConfig b;
  b.source = "jobs.json";
  for (const auto& pj : j["plates"]) {
    if (!pj.is_object() || !pj.contains("id") || !pj["id"].is_string() || !pj.contains("workflow") || !pj["workflow"].is_array())
      return std::nullopt;
    config::BatchPlateConfig p;
    p.id = pj["id"].get<std::string>();
    for (const auto& w : pj["workflow"]) {
      if (!w.is_string()) return std::nullopt;
      p.workflow.push_back(w.get<std::string>());
    }
    p.slot = pj.value("slot", -1);
    p.stage = pj.value("stage", 0);
    p.in_r2 = pj.value("in_r2", false);
    p.needs_run = pj.value("needs_run", false);
    b.plates.push_back(std::move(p));
  }
  try {
    config::check_batch(b, lab);
  } catch (const config::ConfigError&) {
    return std::nullopt;  // a lab that changed under it: the batch is not resumable
  }
  return b;
}
}  // namespace

const char* to_string(JobState s) noexcept {
  switch (s) {
    case JobState::kQueued: return "queued";
    case JobState::kRunning: return "running";
    case JobState::kDone: return "done";
    case JobState::kFailed: return "failed";
    case JobState::kAborted: return "aborted";
    case JobState::kInterrupted: return "interrupted";
  }
  return "failed";
}

bool parse_job_state(const std::string& text, JobState& out) noexcept {
  for (const JobState s : {JobState::kQueued, JobState::kRunning, JobState::kDone, JobState::kFailed, JobState::kAborted,
                           JobState::kInterrupted})
    if (text == to_string(s)) {
      out = s;
      return true;
    }
  return false;
}

void LabService::load_jobs() {
  const std::filesystem::path file = options_.state_dir / "jobs.json";
  std::ifstream in(file);
  if (!in) return;
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object() || !j.contains("jobs") || !j["jobs"].is_array()) {
    log(LogLevel::kWarning, file.string() + ": not a job history; starting a new one");
    return;
  }
  next_job_ = std::max<std::uint64_t>(next_job_, j.value("next_job", std::uint64_t{1}));
  for (const auto& jj : j["jobs"]) {
    if (!jj.is_object() || !jj.contains("id") || !jj["id"].is_string()) continue;
    auto job = std::make_shared<Job>();
    job->id = jj["id"].get<std::string>();
    if (!parse_job_state(jj.value("state", "failed"), job->state)) job->state = JobState::kFailed;
    job->protocol_name = jj.value("protocol", "custom");
    job->runs = jj.value("runs_requested", 1);
    (void)fsm::parse_strategy(jj.value("strategy", "CV+TF").c_str(), job->strategy);
    job->failure = jj.value("failure", "");
    job->submitted_unix = jj.value("submitted_unix", 0.0);
    job->started_unix = jj.value("started_unix", 0.0);
    job->finished_unix = jj.value("finished_unix", 0.0);
    bool steps_ok = true;
    if (jj.contains("steps") && jj["steps"].is_array())
      for (const auto& st : jj["steps"]) {
        config::ProtocolStep ps;
        ps.station = st.value("station", "");
        const std::string action = st.value("action", "");
        if (!config::parse_step_action(action, ps.action)) steps_ok = false;
        job->steps.push_back(ps);
      }
    if (!steps_ok) continue;
    if (jj.contains("batch")) {
      job->batch = batch_from_json(jj["batch"], lab_);
      if (!job->batch) continue;
      if (jj.value("schedule", "dispatch") == "sequential") job->policy = fsm::scheduler::Policy::kSequential;
      if (jj.contains("batch_steps") && jj["batch_steps"].is_array()) {
        fsm::batch::BatchRecord rec;
        for (const auto& st : jj["batch_steps"]) rec.steps.push_back(step_from_json(st));
        rec.completed = job->state == JobState::kDone;
        job->batch_record = std::move(rec);
      }
    }
    if (jj.contains("runs") && jj["runs"].is_array())
      for (const auto& rj : jj["runs"]) {
        RunRecord r;
        r.index = rj.value("index", 1) - 1;
        r.completed = rj.value("completed", false);
        r.sim_time_s = rj.value("sim_time_s", 0.0);
        r.failure = rj.value("failure", "");
        if (rj.contains("steps") && rj["steps"].is_array())
          for (const auto& st : rj["steps"]) r.steps.push_back(step_from_json(st));
        job->records.push_back(r);
      }
    // A job this service never finished: the stop (or a crash) interrupted it, or it
    // never started.
    if (job->state == JobState::kRunning) {
      job->state = JobState::kInterrupted;
      if (job->failure.empty()) job->failure = "the service stopped during it";
    } else if (job->state == JobState::kQueued) {
      job->state = JobState::kAborted;
      job->failure = "the service stopped before it started";
    }
    if (const auto n = job->id.rfind('-'); n != std::string::npos)
      next_job_ = std::max<std::uint64_t>(next_job_, std::strtoull(job->id.c_str() + n + 1, nullptr, 10) + 1);
    job_order_.push_back(job->id);
    jobs_[job->id] = job;
  }
  const std::string interrupted = interrupted_job_locked();
  log(LogLevel::kInfo, "job history: " + std::to_string(job_order_.size()) + " job(s) from " + file.string() +
                           (interrupted.empty() ? "" : "; " + interrupted + " was interrupted: `ctl resume " + interrupted + "` goes on with it"));
}

void LabService::persist_jobs_locked() {
  nlohmann::json list = nlohmann::json::array();
  const std::size_t first = job_order_.size() > kJobsKept ? job_order_.size() - kJobsKept : 0;
  for (std::size_t i = first; i < job_order_.size(); ++i) list.push_back(job_json(*jobs_.at(job_order_[i])));
  const nlohmann::json j = {{"next_job", next_job_}, {"jobs", list}};
  const std::filesystem::path file = options_.state_dir / "jobs.json", tmp = options_.state_dir / "jobs.json.tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << j.dump() << "\n";
    out.flush();
    if (!out) {
      log(LogLevel::kWarning, "could not write " + tmp.string() + ": the job history is not kept");
      return;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) log(LogLevel::kWarning, "could not replace " + file.string() + ": " + ec.message());
}

std::string LabService::interrupted_job_locked() const {
  // The journal's open job, unless it is the one running now; else the newest job, if a
  // stop interrupted it (a later job, or its resumption, supersedes it).
  const std::string& open = journal_->state().open_job;
  if (!open.empty() && !(current_ && current_->id == open)) return open;
  if (!job_order_.empty()) {
    const Job& last = *jobs_.at(job_order_.back());
    if (last.state == JobState::kInterrupted) return last.id;
  }
  return {};
}

LabService::~LabService() { stop(0); }

ApiAnswer LabService::submit(const std::string& text) {
  nlohmann::json body;
  try {
    body = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    return api_error(400, "bad_json", "the body is not valid JSON");
  }
  auto bad = [](const std::string& field, const std::string& message) {
    ApiAnswer a = api_error(400, "bad_request", message);
    a.body["error"]["field"] = field;  // always named, empty for the body as a whole
    return a;
  };
  if (!body.is_object()) return bad("", "the body must be a JSON object");
  for (const auto& [key, value] : body.items())
    if (key != "protocol" && key != "runs" && key != "strategy" && key != "batch" && key != "schedule")
      return bad(key, "unknown field (allowed: protocol, runs, strategy, batch, schedule)");
  if (body.contains("batch") && (body.contains("protocol") || body.contains("runs")))
    return bad("batch", "a batch names its plates' workflows: give it without protocol and runs");
  if (body.contains("schedule") && !body.contains("batch")) return bad("schedule", "only with a batch");
  auto job = std::make_shared<Job>();
  {
    const std::lock_guard lock(mutex_);
    if (body.contains("batch")) {
      try {
        job->batch = config::batch_config_from_json_text(body["batch"].dump(), "batch", lab_);
      } catch (const config::ConfigError& e) {
        return bad(e.key().empty() ? "batch" : "batch." + e.key(), e.reason());
      }
      const nlohmann::json schedule = body.value("schedule", nlohmann::json("dispatch"));
      if (!schedule.is_string() || (schedule.get<std::string>() != "dispatch" && schedule.get<std::string>() != "sequential"))
        return bad("schedule", "must be dispatch or sequential");
      job->policy = schedule.get<std::string>() == "sequential" ? fsm::scheduler::Policy::kSequential : fsm::scheduler::Policy::kDispatch;
      job->protocol_name = "batch";
      // By the journal (the controller thread owns the session): R2 must be empty.
      std::string held = journal_->state().plate_at == "R2" ? std::string("the plate") : std::string();
      if (const std::string plate = journal_->state().batch_plate_in_r2(); !plate.empty()) held = "plate " + plate;
      if (!held.empty())
        return api_error(409, "custody_conflict", "R2 holds " + held + ": a batch starts with R2 empty (resume the batch it belongs to, "
                                                  "or POST /api/v1/custody/resolve)");
    }
    const nlohmann::json protocol = body.value("protocol", nlohmann::json("cmc"));
    if (job->batch) {
      // its plates and workflows are the batch's
    } else if (protocol.is_string()) {
      if (protocol.get<std::string>() != "cmc") return bad("protocol", "must be \"cmc\" (the lab's protocol) or a list of steps");
      job->steps = lab_.protocol;
      job->protocol_name = "cmc";
    } else if (protocol.is_array()) {
      if (protocol.empty()) return bad("protocol", "needs at least one step");
      for (std::size_t k = 0; k < protocol.size(); ++k) {
        const std::string field = "protocol[" + std::to_string(k) + "]";
        const auto& s = protocol[k];
        if (!s.is_object() || !s.contains("station") || !s.contains("action") || !s["station"].is_string() ||
            !s["action"].is_string())
          return bad(field, "each step is {\"station\": NAME, \"action\": \"pick\"|\"place\"|\"run\"}");
        config::ProtocolStep step;
        step.station = s["station"].get<std::string>();
        bool known = false;
        for (const auto& st : lab_.stations) known = known || st.name == step.station;
        if (!known) return bad(field + ".station", "unknown station '" + step.station + "'");
        const std::string a = s["action"].get<std::string>();
        if (!config::parse_step_action(a, step.action)) return bad(field + ".action", "must be pick, place or run, got '" + a + "'");
        job->steps.push_back(step);
      }
      job->protocol_name = "custom";
    } else {
      return bad("protocol", "must be \"cmc\" or a list of steps");
    }
    const nlohmann::json runs = body.value("runs", nlohmann::json(1));
    if (!runs.is_number_integer() || runs.get<long>() < 1 || runs.get<long>() > 100) return bad("runs", "must be an integer 1..100");
    job->runs = runs.get<int>();
    const nlohmann::json strategy = body.value("strategy", nlohmann::json("CV+TF"));
    if (!strategy.is_string() || !fsm::parse_strategy(strategy.get<std::string>().c_str(), job->strategy))
      return bad("strategy", "must be VL, CV or CV+TF");
    if (stop_requested_.load()) return api_error(503, "stopping", "the service is stopping");
    if (!fault_acknowledged_)
      return api_error(409, "faulted", "a fault is not acknowledged: " + fault_cause_ +
                                                                   " (POST /api/v1/fault/ack)");
    if (queue_.size() >= options_.queue_capacity)
      return api_error(429, "queue_full", "the queue holds " + std::to_string(queue_.size()) +
                                                                      " jobs, its limit");
    // Custody: the first run must start where the plate is believed to be (later runs
    // start from a fresh plate in storage, as `run --runs N` does).
    if (queue_.empty() && !current_ && !job->batch) {
      const std::string conflict = custody_conflict(job->steps);
      if (!conflict.empty()) {
        const auto& cs = journal_->state();
        return api_error(409, "custody_conflict",
                         conflict + (cs.open_job.empty() ? "" : "; job " + cs.open_job + " was interrupted") +
                             "; if the plate is elsewhere, tell the service with POST /api/v1/custody/resolve");
      }
    }
    enqueue_locked(job);
    persist_jobs_locked();
  }
  work_.notify_all();
  events_.publish("job", {{"id", job->id}, {"state", to_string(JobState::kQueued)}});
  return {202, {{"id", job->id}, {"state", to_string(JobState::kQueued)}, {"href", "/api/v1/jobs/" + job->id}}};
}

void LabService::enqueue_locked(const std::shared_ptr<Job>& job) {
  job->id = "job-" + std::to_string(next_job_++);
  job->submitted_unix = unix_now();
  jobs_[job->id] = job;
  job_order_.push_back(job->id);
  queue_.push_back(job);
}

nlohmann::json LabService::job_json(const Job& job) const {
  nlohmann::json runs = nlohmann::json::array();
  for (const RunRecord& r : job.records) {
    nlohmann::json steps = nlohmann::json::array();
    for (const auto& s : r.steps) steps.push_back(step_json(s));
    nlohmann::json run = {{"index", r.index + 1}, {"completed", r.completed}, {"sim_time_s", r.sim_time_s}, {"steps", steps}};
    if (!r.failure.empty()) run["failure"] = r.failure;
    runs.push_back(run);
  }
  if (!job.current_steps.empty()) {  // the run under way, as far as it got
    nlohmann::json steps = nlohmann::json::array();
    for (const auto& s : job.current_steps) steps.push_back(step_json(s));
    runs.push_back({{"index", static_cast<int>(job.records.size()) + 1}, {"completed", false}, {"in_progress", true},
                    {"sim_time_s", 0.0}, {"steps", steps}});
  }
  nlohmann::json protocol = nlohmann::json::array();
  for (const auto& s : job.steps) protocol.push_back({{"station", s.station}, {"action", config::to_string(s.action)}});
  nlohmann::json j = {{"id", job.id}, {"state", to_string(job.state)}, {"protocol", job.protocol_name}, {"steps", protocol},
                      {"runs_requested", job.runs}, {"strategy", fsm::to_string(job.strategy)}, {"runs", runs},
                      {"submitted_unix", job.submitted_unix}};
  if (job.batch) {
    j["batch"] = batch_to_json(*job.batch);
    j["schedule"] = fsm::scheduler::to_string(job.policy);
    j["plates"] = batch_json_locked(job);
    if (job.batch_record) {
      nlohmann::json steps = nlohmann::json::array();
      for (const auto& s : job.batch_record->steps) steps.push_back(step_json(s));
      j["batch_steps"] = steps;
      if (job.batch_record->end_s > job.batch_record->start_s) {
        j["makespan_s"] = job.batch_record->makespan_s();
        j["plates_per_hour"] = job.batch_record->plates_per_hour();
      }
    } else if (!job.current_steps.empty()) {
      nlohmann::json steps = nlohmann::json::array();
      for (const auto& s : job.current_steps) steps.push_back(step_json(s));
      j["batch_steps"] = steps;
    }
  }
  if (job.started_unix > 0) j["started_unix"] = job.started_unix;
  if (job.finished_unix > 0) j["finished_unix"] = job.finished_unix;
  if (!job.failure.empty()) j["failure"] = job.failure;
  return j;
}

ApiAnswer LabService::job(const std::string& id) {
  const std::lock_guard lock(mutex_);
  const auto it = jobs_.find(id);
  if (it == jobs_.end()) return api_error(404, "not_found", "no job '" + id + "'");
  return {200, job_json(*it->second)};
}

ApiAnswer LabService::abort_job(const std::string& id) {
  const std::lock_guard lock(mutex_);
  const auto it = jobs_.find(id);
  if (it == jobs_.end()) return api_error(404, "not_found", "no job '" + id + "'");
  Job& job = *it->second;
  if (job.state == JobState::kQueued) {
    std::erase_if(queue_, [&](const auto& q) { return q->id == id; });
    job.state = JobState::kAborted;
    job.failure = "aborted before it started";
    persist_jobs_locked();
    return {200, {{"id", id}, {"state", to_string(job.state)}}};
  }
  if (job.state == JobState::kRunning) {
    // The executor ends the motion under way and parks R1; R2 keeps the plate.
    job.abort.store(fsm::executor::StationExecutor::kStopByOperator);
    return {202, {{"id", id}, {"state", "aborting"}}};
  }
  return api_error(409, "finished", "job '" + id + "' already ended: " + to_string(job.state));
}

ApiAnswer LabService::resume_job(const std::string& id) {
  std::shared_ptr<Job> resumed;
  {
    const std::lock_guard lock(mutex_);
    const auto it = jobs_.find(id);
    if (it == jobs_.end()) return api_error(404, "not_found", "no job '" + id + "'");
    const Job& old = *it->second;
    if (old.state != JobState::kFailed && old.state != JobState::kAborted && old.state != JobState::kInterrupted)
      return api_error(409, "not_resumable", "job '" + id + "' is " + to_string(old.state) +
                                                                          "; only failed, aborted or interrupted jobs resume");
    if (!fault_acknowledged_)
      return api_error(409, "faulted", "acknowledge the fault first: " + fault_cause_);
    if (queue_.size() >= options_.queue_capacity)
      return api_error(429, "queue_full", "the queue is full");
    if (old.batch) {
      auto job = std::make_shared<Job>();
      job->protocol_name = "resume of " + id;
      job->strategy = old.strategy;
      job->policy = old.policy;
      try {
        job->batch = batch_left_locked(old);
      } catch (const config::ConfigError& e) {
        return api_error(409, "not_resumable", std::string("what job '") + id + "' left cannot run: " + e.what());
      }
      bool left = false;
      for (const auto& p : job->batch->plates) left = left || p.stage + 1 < static_cast<int>(p.workflow.size());
      if (!left) return api_error(409, "nothing_left", "job '" + id + "' left nothing undone");
      enqueue_locked(job);
      resumed = job;
      persist_jobs_locked();
    }
  }
  if (resumed) {
    work_.notify_all();
    events_.publish("job", {{"id", resumed->id}, {"state", to_string(JobState::kQueued)}, {"resumes", id}});
    log(LogLevel::kInfo, "batch job " + id + " resumed as " + resumed->id);
    return {202, {{"id", resumed->id}, {"state", to_string(JobState::kQueued)}, {"resumes", id}, {"href", "/api/v1/jobs/" + resumed->id}}};
  }
  {
    const std::lock_guard lock(mutex_);
    const Job& old = *jobs_.at(id);
    // What is left: the last run from its failed (or next) step, then the runs not started.
    std::size_t done_steps = 0;
    if (!old.records.empty()) {
      const RunRecord& last = old.records.back();
      for (const auto& s : last.steps) done_steps += s.ok ? 1 : 0;
    }
    auto job = std::make_shared<Job>();
    job->protocol_name = "resume of " + id;
    job->strategy = old.strategy;
    job->steps.assign(old.steps.begin() + static_cast<long>(std::min(done_steps, old.steps.size())), old.steps.end());
    const int runs_left = old.runs - static_cast<int>(old.records.size());
    if (job->steps.empty() && runs_left <= 0)
      return api_error(409, "nothing_left", "job '" + id + "' left nothing undone");
    if (!job->steps.empty() && !current_ && queue_.empty()) {
      const std::string conflict = custody_conflict(job->steps);
      if (!conflict.empty())
        return api_error(409, "custody_conflict", conflict + "; resolve the custody first (POST /api/v1/custody/resolve)");
    }
    const bool partial_run = !job->steps.empty();
    if (!partial_run) {  // the last run had finished: the remaining runs only
      job->steps = old.steps;
      job->runs = runs_left;
    } else {
      // The rest of the interrupted run as one job, then the runs not started as another.
      job->runs = 1;
      if (runs_left > 0 && queue_.size() + 2 > options_.queue_capacity)
        return api_error(429, "queue_full", "resuming needs two queue places");
    }
    enqueue_locked(job);
    resumed = job;
    if (partial_run && runs_left > 0) {
      auto rest = std::make_shared<Job>();
      rest->protocol_name = "resume of " + id;
      rest->strategy = old.strategy;
      rest->steps = old.steps;
      rest->runs = runs_left;
      enqueue_locked(rest);
    }
    persist_jobs_locked();
  }
  work_.notify_all();
  events_.publish("job", {{"id", resumed->id}, {"state", to_string(JobState::kQueued)}, {"resumes", id}});
  log(LogLevel::kInfo, "job " + id + " resumed as " + resumed->id + " (" + std::to_string(resumed->steps.size()) + " steps)");
  return {202, {{"id", resumed->id}, {"state", to_string(JobState::kQueued)}, {"resumes", id}, {"href", "/api/v1/jobs/" + resumed->id}}};
}

config::BatchConfig LabService::batch_left_locked(const Job& job) const {
  config::BatchConfig left;
  left.source = "the journal";
  const auto& places = journal_->state().plates;
  for (const auto& p : job.batch->plates) {
    config::BatchPlateConfig q = p;
    const auto it = places.find(p.id);
    if (it != places.end()) {
      q.stage = it->second.stage;
      q.in_r2 = it->second.at == "R2";
      q.needs_run = !q.in_r2 && !it->second.ran && q.stage > 0 && q.stage + 1 < static_cast<int>(q.workflow.size()) &&
                    lab_.instrument(lab_.station(q.workflow[static_cast<std::size_t>(q.stage)]).instrument).kind ==
                        config::InstrumentKind::kProcessor;
      q.slot = -1;
      if (const auto open = it->second.at.find('['); !q.in_r2 && open != std::string::npos)
        q.slot = std::atoi(it->second.at.c_str() + open + 1);
    }
    left.plates.push_back(std::move(q));
  }
  config::check_batch(left, lab_);
  return left;
}

nlohmann::json LabService::batch_json_locked(const Job& job) const {
  nlohmann::json out = nlohmann::json::array();
  const auto& places = journal_->state().plates;
  for (const auto& p : job.batch->plates) {
    std::string at;
    int stage = p.stage;
    if (const auto it = places.find(p.id); it != places.end() && job.state != JobState::kQueued) {
      at = it->second.at;
      stage = it->second.stage;
    }
    const bool done = stage + 1 == static_cast<int>(p.workflow.size()) && at != "R2" && !at.empty();
    nlohmann::json j = {{"id", p.id}, {"at", at.empty() ? nlohmann::json(nullptr) : nlohmann::json(at)}, {"stage", stage},
                        {"workflow", p.workflow}, {"done", done}};
    if (!done && stage + 1 < static_cast<int>(p.workflow.size())) j["next"] = p.workflow[static_cast<std::size_t>(stage) + 1];
    out.push_back(j);
  }
  return out;
}

}  // namespace platehand::app
