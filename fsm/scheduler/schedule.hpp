#pragma once
// A batch run on the scheduler's timing model, start to end, and the lower bound on any
// schedule's makespan that the lab's physics sets. Non-RT. These are the scheduler's own
// figures (`platehand eval schedule`); the robot's are measured by running it.
#include <string>
#include <vector>

#include "fsm/scheduler/scheduler.hpp"

namespace platehand::fsm::scheduler {

struct ScheduleResult {
  DecisionKind stop = DecisionKind::kBlocked;  // kDone when every plate finished
  std::vector<Transfer> transfers;
  double makespan_s = 0.0;
  std::vector<double> site_busy_s;    // per site: its runs' total
  double robot_busy_s = 0.0;          // driving, docking, localising, picking, placing
  std::vector<double> plate_in_lab_s; // per plate: its first pick to its last place
  double plates_per_hour() const noexcept;
};

ScheduleResult run_schedule(const LabModel& lab, const Batch& batch, Policy policy);

// The lower bound: the largest of
// - each single-slot site's: the first plate's earliest arrival there, every plate's run,
//   between two runs the robot's shortest turnaround (pick the plate that ran, place it at
//   its next site, fetch the next plate from its previous site, place it), and after the
//   last run the shortest way out to the end of a route;
// - the robot's: every transfer's drive to the plate, visit, pick, drive and place at
//   their shortest, and a touch at each site once (kOnChange);
// - a plate's critical path alone in the lab (with a touch at each site's first visit
//   when it is the batch's only plate).
// Every visit is costed at its cheapest (docking and a look; the touch too for
// kEveryVisit). Why each holds: docs/scheduling.md.
struct LowerBound {
  double makespan_s = 0.0;
  std::string binding;            // "site <name>", "robot" or "plate <id>"
  std::vector<double> site_s;     // per site (0 where it binds nothing)
  double robot_s = 0.0;
  double critical_path_s = 0.0;
};
LowerBound lower_bound(const LabModel& lab, const Batch& batch);

}  // namespace platehand::fsm::scheduler
