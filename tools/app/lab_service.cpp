#include "tools/app/lab_service.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "fsm/station_fsm.hpp"
#include "tools/app/driver_registry.hpp"
#include "tools/app/prometheus_text.hpp"
#include "tools/app/records_json.hpp"

namespace platehand::app {

namespace {

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// An API refusal: the HTTP status and {"error": {code, message[, field]}}.
ApiAnswer api_error(int status, const std::string& code, const std::string& message, const std::string& field = {}) {
  nlohmann::json e = {{"code", code}, {"message", message}};
  if (!field.empty()) e["field"] = field;
  return {status, {{"error", e}}};
}

std::string label_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\\' || c == '"') out.push_back('\\');
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace

const char* to_string(ServiceState s) noexcept {
  switch (s) {
    case ServiceState::kStarting: return "starting";
    case ServiceState::kIdle: return "idle";
    case ServiceState::kRunning: return "running";
    case ServiceState::kFaulted: return "faulted";
    case ServiceState::kStopping: return "stopping";
    case ServiceState::kStopped: return "stopped";
  }
  return "?";
}

// --- events ---------------------------------------------------------------------------

std::shared_ptr<EventBus::Subscriber> EventBus::subscribe() {
  auto s = std::make_shared<Subscriber>();
  const std::lock_guard lock(mutex_);
  subscribers_.push_back(s);
  return s;
}

void EventBus::unsubscribe(const std::shared_ptr<Subscriber>& s) {
  const std::lock_guard lock(mutex_);
  std::erase(subscribers_, s);
}

void EventBus::publish(const std::string& type, const nlohmann::json& data) {
  const std::string text = "event: " + type + "\ndata: " + data.dump() + "\n\n";
  const std::lock_guard lock(mutex_);
  for (const auto& s : subscribers_) {
    {
      const std::lock_guard sl(s->mutex);
      s->queue.push_back(text);
      while (s->queue.size() > 1000) s->queue.pop_front();  // a slow reader loses the oldest
    }
    s->ready.notify_all();
  }
}

void EventBus::close_all() {
  const std::lock_guard lock(mutex_);
  for (const auto& s : subscribers_) {
    {
      const std::lock_guard sl(s->mutex);
      s->closed = true;
    }
    s->ready.notify_all();
  }
}

// --- service --------------------------------------------------------------------------

LabService::LabService(config::RobotConfig robot, config::LabConfig lab, ServiceOptions options)
    : robot_(std::move(robot)), lab_(std::move(lab)), options_(std::move(options)) {
  journal_ = std::make_unique<CustodyJournal>(options_.state_dir / "custody.journal");
  if (!journal_->state().warning.empty()) log(LogLevel::kWarning, "custody journal: " + journal_->state().warning);
  if (!journal_->state().open_job.empty())
    log(LogLevel::kWarning, "job " + journal_->state().open_job + " was interrupted (the service stopped during it); "
                                "the plate is believed " + (journal_->state().plate_at.empty() ? "in storage" : "at " + journal_->state().plate_at));
  load_jobs();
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
    job->state = jj.value("state", "failed");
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
        if (action == "pick") ps.action = config::StepAction::kPick;
        else if (action == "place") ps.action = config::StepAction::kPlace;
        else if (action == "run") ps.action = config::StepAction::kRun;
        else steps_ok = false;
        job->steps.push_back(ps);
      }
    if (!steps_ok) continue;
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
    if (job->state == "running") {
      job->state = "interrupted";
      if (job->failure.empty()) job->failure = "the service stopped during it";
    } else if (job->state == "queued") {
      job->state = "aborted";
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
    if (last.state == "interrupted") return last.id;
  }
  return {};
}

LabService::~LabService() { stop(0); }

void LabService::log(LogLevel level, const std::string& line) {
  if (options_.log) options_.log(level, line);
}

void LabService::set_state(ServiceState s) {
  state_.store(s);
  events_.publish("state", {{"state", to_string(s)}});
}

void LabService::build_session() {
  session_ = std::make_unique<LabSession>(robot_, lab_, options_.seed, fsm::Strategy::kCvTf);
  session_built_ = std::chrono::steady_clock::now();
  place_plate_where_custody_says();
}

void LabService::place_plate_where_custody_says() {
  // A new session (start, reload, reset) begins where custody says the plate is, not where
  // the lab file stores it: rebuilding the controller moved no plate. The simulated world
  // is rebuilt with the session, so it is told too; platehand hil's world keeps its own.
  // An operator's custody resolution lands here too (on the controller thread).
  const std::string at = journal_->state().plate_at;
  if (lab_.has_instrument(at)) {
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

void LabService::start() {
  started_unix_ = unix_now();
  build_session();
  set_state(ServiceState::kIdle);
  controller_ = std::thread([this] { controller_main(); });
}

void LabService::stop(int signal_number) {
  if (!controller_.joinable()) return;
  stop_signal_.store(signal_number);
  set_state(ServiceState::kStopping);
  {
    const std::lock_guard lock(mutex_);
    stop_requested_.store(true);
    if (current_) current_->abort.store(signal_number ? signal_number : 15);
    for (auto& q : queue_) {
      q->state = "aborted";
      q->failure = "the service stopped before the job started";
    }
    queue_.clear();
  }
  work_.notify_all();
  controller_.join();
  if (!loop_stalled_.load() && session_ && session_->real_clock()) {
    // Under the real clock a stuck driver shows as a heartbeat that no longer moves.
    const std::uint64_t beat = session_->loop_thread().heartbeat();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (session_->loop_thread().heartbeat() == beat) loop_stalled_.store(true);
  }
  {
    const std::lock_guard monitor(monitor_mutex_);  // HTTP threads read the session's hand-offs
    if (loop_stalled_.load()) {
      // The RT thread is stuck in a driver: its session cannot be shut down cleanly.
      (void)session_.release();
    } else {
      session_.reset();
    }
  }
  set_state(ServiceState::kStopped);
  events_.close_all();
}

void LabService::request_reload() {
  {
    const std::lock_guard lock(mutex_);
    reload_requested_ = true;
  }
  work_.notify_all();
}

void LabService::do_reload() {
  try {
    config::RobotConfig robot = load_robot_config_checked(options_.robot_file);
    config::LabConfig lab = options_.lab_file.empty() ? config::default_lab_config() : config::load_lab_config(options_.lab_file);
    {
      // Between jobs; HTTP threads see either the old session or the new one, never a freed one.
      const std::lock_guard monitor(monitor_mutex_);
      const std::lock_guard lock(mutex_);
      session_.reset();
      robot_ = std::move(robot);
      lab_ = std::move(lab);
      build_session();
      reload_error_.clear();
    }
    log(LogLevel::kInfo, "configuration reloaded");
    events_.publish("reload", {{"ok", true}});
  } catch (const std::exception& e) {
    {
      const std::lock_guard lock(mutex_);
      reload_error_ = e.what();
    }
    const std::lock_guard monitor(monitor_mutex_);
    if (!session_) build_session();  // the old configuration stays
    log(LogLevel::kError, std::string("reload rejected, the old configuration is kept: ") + e.what());
    events_.publish("reload", {{"ok", false}, {"error", e.what()}});
  }
}

void LabService::controller_main() {
  const double tick_s = 0.010;
  while (!stop_requested_.load()) {
    std::shared_ptr<Job> job;
    bool reload = false, reset = false, resolved = false;
    {
      std::unique_lock lock(mutex_);
      resolved = custody_resolved_;
      custody_resolved_ = false;
      reload = reload_requested_;
      reload_requested_ = false;
      reset = reset_requested_ && !reload;
      reset_requested_ = false;
      if (!reload && !reset && !queue_.empty() && fault_acknowledged_) {
        job = queue_.front();
        queue_.pop_front();
        current_ = job;
      }
    }
    try {
      if (resolved) {  // before this iteration's job, reload or reset (which keep it)
        const std::lock_guard monitor(monitor_mutex_);  // in do_reload's order
        const std::lock_guard lock(mutex_);
        place_plate_where_custody_says();
      }
      if (reload) {
        do_reload();
        continue;
      }
      if (reset) {
        {
          const std::lock_guard monitor(monitor_mutex_);
          const std::lock_guard lock(mutex_);  // as in do_reload: the new session reads the custody
          session_.reset();  // every driver deactivated and shut down...
          build_session();   // ...then configured and activated again
        }
        log(LogLevel::kInfo, "reset: every driver brought down and up again");
        events_.publish("reset", {{"ok", true}});
        continue;
      }
      if (job) {
        set_state(ServiceState::kRunning);
        run_job(*job);
        bool acknowledged = true;
        {
          const std::lock_guard lock(mutex_);
          current_.reset();
          acknowledged = fault_acknowledged_;
        }
        set_state(acknowledged ? ServiceState::kIdle : ServiceState::kFaulted);
        continue;
      }
      if (options_.test_stall_rt_after_s >= 0 && !stall_rt_.load() &&
          unix_now() - started_unix_ > options_.test_stall_rt_after_s) {
        stall_rt_.store(true);
        log(LogLevel::kWarning, "test: R1's driver now blocks in read() (--test-stall-rt-after)");
        session_->block_r1_reads(true);
      }
      if (options_.test_drop_r1_egm_after_s >= 0 && !r1_egm_dropped_ &&
          unix_now() - started_unix_ > options_.test_drop_r1_egm_after_s) {
        r1_egm_dropped_ = true;
        log(LogLevel::kWarning, "test: R1's simulated EGM peer goes silent (--test-drop-r1-egm-after)");
        session_->faults().drop_r1_egm_ms = 1e9;
        session_->apply_fault_script();
      }
      // Idle: loop time passes (under the virtual clock paced to the wall clock), so the
      // heartbeat advances and the watchdog can tell a live loop from a stuck one.
      session_->idle(tick_s);
      // Idle devices are watched too: the base's link (its driver polls when quiet) and
      // every stream; a faulted device faults the service (the watchdog has stopped).
      {
        const hal::BaseHealth bh = session_->base_health();
        const hal::LinkHealth ch = session_->camera_health();
        auto ih = session_->instrument_health();
        const std::lock_guard lock(mismatch_mutex_);
        base_health_ = bh;
        camera_health_ = ch;
        instrument_health_ = std::move(ih);
      }
      if (std::chrono::steady_clock::now() - session_built_ > std::chrono::seconds(2)) {
        const std::string cause = current_device_fault();
        bool raised = false;
        if (!cause.empty()) {
          const std::lock_guard lock(mutex_);
          if (fault_acknowledged_) {
            fault_cause_ = "device fault while idle: " + cause;
            fault_acknowledged_ = false;
            raised = true;
          }
        }
        if (raised) {
          log(LogLevel::kError, "device fault while idle: " + cause);
          events_.publish("fault", {{"cause", "device fault while idle: " + cause}});
          set_state(ServiceState::kFaulted);
        }
      }
      std::unique_lock lock(mutex_);
      work_.wait_for(lock, std::chrono::milliseconds(10), [&] {
        return stop_requested_.load() || reload_requested_ || reset_requested_ || custody_resolved_ ||
               (!queue_.empty() && fault_acknowledged_);
      });
    } catch (const rt::LoopStalled& e) {
      loop_stalled_.store(true);
      {
        const std::lock_guard lock(mutex_);
        fault_cause_ = e.what();
        fault_acknowledged_ = false;
      }
      log(LogLevel::kError, e.what());
      events_.publish("fault", {{"cause", e.what()}});
      set_state(ServiceState::kFaulted);
      // Nothing more can move: wait to be stopped (the watchdog has stopped pinging).
      std::unique_lock lock(mutex_);
      work_.wait(lock, [&] { return stop_requested_.load(); });
      return;
    } catch (const std::exception& e) {
      {
        const std::lock_guard lock(mutex_);
        fault_cause_ = std::string("controller error: ") + e.what();
        fault_acknowledged_ = false;
        if (current_) {
          current_->state = "failed";
          current_->failure = e.what();
          current_.reset();
        }
      }
      log(LogLevel::kError, std::string("controller error: ") + e.what());
      events_.publish("fault", {{"cause", e.what()}});
      set_state(ServiceState::kFaulted);
    }
  }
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
    if (key != "protocol" && key != "runs" && key != "strategy")
      return bad(key, "unknown field (allowed: protocol, runs, strategy)");
  auto job = std::make_shared<Job>();
  {
    const std::lock_guard lock(mutex_);
    const nlohmann::json protocol = body.value("protocol", nlohmann::json("cmc"));
    if (protocol.is_string()) {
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
        if (a == "pick") step.action = config::StepAction::kPick;
        else if (a == "place") step.action = config::StepAction::kPlace;
        else if (a == "run") step.action = config::StepAction::kRun;
        else return bad(field + ".action", "must be pick, place or run, got '" + a + "'");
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
    if (queue_.empty() && !current_) {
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
  events_.publish("job", {{"id", job->id}, {"state", "queued"}});
  return {202, {{"id", job->id}, {"state", "queued"}, {"href", "/api/v1/jobs/" + job->id}}};
}

void LabService::enqueue_locked(const std::shared_ptr<Job>& job) {
  job->id = "job-" + std::to_string(next_job_++);
  job->submitted_unix = unix_now();
  jobs_[job->id] = job;
  job_order_.push_back(job->id);
  queue_.push_back(job);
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
  CustodyRecord r;
  r.job = job.id;
  r.at = rec.instrument;
  r.outcome = rec.outcome;
  r.score = rec.score;
  const bool holding = session_->plate_in_gripper();
  if (rec.action == "pick") {
    r.event = holding ? "picked" : "parked";
    if (holding) {
      r.plate_at = "R2";
    } else {
      const std::lock_guard lock(mutex_);
      r.plate_at = starting_plate_location();
    }
    if (!holding) r.detail = rec.error;
  } else if (rec.action == "place") {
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
    parked.detail = rec.error.empty() ? rec.outcome : rec.error;
    const std::lock_guard lock(mutex_);
    parked.plate_at = journal_->state().plate_at;
    journal_locked(parked);
  }
}

void LabService::run_job(Job& job) {
  {
    const std::lock_guard lock(mutex_);
    job.state = "running";
    job.started_unix = unix_now();
    persist_jobs_locked();
  }
  events_.publish("job", {{"id", job.id}, {"state", "running"}});
  log(LogLevel::kInfo, "job " + job.id + " started: " + job.protocol_name + ", " + std::to_string(job.runs) + " run(s), " +
                           fsm::to_string(job.strategy));
  CustodyRecord started;
  started.job = job.id;
  started.event = "job_started";
  started.detail = job.protocol_name;
  {
    const std::lock_guard lock(mutex_);
    started.plate_at = starting_plate_location();
    journal_locked(started);
  }
  session_->set_strategy(job.strategy);
  session_->set_stop_request(&job.abort, "aborted by the operator through POST /api/v1/jobs/" + job.id + "/abort");
  {
    const std::lock_guard lock(mutex_);
    session_->faults().marker_never_visible = options_.test_marker_never_visible;  // tests; cleared by an ack
  }
  std::string outcome = "done";
  for (int run = 0; run < job.runs; ++run) {
    {
      const std::lock_guard lock(mutex_);
      current_run_ = run + 1;
    }
    const RunRecord rec = session_->run_steps(
        job.steps, run,
        [&](const std::string& line) {
          // "run N  station  action  state  t=X s"
          std::vector<std::string> parts;
          std::size_t pos = 0;
          while (pos < line.size()) {
            const std::size_t next = line.find("  ", pos);
            parts.push_back(line.substr(pos, next == std::string::npos ? std::string::npos : next - pos));
            if (next == std::string::npos) break;
            pos = next + 2;
          }
          {
            const std::lock_guard lock(mutex_);
            if (parts.size() >= 4) {
              current_station_ = parts[1];
              current_action_ = parts[2];
              current_state_ = parts[3];
            }
          }
          events_.publish("progress", {{"job", job.id}, {"run", run + 1}, {"station", parts.size() > 1 ? parts[1] : ""},
                                       {"action", parts.size() > 2 ? parts[2] : ""}, {"state", parts.size() > 3 ? parts[3] : ""},
                                       {"line", line}});
        },
        [&](const StepRecord& step) {
          journal_step(job, step);
          {
            const std::lock_guard lock(mutex_);
            if (step.action == "place") placements_by_outcome_[step.outcome.empty() ? "unknown" : step.outcome]++;
            for (const auto& r : step.recoveries) recoveries_by_kind_[r]++;
            job.current_steps.push_back(step);  // the status lists it at once, and the history keeps it
            persist_jobs_locked();
          }
          events_.publish("step", {{"job", job.id}, {"run", run + 1}, {"step", step_json(step)}});
        });
    {
      const std::lock_guard lock(mutex_);
      job.records.push_back(rec);
      job.current_steps.clear();
      persist_jobs_locked();
    }
    if (!rec.completed) {
      const bool safe_stop = !rec.steps.empty() && rec.steps.back().outcome == "safe_stop";
      if (job.abort.load()) outcome = stop_requested_.load() ? "interrupted" : "aborted";
      else outcome = "failed";
      const std::lock_guard lock(mutex_);
      job.failure = rec.failure;
      if (safe_stop && !job.abort.load()) {
        fault_cause_ = rec.failure;
        fault_acknowledged_ = false;
      }
      break;
    }
  }
  session_->set_stop_request(nullptr);
  CustodyRecord finished;
  finished.job = job.id;
  finished.event = "job_finished";
  finished.outcome = outcome;
  {
    const std::lock_guard lock(mutex_);
    finished.detail = job.failure;
    finished.plate_at = journal_->state().plate_at;
    journal_locked(finished);
  }
  {
    const std::lock_guard lock(mutex_);
    job.state = outcome;
    job.finished_unix = unix_now();
    jobs_by_state_[outcome]++;
    job_durations_s_.push_back(job.finished_unix - job.started_unix);
    persist_jobs_locked();
    current_station_.clear();
    current_action_.clear();
    current_state_.clear();
  }
  bool acknowledged = true;
  {
    const std::lock_guard lock(mutex_);
    acknowledged = fault_acknowledged_;
  }
  if (!acknowledged) {
    log(LogLevel::kError, "job " + job.id + " ended in SafeStop: " + job.failure + "; acknowledge with POST /api/v1/fault/ack");
    events_.publish("fault", {{"cause", job.failure}, {"job", job.id}});
  }
  log(outcome == "done" ? LogLevel::kInfo : LogLevel::kWarning,
      "job " + job.id + " " + outcome + (job.failure.empty() ? "" : ": " + job.failure));
  events_.publish("job", {{"id", job.id}, {"state", outcome}, {"failure", job.failure}});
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
  nlohmann::json j = {{"id", job.id}, {"state", job.state}, {"protocol", job.protocol_name}, {"steps", protocol},
                      {"runs_requested", job.runs}, {"strategy", fsm::to_string(job.strategy)}, {"runs", runs},
                      {"submitted_unix", job.submitted_unix}};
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
  if (job.state == "queued") {
    std::erase_if(queue_, [&](const auto& q) { return q->id == id; });
    job.state = "aborted";
    job.failure = "aborted before it started";
    persist_jobs_locked();
    return {200, {{"id", id}, {"state", job.state}}};
  }
  if (job.state == "running") {
    // The executor ends the motion under way and parks R1; R2 keeps the plate.
    job.abort.store(fsm::executor::StationExecutor::kStopByOperator);
    return {202, {{"id", id}, {"state", "aborting"}}};
  }
  return api_error(409, "finished", "job '" + id + "' already ended: " + job.state);
}

ApiAnswer LabService::acknowledge_fault() {
  {
    const std::lock_guard lock(mutex_);
    if (fault_acknowledged_) return {200, {{"acknowledged", true}, {"fault", nullptr}}};
    if (loop_stalled_.load())
      return api_error(409, "loop_stalled", "the RT loop is stuck; only a restart clears it");
    fault_acknowledged_ = true;
    options_.test_marker_never_visible = false;  // the operator cleared what caused it (the next job reads it)
    log(LogLevel::kInfo, "fault acknowledged: " + fault_cause_);
    fault_cause_.clear();
  }
  set_state(ServiceState::kIdle);
  work_.notify_all();
  events_.publish("fault", {{"acknowledged", true}});
  return {200, {{"acknowledged", true}}};
}

ApiAnswer LabService::resume_job(const std::string& id) {
  std::shared_ptr<Job> resumed;
  {
    const std::lock_guard lock(mutex_);
    const auto it = jobs_.find(id);
    if (it == jobs_.end()) return api_error(404, "not_found", "no job '" + id + "'");
    const Job& old = *it->second;
    if (old.state != "failed" && old.state != "aborted" && old.state != "interrupted")
      return api_error(409, "not_resumable", "job '" + id + "' is " + old.state +
                                                                          "; only failed, aborted or interrupted jobs resume");
    if (!fault_acknowledged_)
      return api_error(409, "faulted", "acknowledge the fault first: " + fault_cause_);
    if (queue_.size() >= options_.queue_capacity)
      return api_error(429, "queue_full", "the queue is full");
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
  events_.publish("job", {{"id", resumed->id}, {"state", "queued"}, {"resumes", id}});
  log(LogLevel::kInfo, "job " + id + " resumed as " + resumed->id + " (" + std::to_string(resumed->steps.size()) + " steps)");
  return {202, {{"id", resumed->id}, {"state", "queued"}, {"resumes", id}, {"href", "/api/v1/jobs/" + resumed->id}}};
}

ApiAnswer LabService::reset() {
  {
    const std::lock_guard lock(mutex_);
    if (!fault_acknowledged_)
      return api_error(409, "faulted", "acknowledge the fault first: " + fault_cause_);
    if (loop_stalled_.load())
      return api_error(409, "loop_stalled", "the RT loop is stuck; only a restart clears it");
    if (current_ || !queue_.empty())
      return api_error(409, "busy", "a job is running or queued");
    reset_requested_ = true;
  }
  work_.notify_all();
  return {202, {{"reset", "requested"}}};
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
  custody_resolved_ = true;  // the controller thread tells the session before the next job
  work_.notify_all();
  return {200, {{"plate_at", at}}};
}

void LabService::refresh_monitor() {
  if (!session_ || loop_stalled_.load()) return;
  fsm::ControllerStatus s;
  if (session_->controller_cycle().monitor().read_from_non_rt(s)) monitor_status_ = s;
  monitor_stats_ = session_->loop_thread().stats_snapshot();
}

std::uint64_t LabService::heartbeat() {
  const std::lock_guard lock(monitor_mutex_);
  return session_ ? session_->loop_thread().heartbeat() : 0;
}

std::vector<LabService::DeviceHealth> LabService::device_health(const fsm::ControllerStatus& ms) const {
  std::vector<DeviceHealth> out;
  const bool stalled = loop_stalled_.load();
  auto stream = [&](const char* device, std::int64_t stamp_ns, std::int64_t bound_ns) {
    DeviceHealth h{device, true, "", static_cast<double>(bound_ns) * 1e-6};
    if (stalled) {
      h.ok = false;
      h.cause = "the RT loop is stalled in a driver call";
    } else if (stamp_ns <= 0) {
      h.ok = false;
      h.cause = "no sample received yet";
    } else if (ms.now_ns - stamp_ns > bound_ns) {
      h.ok = false;
      h.cause = "stale stream: no sample for " + std::to_string((ms.now_ns - stamp_ns) / 1'000'000) + " ms";
    }
    out.push_back(h);
  };
  stream("r1", ms.r1_state.header.stamp_ns, arm_stale_after_ns(robot_));
  stream("r1_ft", ms.r1_ft_stamp_ns, force_torque_stale_after_ns(robot_));
  stream("r2", ms.r2_state.header.stamp_ns, arm_stale_after_ns(robot_));
  auto gripper = [&](const char* device, const hal::GripperState& g) {
    DeviceHealth h{device, !g.fault && !stalled, "", 0.0};
    if (stalled) h.cause = "the RT loop is stalled in a driver call";
    else if (g.fault) h.cause = std::string("gripper fault: ") + hal::to_string(g.fault_cause) +
                                (g.device_error_code ? " (code " + std::to_string(g.device_error_code) + ")" : "");
    out.push_back(h);
  };
  gripper("r1_gripper", ms.r1_gripper);
  gripper("r2_gripper", ms.gripper);
  {
    const std::lock_guard lock(mismatch_mutex_);
    out.push_back({"base", base_health_.ok, base_health_.ok ? "" : base_health_.cause_text(), 0.0});
    out.push_back({"camera", camera_health_.ok, camera_health_.ok ? "" : camera_health_.cause_text(), 0.0});
    const auto& [name, ih] = instrument_health_;
    out.push_back({"instruments", ih.ok, ih.ok ? "" : name + ": " + ih.cause_text(), 0.0});
  }
  return out;
}

std::string LabService::first_device_fault(const fsm::ControllerStatus& ms) const {
  for (const DeviceHealth& h : device_health(ms))
    if (!h.ok) return h.device + ": " + h.cause;
  return {};
}

std::string LabService::current_device_fault() {
  const std::lock_guard lock(monitor_mutex_);
  refresh_monitor();
  return first_device_fault(monitor_status_);
}

bool LabService::driver_faulted() { return !current_device_fault().empty(); }

std::string LabService::status_line() {
  const std::lock_guard lock(mutex_);
  std::string s = to_string(state_.load());
  if (current_) s += ": " + current_->id + " run " + std::to_string(current_run_) + " " + current_station_ + " " + current_action_ + " " + current_state_;
  if (!fault_acknowledged_) s += " (fault: " + fault_cause_ + ")";
  return s;
}

nlohmann::json LabService::status() {
  fsm::ControllerStatus ms;
  rt::CycleStatsSummary loop;
  bool real = false;
  std::uint64_t beat = 0;
  {
    const std::lock_guard lock(monitor_mutex_);
    refresh_monitor();
    ms = monitor_status_;
    loop = monitor_stats_.summary();
    real = session_ && session_->real_clock();
    beat = session_ ? session_->loop_thread().heartbeat() : 0;
  }
  const std::lock_guard lock(mutex_);
  const auto& cs = journal_->state();
  const std::string interrupted = interrupted_job_locked();
  nlohmann::json drivers = nlohmann::json::object();
  const auto& d = robot_.drivers;
  for (const DeviceHealth& h : device_health(ms)) {
    nlohmann::json health = {{"ok", h.ok}, {"cause", h.cause}};
    if (h.bound_ms > 0.0) health["stale_after_ms"] = h.bound_ms;
    drivers[h.device] = {{"health", health}};
  }
  drivers["r1"]["type"] = d.r1.type;
  drivers["r1"]["stale_cycles"] = ms.r1_stale_cycles;
  drivers["r1_ft"]["type"] = d.r1_ft.type;
  drivers["r1_ft"]["stale_cycles"] = ms.r1_ft_stale_cycles;
  drivers["r1_gripper"]["type"] = d.r1_gripper.type;
  drivers["r1_gripper"]["read_errors"] = ms.r1_gripper_read_errors;
  drivers["r2"]["type"] = d.r2.type;
  drivers["r2"]["stale_cycles"] = ms.r2_stale_cycles;
  drivers["r2_gripper"]["type"] = d.r2_gripper.type;
  drivers["r2_gripper"]["read_errors"] = ms.gripper_read_errors;
  drivers["base"]["type"] = d.base.type;
  drivers["camera"]["type"] = d.camera.type;
  drivers["instruments"]["type"] = d.instruments.type;
  nlohmann::json stations = nlohmann::json::array();
  for (const auto& st : lab_.stations) {
    const auto& inst = lab_.instrument(st.instrument);
    stations.push_back({{"name", st.name}, {"instrument", st.instrument},
                        {"x_mm", st.T_map_waypoint.translation().x() * 1e3}, {"y_mm", st.T_map_waypoint.translation().y() * 1e3},
                        {"instrument_x_mm", inst.T_map_inst.translation().x() * 1e3},
                        {"instrument_y_mm", inst.T_map_inst.translation().y() * 1e3}});
  }
  nlohmann::json j = {
      {"state", to_string(state_.load())},
      {"service", {{"uptime_s", unix_now() - started_unix_}, {"robot_config", options_.robot_file.empty() ? "<built-in>" : options_.robot_file},
                   {"lab", options_.lab_file.empty() ? "<built-in>" : options_.lab_file},
                   {"state_dir", options_.state_dir.string()}}},
      {"drivers", drivers},
      {"loop", {{"clock", real ? "real" : "virtual"}, {"cycles", loop.cycles}, {"heartbeat", beat},
                {"wakeup_p50_us", loop.wakeup_p50_us}, {"wakeup_p99_us", loop.wakeup_p99_us}, {"wakeup_max_us", loop.wakeup_max_us},
                {"exec_p99_us", loop.exec_p99_us}, {"overruns", loop.overruns}, {"missed_cycles", loop.missed_cycles},
                {"longest_gap_us", loop.longest_gap_us}, {"stalled", loop_stalled_.load()}}},
      {"custody", {{"plate_at", starting_plate_location()}, {"journal_records", cs.records}, {"last_event", cs.last_event},
                   {"last_time_utc", cs.last_time_utc}, {"interrupted_job", interrupted.empty() ? nlohmann::json(nullptr) : nlohmann::json(interrupted)},
                   {"journal_warning", cs.warning.empty() ? nlohmann::json(nullptr) : nlohmann::json(cs.warning)},
                   {"journal", journal_->file().string()},
                   {"gripper_mismatch", gripper_mismatch().empty() ? nlohmann::json(nullptr) : nlohmann::json(gripper_mismatch())}}},
      {"fault", fault_acknowledged_ ? nlohmann::json(nullptr) : nlohmann::json{{"cause", fault_cause_}, {"acknowledged", false}}},
      {"reload_error", reload_error_.empty() ? nlohmann::json(nullptr) : nlohmann::json(reload_error_)},
      {"queue", queue_.size()},
      {"stations", stations},
  };
  if (current_) {
    nlohmann::json steps = nlohmann::json::array();
    for (const auto& r : current_->records)
      for (const auto& s : r.steps) steps.push_back({{"run", r.index + 1}, {"station", s.station}, {"action", s.action},
                                                     {"outcome", s.outcome}, {"duration_s", s.duration_s}});
    j["job"] = {{"id", current_->id}, {"run", current_run_}, {"station", current_station_}, {"action", current_action_},
                {"state", current_state_}, {"steps_done", steps}};
  } else {
    j["job"] = nullptr;
  }
  // The steps of the job under way, or of the last one, so a page opened late shows them.
  const Job* shown = current_.get();
  if (!shown && !job_order_.empty()) shown = jobs_.at(job_order_.back()).get();
  nlohmann::json recent_steps = nlohmann::json::array();
  if (shown) {
    for (const auto& r : shown->records)
      for (const auto& st : r.steps) {
        nlohmann::json e = step_json(st);
        e["run"] = r.index + 1;
        recent_steps.push_back(e);
      }
    for (const auto& st : shown->current_steps) {  // the run under way, as its steps finish
      nlohmann::json e = step_json(st);
      e["run"] = static_cast<int>(shown->records.size()) + 1;
      recent_steps.push_back(e);
    }
  }
  j["recent_steps"] = recent_steps;
  j["last_station"] = recent_steps.empty() ? nlohmann::json(nullptr) : recent_steps.back()["station"];
  nlohmann::json recent = nlohmann::json::array();
  for (auto it = job_order_.rbegin(); it != job_order_.rend() && recent.size() < 10; ++it) {
    const Job& jb = *jobs_.at(*it);
    recent.push_back({{"id", jb.id}, {"state", jb.state}, {"protocol", jb.protocol_name}});
  }
  j["recent_jobs"] = recent;
  return j;
}

std::string LabService::metrics() {
  std::ostringstream out;
  fsm::ControllerStatus ms;
  rt::CycleStats stats;
  {
    const std::lock_guard lock(monitor_mutex_);
    refresh_monitor();
    ms = monitor_status_;
    stats = monitor_stats_;
  }
  histogram_from(out, "platehand_loop_wakeup_latency_seconds", "RT loop wake-up latency past the deadline", stats.wakeup());
  histogram_from(out, "platehand_loop_execution_seconds", "RT loop cycle execution time", stats.execution());
  const rt::CycleStatsSummary s = stats.summary();
  counter(out, "platehand_loop_cycles_total", "RT loop cycles run", static_cast<std::uint64_t>(s.cycles));
  counter(out, "platehand_loop_overruns_total", "RT cycles whose work ended past the next deadline", static_cast<std::uint64_t>(s.overruns));
  counter(out, "platehand_loop_missed_cycles_total", "RT periods skipped after overruns", static_cast<std::uint64_t>(s.missed_cycles));
  out << "# HELP platehand_stale_stream_cycles_total Cycles whose sample from a stream was stale\n"
         "# TYPE platehand_stale_stream_cycles_total counter\n"
      << "platehand_stale_stream_cycles_total{stream=\"r1\"} " << ms.r1_stale_cycles << "\n"
      << "platehand_stale_stream_cycles_total{stream=\"r2\"} " << ms.r2_stale_cycles << "\n"
      << "platehand_stale_stream_cycles_total{stream=\"r1_ft\"} " << ms.r1_ft_stale_cycles << "\n";
  counter(out, "platehand_contacts_detected_total", "Touches that ended in a detected contact", static_cast<std::uint64_t>(ms.contacts_detected));
  out << "# HELP platehand_driver_errors_total Failed reads and refused writes by device\n"
         "# TYPE platehand_driver_errors_total counter\n"
      << "platehand_driver_errors_total{device=\"r2_gripper\",kind=\"read\"} " << ms.gripper_read_errors << "\n"
      << "platehand_driver_errors_total{device=\"r1_gripper\",kind=\"read\"} " << ms.r1_gripper_read_errors << "\n"
      << "platehand_driver_errors_total{device=\"all\",kind=\"rejected_write\"} " << ms.rejected_commands << "\n";
  out << "# HELP platehand_device_healthy 1 while the device's driver reports it healthy (the status's drivers.*.health)\n"
         "# TYPE platehand_device_healthy gauge\n";
  {
    const std::lock_guard monitor(monitor_mutex_);
    for (const DeviceHealth& h : device_health(ms))
      out << "platehand_device_healthy{device=\"" << h.device << "\"} " << (h.ok ? 1 : 0) << "\n";
  }
  const std::lock_guard lock(mutex_);
  out << "# HELP platehand_placements_total Placements by the referee's outcome\n# TYPE platehand_placements_total counter\n";
  for (const char* o : {"success", "minor_misalignment", "failure"})
    out << "platehand_placements_total{outcome=\"" << o << "\"} " << (placements_by_outcome_.count(o) ? placements_by_outcome_.at(o) : 0) << "\n";
  for (const auto& [o, n] : placements_by_outcome_)
    if (o != "success" && o != "minor_misalignment" && o != "failure")
      out << "platehand_placements_total{outcome=\"" << label_escape(o) << "\"} " << n << "\n";
  out << "# HELP platehand_recoveries_total Station recoveries by kind\n# TYPE platehand_recoveries_total counter\n";
  for (const auto& [k, n] : recoveries_by_kind_) out << "platehand_recoveries_total{kind=\"" << label_escape(k) << "\"} " << n << "\n";
  out << "# HELP platehand_jobs_total Jobs ended, by state\n# TYPE platehand_jobs_total counter\n";
  for (const auto& [k, n] : jobs_by_state_) out << "platehand_jobs_total{state=\"" << label_escape(k) << "\"} " << n << "\n";
  out << "# HELP platehand_job_duration_seconds Wall time of finished jobs\n# TYPE platehand_job_duration_seconds histogram\n";
  double sum = 0;
  for (double d : job_durations_s_) sum += d;
  for (double edge : {1.0, 10.0, 60.0, 300.0, 900.0, 1800.0, 3600.0, 7200.0}) {
    std::size_t n = 0;
    for (double d : job_durations_s_) n += d <= edge ? 1 : 0;
    out << "platehand_job_duration_seconds_bucket{le=\"" << edge << "\"} " << n << "\n";
  }
  out << "platehand_job_duration_seconds_bucket{le=\"+Inf\"} " << job_durations_s_.size() << "\n"
      << "platehand_job_duration_seconds_sum " << std::fixed << std::setprecision(3) << sum << std::defaultfloat << std::setprecision(6) << "\n"
      << "platehand_job_duration_seconds_count " << job_durations_s_.size() << "\n";
  out << "# HELP platehand_faulted Whether an unacknowledged fault holds the service\n# TYPE platehand_faulted gauge\n"
      << "platehand_faulted " << (fault_acknowledged_ ? 0 : 1) << "\n";
  return out.str();
}

}  // namespace platehand::app
