#pragma once
// The station executor: the controller's main job. The station state machine
// (fsm/station_fsm.hpp) decides; this runs each job it asks for through the HAL only:
// the mobile base, the instruments, the wrist camera, and both arms and the gripper
// through the RT thread (ControllerLink). Vision and pose solving run on the job
// thread. It knows what the robot believes (robot.yaml's robot: block, the lab file),
// never the world's truth, and it cannot judge a placement: an instrument's plate
// sensor or a referee does. Non-RT.
#include <array>
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "fsm/executor/controller_link.hpp"
#include "fsm/executor/job_runner.hpp"
#include "fsm/executor/records.hpp"
#include "fsm/executor/touch_localizer.hpp"
#include "fsm/station_fsm.hpp"
#include "geometry/cell_planner.hpp"
#include "geometry/handover.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "hal/camera.hpp"
#include "hal/instrument.hpp"
#include "hal/mobile_base.hpp"

namespace platehand::fsm::executor {

// Each arm's park position (tool pointing down), in its base frame: where the executor
// parks them and where a simulated world starts them.
inline const Eigen::Vector3d kHomeTcp{0.30, 0.0, 0.45};

struct ExecutorDevices {
  ControllerLink* link = nullptr;
  hal::CameraInterface* camera = nullptr;
  hal::MobileBaseInterface* base = nullptr;
  std::map<std::string, hal::InstrumentInterface*> instruments;  // by the lab's instrument name
};

// Observers of the executor's progress (tests and experiments script faults with them).
struct ExecutorHooks {
  // Before each touch, with the planned point and outward normal in the robot's world frame.
  std::function<void(const geometry::PlannedTouch& touch)> before_touch;
  std::function<void()> after_touches;  // a touch job ended
};

// Where the executor is, at each state change of a visit (and a Run step). Text only at
// the edges: to_text for a terminal, the service's SSE fields from the members.
struct Progress {
  int run = 0;         // from 1
  std::string station;
  config::StepAction action = config::StepAction::kPick;
  std::string state;   // the station machine's state ("Navigate" ... "Retract"), or "Run"
  double t_s = 0.0;    // loop time
};
std::string to_text(const Progress& p);  // "run N  station  action  state  t=X s"
using ProgressFn = std::function<void(const Progress& progress)>;
// Called after each step with its record, before the next starts: a referee records its score
// there (drivers/sim/referee/session_referee, through LabSession), and the service journals custody. The referee only scores: the
// run goes on or stops on rec.ok, which is the controller's own view of the step.
using StepJudge = std::function<void(StepRecord& record)>;

// Custody: a plate the executor answers for, and where it believes the plate is.
struct PlateCustody {
  std::string id;          // its barcode ("" for the one plate of a protocol run)
  std::string instrument;  // empty: R2 holds it
  int position = 0;        // its position there (a store's slot; 0 at a processor)
  bool held() const noexcept { return instrument.empty(); }
};

class StationExecutor {
 public:
  StationExecutor(const config::RobotConfig& robot, const config::LabConfig& lab, const ExecutorDevices& devices,
                  Strategy strategy);
  ~StationExecutor();

  RunRecord run_protocol(int run_index, const ProgressFn& progress = {}, const StepJudge& judge = {});
  // The same over any list of the lab's steps (a service job's own protocol).
  RunRecord run_steps(const std::vector<config::ProtocolStep>& steps, int run_index, const ProgressFn& progress = {},
                      const StepJudge& judge = {});
  // `plate`: the plate to pick (custody must have it at the step's instrument) or to place
  // (R2 must hold it); "" for the plate custody has there (the one R2 holds).
  StepRecord do_step(const config::ProtocolStep& step, int run_index, const ProgressFn& progress = {},
                     const std::string& plate = "");
  // A Run step that does not wait: it returns once the instrument has started, with the
  // record's outcome kRan and `run_ends_s` the instrument's own estimate of its end (a
  // later pick there waits for it). Batches run this way; protocols wait (do_step).
  StepRecord start_run(const config::ProtocolStep& step, int run_index, double& run_ends_s);

