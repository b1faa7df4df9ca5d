#pragma once
// The long-running controller behind `platehand serve`: one LabSession (drivers active,
// the RT thread cycling from start to stop), a bounded job queue served one job at a time
// by the controller thread, the plate's custody journal, fault acknowledgement, events and
// metrics. No HTTP here: the CLI puts this behind its API. Thread-safe entry points are
// marked; everything is non-RT.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "config/batch_config.hpp"
#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "fsm/scheduler/action_times.hpp"
#include "fsm/scheduler/lab_model.hpp"
#include "tools/service/custody_journal.hpp"
#include "tools/session/lab_session.hpp"
#include "tools/service/event_bus.hpp"

namespace platehand::app {

enum class ServiceState : std::uint8_t { kStarting, kIdle, kRunning, kFaulted, kStopping, kStopped };
const char* to_string(ServiceState s) noexcept;

enum class LogLevel : std::uint8_t { kError = 3, kWarning = 4, kInfo = 6 };
using LogFn = std::function<void(LogLevel, const std::string&)>;

// An answer to an API call: the HTTP status and the JSON body.
struct ApiAnswer {
  int status = 200;
  nlohmann::json body;
};

struct ServiceOptions {
  std::filesystem::path state_dir = "state";
  std::size_t queue_capacity = 4;
  std::uint64_t seed = 1;
  std::string robot_file;  // for reload and status; "" = built-in
  std::string lab_file;
  LogFn log;
};

// Faults a test injects into a running service (serve's hidden --test-* flags): kept out
// of ServiceOptions so that a production configuration cannot carry them.
struct ServiceTestFaults {
  double stall_rt_after_s = -1.0;     // block the RT thread in a driver after this long
  double drop_r1_egm_after_s = -1.0;  // R1's in-process EGM peer goes silent after this long
  bool marker_never_visible = false;  // the next job's camera never sees a marker, until a fault ack
};

// A job's life: queued, running, then how it ended. Text only at the API edge.
enum class JobState : std::uint8_t { kQueued, kRunning, kDone, kFailed, kAborted, kInterrupted };
const char* to_string(JobState state) noexcept;
bool parse_job_state(const std::string& text, JobState& out) noexcept;

class LabService {
 public:
  LabService(config::RobotConfig robot, config::LabConfig lab, ServiceOptions options);
  ~LabService();
  // Tests only: faults to inject (call before start()).
  void set_test_faults(const ServiceTestFaults& faults) { test_faults_ = faults; }

  // Builds the session (drivers configured and active, RT thread started) and starts the
  // controller thread. Throws what the session throws.
  void start();
  // Thread-safe. The current job reaches a safe state; the controller thread ends; the
  // session (RT thread, drivers) is shut down. Blocks until done.
  void stop(int signal_number);
  // Thread-safe. Reload robot.yaml and the lab between jobs (SIGHUP).
  void request_reload();

  // Thread-safe API.
  ApiAnswer submit(const std::string& body);
  ApiAnswer job(const std::string& id);
  ApiAnswer abort_job(const std::string& id);
  ApiAnswer acknowledge_fault();
  // After an acknowledged fault: `resume` queues what a failed, aborted or interrupted job
  // left undone (its failed step onward, then its remaining runs); `reset` brings every
  // driver down and up again (a fresh session, the same configuration) between jobs.
  ApiAnswer resume_job(const std::string& id);
  ApiAnswer reset();
  ApiAnswer resolve_custody(const std::string& body);
  nlohmann::json status();
  std::string metrics();
  EventBus& events() noexcept { return events_; }

  // Thread-safe: the base's battery and pose as the controller thread last read them from
  // its driver (between steps and while idle); `pose_known` false until it has.
  struct BaseFacts {
    hal::BaseBattery battery;
    hal::BasePoseEstimate pose;
    bool pose_known = false;
    std::string station;  // where the last step was ("" none yet)
  };
  BaseFacts base_facts() const;

  ServiceState state() const noexcept { return state_.load(); }
  // The loop's heartbeat and whether a driver or the loop reports a fault (watchdog).
  std::uint64_t heartbeat();
  bool driver_faulted();
  std::string status_line();  // systemd STATUS=
  bool loop_stalled() const noexcept { return loop_stalled_.load(); }

 private:
  struct Job {
    std::string id;
    std::vector<config::ProtocolStep> steps;
    std::string protocol_name;  // "cmc" or "custom"
    int runs = 1;
    fsm::Strategy strategy = fsm::Strategy::kCvTf;
    JobState state = JobState::kQueued;
    std::vector<RunRecord> records;
    double submitted_unix = 0, started_unix = 0, finished_unix = 0;
    std::string failure;
    std::vector<StepRecord> current_steps;  // the run under way: its steps so far
    std::atomic<int> abort{0};
    // A batch job (POST {"batch": ...}): its plates and their workflows (a resumed one's
    // where each plate had got to), scheduled by `policy`; `steps` and `runs` are unused.
    std::optional<config::BatchConfig> batch;
    fsm::scheduler::Policy policy = fsm::scheduler::Policy::kDispatch;
    std::optional<fsm::batch::BatchRecord> batch_record;  // once it ran
  };
  // The job history in the state dir (jobs.json, written whole and renamed into place):
  // the last kJobsKept jobs and the next id, so ids are never reused and an interrupted job
  // can be resumed after a restart.
  static constexpr std::size_t kJobsKept = 50;
  void persist_jobs_locked();  // under mutex_
  // Names the job (job-N), stamps it and puts it at the back of the queue; under mutex_.
  void enqueue_locked(const std::shared_ptr<Job>& job);
  void load_jobs();            // at construction
  std::string interrupted_job_locked() const;

