#pragma once
// A batch of plates on the robot: the scheduler (fsm/scheduler) chooses each next
// transfer from the lab's state as the robot finds it, and the station executor carries
// it out: a pick where the plate is, a place at its next station, and there the
// instrument's run, started without waiting (a later pick there waits for its end). The
// state the scheduler sees is measured, not modelled: the loop time, where each plate is
// by custody, and when each run ends by the instrument's own estimate. The action times
// it plans with are updated from the phases the robot measured as it goes.
//
// The first failed step ends the batch where it stands (the executor has made it safe);
// custody says where every plate is. Non-RT.
#include <functional>
#include <string>
#include <vector>

#include "config/batch_config.hpp"
#include "config/lab_config.hpp"
#include "fsm/executor/station_executor.hpp"
#include "fsm/scheduler/action_times.hpp"
#include "fsm/scheduler/scheduler.hpp"

namespace platehand::fsm::batch {

using executor::StepRecord;

// One transfer as the robot did it, in loop time.
struct ExecutedTransfer {
  int plate = -1;            // index into the batch
  std::string from, to;      // stations
  double start_s = 0.0;      // the pick step began (the drive to `from`)
  double arrive_s = 0.0;     // docked and looked at `from`
  double ready_s = 0.0;      // the robot stopped waiting for the run there (= arrive_s when it did not)
  double pick_end_s = 0.0;
  double end_s = 0.0;        // the place step ended (and the run at `to` was started)
  double run_end_s = 0.0;    // the instrument's estimate of its run's end (= end_s when none)
  scheduler::Transfer planned;  // the scheduler's plan for it, in the same time base
};

struct PlateResult {
  std::string id;
  bool done = false;            // at the end of its workflow
  std::string at;               // where custody has it ("R2" or an instrument)
  double first_pick_s = -1.0, last_place_s = -1.0;
};

struct BatchRecord {
  bool completed = false;
  std::string failure;               // the step, station and cause that stopped it
  scheduler::Policy policy = scheduler::Policy::kDispatch;
  std::vector<StepRecord> steps;     // every pick, place and run start, in order (rec.run: the plate's index)
  std::vector<ExecutedTransfer> transfers;
  std::vector<PlateResult> plates;
  double start_s = 0.0, end_s = 0.0;  // loop time
  scheduler::ActionTimes measured_mean, measured_min;  // the robot's action times over this batch
  double makespan_s() const noexcept { return end_s - start_s; }
  double plates_per_hour() const noexcept;
};

// The scheduler's lab for a batch: lab_model's, and every processor runs each plate
// placed in it for its instrument's run_s.
scheduler::LabModel batch_lab_model(const config::LabConfig& lab, const scheduler::ActionTimes& times);
scheduler::Batch scheduler_batch(const config::BatchConfig& batch, const scheduler::LabModel& model);
// Where each plate starts, for custody (and a simulated world's fixtures).
std::vector<executor::PlateCustody> start_custody(const config::BatchConfig& batch, const config::LabConfig& lab);
// The slot a simulated world puts a plate at its instrument in: the store's slot, or -1 at
// a processor's one site.
int world_slot(const executor::PlateCustody& plate, const config::LabConfig& lab);

using StepJudge = std::function<void(StepRecord& record)>;

// Runs the batch from custody as start_custody gives it (the executor is told so, and
// every store's own report of its slots must agree, or nothing moves). `times`: the
// action times to start planning with (the built-in ones, or a measured estimate).
BatchRecord run_batch(executor::StationExecutor& executor, const config::LabConfig& lab, const config::BatchConfig& batch,
                      scheduler::Policy policy, const scheduler::ActionTimes& times = {},
                      const executor::ProgressFn& progress = {}, const StepJudge& judge = {});

}  // namespace platehand::fsm::batch