  // Custody as the operator tells it: one plate in this instrument (position 0), or held by
  // R2 (the gripper is closed on it and the grip checked). Every earlier plate is forgotten.
  void assume_plate_in(const std::string& instrument);
  // A batch's plates where the operator put them (ids unique, instruments the lab's,
  // positions inside their slots; std::invalid_argument naming the plate otherwise).
  void assume_plates(const std::vector<PlateCustody>& plates);
  const std::vector<PlateCustody>& custody() const noexcept { return custody_; }
  // Every store's own report of its full slots against custody: "" when they agree, else
  // the first disagreement, naming the instrument, the slot and the plate.
  std::string check_stores_against_custody();
  bool assume_plate_in_gripper();
  void assume_no_plate();
  // Custody says R2 holds the plate (a journal after a stop): adopted, nothing commanded.
  void assume_plate_held_by_r2();
  // Custody against R2's gripper. Waits up to `settle_s` of loop time for the gripper to
  // report a healthy state, then compares its grip with custody. "" when they agree;
  // otherwise both facts, and every step is refused without moving until custody is told
  // again (assume_*) and checked again. The controller never opens a gripper to find out.
  std::string check_gripper_against_custody(double settle_s = 2.0);
  const std::string& custody_mismatch() const noexcept { return custody_mismatch_; }
  // The operator teaches VL's handover for an instrument where it stands (the study
  // hard-codes it before each test, section 2.5). Without a teach VL uses the lab file.
  void teach_vl_handover(const std::string& instrument, const Eigen::Isometry3d& T_map_inst);
  // Forgets every instrument's remembered marker and touch pose: the next visit to each
  // looks and touches afresh.
  void forget_instrument_memory() {
    marker_memory_.clear();
    touch_memory_.clear();
  }

  ExecutorHooks& hooks() noexcept { return hooks_; }
  // A signal number set asynchronously (SIGINT, SIGTERM): the executor finishes the motion
  // under way, then parks R1, keeps the plate in R2 and stops; the step names the signal.
  // `stop` holds 0 (go on), a signal number, or kStopByOperator; `operator_abort_cause`
  // names the operator's abort (which API call) in the records.
  static constexpr int kStopByOperator = -1;
  void set_stop_request(const std::atomic<int>* stop, std::string operator_abort_cause = {}) {
    stop_ = stop;
    operator_abort_cause_ = std::move(operator_abort_cause);
  }
  int stop_requested() const noexcept { return stop_ ? stop_->load(std::memory_order_relaxed) : 0; }
  // "interrupted (SIGTERM)" or the operator's abort, for the records.
  std::string stop_cause() const;
  const std::vector<std::string>& trace() const noexcept { return trace_; }
  Strategy strategy() const noexcept { return strategy_; }
  void set_strategy(Strategy s) noexcept { strategy_ = s; }
  bool plate_in_gripper() const noexcept { return held_plate() != nullptr; }
  const PlateCustody* held_plate() const noexcept;
  const config::LabConfig& lab() const noexcept { return lab_; }
  double now_s() const noexcept { return link_.now_s(); }