  void controller_main();
  void run_job(Job& job);
  void journal_step(Job& job, const StepRecord& rec);
  void journal_batch_step(Job& job, const StepRecord& rec);  // a batch plate's place, from the executor's custody
  void run_batch_job(Job& job, const ProgressFn& progress, const std::function<void(const StepRecord&)>& after_step,
                     JobState& outcome);
  nlohmann::json batch_json_locked(const Job& job) const;  // the plates of a batch job, where custody has them
  // What a failed, aborted or interrupted batch left: each plate where the journal has it.
  config::BatchConfig batch_left_locked(const Job& job) const;
  void journal(CustodyRecord r);         // takes mutex_
  void journal_locked(CustodyRecord r);  // caller holds mutex_
  void do_reload();
  void build_session();  // under mutex_ once the controller thread runs (it reads the custody)
  void place_plate_where_custody_says();  // controller thread, under mutex_ (or before it starts)
  nlohmann::json job_json(const Job& job) const;  // under mutex_
  std::string custody_conflict(const std::vector<config::ProtocolStep>& steps) const;  // under mutex_
  std::string starting_plate_location() const;  // under mutex_
  std::string gripper_mismatch() const;          // what the last custody check found ("" agreed)
  struct DeviceHealth {
    std::string device;
    bool ok = true;
    std::string cause;
    double bound_ms = 0.0;  // how long a silent device may stay unflagged
  };
  // Every device's health from what its driver reports: the RT streams' newest stamps
  // against their stale bound, the grippers' own fault states, the base's link. Under
  // monitor_mutex_ (the monitor status) and mismatch_mutex_ (the base's).
  std::vector<DeviceHealth> device_health(const fsm::ControllerStatus& ms) const;
  std::string first_device_fault(const fsm::ControllerStatus& ms) const;
  std::string current_device_fault();  // first_device_fault on a fresh monitor read ("" all healthy)
  void set_state(ServiceState s);
  void log(LogLevel level, const std::string& line);
  void refresh_monitor();  // under monitor_mutex_

  config::RobotConfig robot_;
  config::LabConfig lab_;
  ServiceOptions options_;
  ServiceTestFaults test_faults_;
  std::unique_ptr<LabSession> session_;
  std::unique_ptr<CustodyJournal> journal_;
  std::thread controller_;
  EventBus events_;

  mutable std::mutex mutex_;  // jobs, queue, fault, custody view, counters
  std::condition_variable work_;
  std::deque<std::shared_ptr<Job>> queue_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;
  std::vector<std::string> job_order_;
  std::shared_ptr<Job> current_;
  std::uint64_t next_job_ = 1;
  std::string fault_cause_;
  bool fault_acknowledged_ = true;
  std::string reload_error_;
  bool reload_requested_ = false;
  bool reset_requested_ = false;
  bool custody_resolved_ = false;  // POST /custody/resolve: the session is told on the controller thread
  std::string current_station_, current_action_, current_state_;
  int current_run_ = 0;
  std::map<std::string, std::uint64_t> placements_by_outcome_, recoveries_by_kind_, jobs_by_state_;
  // robot_'s stale limits (the device table's, from its params), set with robot_: device
  // health asks for them on every status, metrics scrape and watchdog tick.
  void set_stale_limits_locked();
  std::int64_t arm_stale_after_ns_ = 0, ft_stale_after_ns_ = 0;
  // The robot's action times as this service measures them (issue 24's estimator, fed by
  // every step the executor finishes), over the lab's timing model; restarted with a new
  // lab on reload. Under mutex_.
  void reset_action_times_locked();
  nlohmann::json action_times_json_locked() const;  // the status's action_times
  std::optional<fsm::scheduler::LabModel> action_lab_;  // none when the lab gives no timing model
  std::string action_lab_error_;
  fsm::scheduler::ActionTimeEstimator action_times_;
  std::string last_visited_station_;
  std::vector<double> job_durations_s_;
  double started_unix_ = 0;

  std::mutex monitor_mutex_;  // the monitoring reader side of the RT hand-offs
  mutable std::mutex mismatch_mutex_;  // gripper_mismatch_ only (set on the controller thread)
  std::string gripper_mismatch_;
  bool r1_egm_dropped_ = false;  // controller thread only
  hal::BaseHealth base_health_;  // under mismatch_mutex_; the controller thread refreshes it when idle
  BaseFacts base_facts_;         // under mismatch_mutex_; refreshed when idle and after every step
  void refresh_base_facts(const std::string& station);  // the controller thread
  hal::LinkHealth camera_health_;                         // ... and these two, the same way
  std::pair<std::string, hal::LinkHealth> instrument_health_;
  std::chrono::steady_clock::time_point session_built_{};
  fsm::ControllerStatus monitor_status_;
  rt::CycleStats monitor_stats_;

  std::atomic<ServiceState> state_{ServiceState::kStarting};
  std::atomic<bool> stop_requested_{false};
  std::atomic<int> stop_signal_{0};
  std::atomic<bool> loop_stalled_{false};
  std::atomic<bool> stall_rt_{false};
};

}  // namespace platehand::app
