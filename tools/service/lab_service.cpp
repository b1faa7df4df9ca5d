// LabService: its lifecycle, the session it owns, the controller thread that serves the
// queue one job at a time, and a job's run.
#include "fsm/scheduler/lab_from_config.hpp"
#include "tools/service/lab_service.hpp"

#include <chrono>
#include <cmath>
#include <sstream>

#include "fsm/station_fsm.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/session/records_json.hpp"
#include "tools/service/service_internal.hpp"

namespace platehand::app {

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

LabService::LabService(config::RobotConfig robot, config::LabConfig lab, ServiceOptions options)
    : robot_(std::move(robot)), lab_(std::move(lab)), options_(std::move(options)) {
  journal_ = std::make_unique<CustodyJournal>(options_.state_dir / "custody.journal");
  if (!journal_->state().warning.empty()) log(LogLevel::kWarning, "custody journal: " + journal_->state().warning);
  if (!journal_->state().open_job.empty())
    log(LogLevel::kWarning, "job " + journal_->state().open_job + " was interrupted (the service stopped during it); "
                                "the plate is believed " + (journal_->state().plate_at.empty() ? "in storage" : "at " + journal_->state().plate_at));
  load_jobs();
  reset_action_times_locked();  // no other thread yet
  set_stale_limits_locked();
}

void LabService::set_stale_limits_locked() {
  arm_stale_after_ns_ = bringup::arm_stale_after_ns(robot_);
  ft_stale_after_ns_ = bringup::force_torque_stale_after_ns(robot_);
}

void LabService::reset_action_times_locked() {
  action_times_ = fsm::scheduler::ActionTimeEstimator();
  last_visited_station_.clear();
  action_lab_.reset();
  action_lab_error_.clear();
  try {
    action_lab_ = fsm::scheduler::lab_model(lab_, fsm::scheduler::ActionTimes{});
  } catch (const std::exception& e) {
    action_lab_error_ = e.what();  // a lab whose protocol is no plate's route: no estimate, said why
  }
}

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
      q->state = JobState::kAborted;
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
    config::RobotConfig robot = bringup::load_robot_config_checked(options_.robot_file);
    config::LabConfig lab = options_.lab_file.empty() ? config::default_lab_config() : config::load_lab_config(options_.lab_file);
    {
      // Between jobs; HTTP threads see either the old session or the new one, never a freed one.
      const std::lock_guard monitor(monitor_mutex_);
      const std::lock_guard lock(mutex_);
      session_.reset();
      robot_ = std::move(robot);
      set_stale_limits_locked();
      lab_ = std::move(lab);
      reset_action_times_locked();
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
      if (test_faults_.stall_rt_after_s >= 0 && !stall_rt_.load() &&
          unix_now() - started_unix_ > test_faults_.stall_rt_after_s) {
        stall_rt_.store(true);
        log(LogLevel::kWarning, "test: R1's driver now blocks in read() (--test-stall-rt-after)");
        session_->block_r1_reads(true);
      }
      if (test_faults_.drop_r1_egm_after_s >= 0 && !r1_egm_dropped_ &&
          unix_now() - started_unix_ > test_faults_.drop_r1_egm_after_s) {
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
      refresh_base_facts("");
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
          current_->state = JobState::kFailed;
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

void LabService::run_batch_job(Job& job, const ProgressFn& progress, const std::function<void(const StepRecord&)>& after_step,
                               JobState& outcome) {
  // Each plate's start, journalled before anything moves.
  for (const fsm::executor::PlateCustody& c : fsm::batch::start_custody(*job.batch, lab_)) {
    CustodyRecord r;
    r.job = job.id;
    r.event = "in_batch";
    r.plate = c.id;
    for (const auto& p : job.batch->plates)
      if (p.id == c.id) r.stage = p.stage;
    const bool store = !c.held() && lab_.instrument(c.instrument).kind != config::InstrumentKind::kProcessor;
    r.plate_at = c.held() ? "R2" : store ? c.instrument + "[" + std::to_string(c.position) + "]" : c.instrument;
    journal(r);
  }
  fsm::scheduler::ActionTimes times;  // the robot's, as this service has measured them so far
  {
    const std::lock_guard lock(mutex_);
    times = action_times_.estimate();
  }
  fsm::batch::BatchRecord b = session_->run_batch(*job.batch, job.policy, progress, session_->has_world(), after_step, times);
  const std::lock_guard lock(mutex_);
  if (!b.completed) {
    const bool safe_stop = !b.steps.empty() && b.steps.back().outcome == fsm::executor::StepOutcome::kSafeStop;
    if (job.abort.load()) outcome = stop_requested_.load() ? JobState::kInterrupted : JobState::kAborted;
    else outcome = JobState::kFailed;
    job.failure = b.failure;
    if (safe_stop && !job.abort.load()) {
      fault_cause_ = b.failure;
      fault_acknowledged_ = false;
    }
  }
  job.batch_record = std::move(b);
  job.current_steps.clear();  // the batch record holds them
  persist_jobs_locked();
}

void LabService::run_job(Job& job) {
  {
    const std::lock_guard lock(mutex_);
    job.state = JobState::kRunning;
    job.started_unix = unix_now();
    persist_jobs_locked();
  }
  events_.publish("job", {{"id", job.id}, {"state", to_string(JobState::kRunning)}});
  log(LogLevel::kInfo, "job " + job.id + " started: " + job.protocol_name + ", " +
                           (job.batch ? std::to_string(job.batch->plates.size()) + " plate(s), " + fsm::scheduler::to_string(job.policy)
                                      : std::to_string(job.runs) + " run(s)") +
                           ", " + fsm::to_string(job.strategy));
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
    session_->faults().marker_never_visible = test_faults_.marker_never_visible;  // tests; cleared by an ack
  }
  JobState outcome = JobState::kDone;
  int run = 0;
  const ProgressFn progress = [&](const fsm::executor::Progress& p) {
    {
      const std::lock_guard lock(mutex_);
      current_station_ = p.station;
      current_action_ = config::to_string(p.action);
      current_state_ = p.state;
    }
    events_.publish("progress", {{"job", job.id}, {"run", job.batch ? p.run : run + 1}, {"station", p.station},
                                 {"action", config::to_string(p.action)}, {"state", p.state}, {"line", fsm::executor::to_text(p)}});
  };
  const std::function<void(const StepRecord&)> after_step = [&](const StepRecord& step) {
    if (job.batch) journal_batch_step(job, step);
    else journal_step(job, step);
    {
      const std::lock_guard lock(mutex_);
      if (step.action == config::StepAction::kPlace)
        placements_by_outcome_[step.outcome == fsm::executor::StepOutcome::kNone ? "unknown" : fsm::executor::to_string(step.outcome)]++;
      for (const auto& r : step.recoveries) recoveries_by_kind_[r]++;
      if (action_lab_) action_times_.observe(*action_lab_, step, last_visited_station_);
      if (step.action != config::StepAction::kRun) last_visited_station_ = step.station;
      job.current_steps.push_back(step);  // the status lists it at once, and the history keeps it
      persist_jobs_locked();
    }
    events_.publish("step", {{"job", job.id}, {"run", job.batch ? step.run + 1 : run + 1}, {"step", step_json(step)}});
  };
  if (job.batch) run_batch_job(job, progress, after_step, outcome);
  for (run = 0; run < (job.batch ? 0 : job.runs); ++run) {
    {
      const std::lock_guard lock(mutex_);
      current_run_ = run + 1;
    }
    const RunRecord rec = session_->run_steps(job.steps, run, progress, after_step);
    {
      const std::lock_guard lock(mutex_);
      job.records.push_back(rec);
      job.current_steps.clear();
      persist_jobs_locked();
    }
    if (!rec.completed) {
      const bool safe_stop = !rec.steps.empty() && rec.steps.back().outcome == fsm::executor::StepOutcome::kSafeStop;
      if (job.abort.load()) outcome = stop_requested_.load() ? JobState::kInterrupted : JobState::kAborted;
      else outcome = JobState::kFailed;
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
  finished.outcome = to_string(outcome);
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
    jobs_by_state_[to_string(outcome)]++;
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
  log(outcome == JobState::kDone ? LogLevel::kInfo : LogLevel::kWarning,
      "job " + job.id + " " + to_string(outcome) + (job.failure.empty() ? "" : ": " + job.failure));
  events_.publish("job", {{"id", job.id}, {"state", to_string(outcome)}, {"failure", job.failure}});
}

ApiAnswer LabService::acknowledge_fault() {
  {
    const std::lock_guard lock(mutex_);
    if (fault_acknowledged_) return {200, {{"acknowledged", true}, {"fault", nullptr}}};
    if (loop_stalled_.load())
      return api_error(409, "loop_stalled", "the RT loop is stuck; only a restart clears it");
    fault_acknowledged_ = true;
    test_faults_.marker_never_visible = false;  // the operator cleared what caused it (the next job reads it)
    log(LogLevel::kInfo, "fault acknowledged: " + fault_cause_);
    fault_cause_.clear();
  }
  set_state(ServiceState::kIdle);
  work_.notify_all();
  events_.publish("fault", {{"acknowledged", true}});
  return {200, {{"acknowledged", true}}};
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

}  // namespace platehand::app