 private:
  struct Visit;
  StationEvent run_job(StationJob job, Visit& v, StepRecord& rec);
  StationEvent job_navigate(Visit& v);
  StationEvent job_dock(Visit& v);
  StationEvent job_localize_marker(Visit& v, bool search);
  StationEvent job_touch(Visit& v, bool retry);
  StationEvent job_solve(Visit& v);
  StationEvent job_place(Visit& v, StepRecord& rec);
  StationEvent job_pick(Visit& v, StepRecord& rec);
  StationEvent job_retract(Visit& v);
  void job_safe_stop(Visit& v, StepRecord& rec);
  StepRecord run_instrument(const config::ProtocolStep& step, Visit& v, StepRecord rec, bool wait);
  // Holds while the visit's instrument runs (never touched or picked from while it does),
  // up to its own estimate plus kRunOverrunS; false with v.error on a stop or an overrun.
  bool wait_while_running(Visit& v);
  static constexpr double kRunOverrunS = 120.0;
  PlateCustody* plate_at(const std::string& instrument, const std::string& id);  // lowest position first
  // R2's TCP targets for the visit's handover (approach, insertion, handover, retreat).
  geometry::HandoverPoses r2_handover_tcp_targets(const Visit& v) const;
  // From the approach pose into the nest: compliant where R2's robot measures force (ends
  // on the seat), else by position to the release height. False: the plate is still in R2
  // (v.error says why) and R2 is back at the approach pose where it could move.
  bool insert_plate(Visit& v, const geometry::HandoverPoses& tcp);

  bool move_with_retries(const char* arm, const Eigen::Isometry3d& goal, const std::function<fsm::MoveStatus()>& move);
  bool move_r1(const Eigen::Isometry3d& T_R1base_goal, double tolerance_m);
  bool move_r2(const Eigen::Isometry3d& T_R2base_goal, double tolerance_m);
  bool move_r1_safely(const Eigen::Isometry3d& T_world_tcp);
  // R2 to its handover approach, planned; `then` are the handover's next legs (into the
  // nest, the retreat), which must stay clear of R1 too (R1 parks first if not).
  bool move_r2_safely(const Eigen::Isometry3d& T_R2base_goal, const Visit& v, const std::vector<Eigen::Isometry3d>& then);
  // Plans the arm's path against the cell (geometry::CellPlanner) and moves along it; false
  // with last_move_failure_ naming the obstacle when no path is clear. Planning time is
  // in the trace ("plan R1: 3 legs, 42 checks, 0.051 ms").
  bool move_planned(const char* arm, const Eigen::Isometry3d& T_world_tcp);
  geometry::CellPlanner instrument_cell();  // the current instrument's boxes at their newest estimate
  geometry::ArmBody r1_body() const;
  geometry::ArmBody r2_body(bool with_plate) const;
  bool park_arms(bool keep_r2_high);
  bool wait_for_base(std::string& error);
  Eigen::Isometry3d T_world_map_believed();
  hal::InstrumentInterface& instrument(const std::string& name);
  void log(const std::string& line);

  config::RobotConfig robot_;
  config::LabConfig lab_;
  ControllerLink& link_;
  hal::CameraInterface& camera_;
  hal::MobileBaseInterface& base_;
  std::map<std::string, hal::InstrumentInterface*> instruments_;
  Strategy strategy_;
  StationLimits limits_;
  ExecutorHooks hooks_;
  JobRunner jobs_;
  // Per marker family, shared with the jobs that use them.
  std::map<std::string, std::shared_ptr<const geometry::marker::MarkerDetector>> detectors_;
  geometry::marker::CameraModel camera_model_;
  std::map<std::string, Eigen::Isometry3d> T_map_inst_taught_;
  std::map<std::string, Eigen::Isometry3d> marker_memory_;  // last T_map_marker estimate per station
  // Per station, from its last good touch: the instrument in its marker's frame
  // (T_marker_inst), placed on a later visit's marker look (lab.yaml localize: on_change).
  std::map<std::string, Eigen::Isometry3d> touch_memory_;
  std::vector<PlateCustody> custody_;
  double waited_s_ = 0.0;    // loop time the current job held for a run (its own phase)
  std::string custody_mismatch_;
  std::string last_move_failure_;
  std::string last_blocked_by_;    // the obstacle that refused the last planned motion ("" if none)
  std::optional<Eigen::Isometry3d> T_world_inst_localised_;  // the current station's, once the touches found it  // why the last failed move ended, for the step's error
  std::string current_station_;
  std::vector<std::string> trace_;
  const std::atomic<int>* stop_ = nullptr;
  std::string operator_abort_cause_;
};

}  // namespace platehand::fsm::executor
