#pragma once
// The robot's action times from what the executor measured: each station visit's phase
// times (StepRecord::phases, the `run --json` shape) update a running mean per phase, with
// the prior counting as one sample; each drive's excess over distance / speed becomes the
// drives' fixed overhead (turning and settling), and a drive to the waypoint the base is
// at the re-docking drive. Non-RT.
#include <array>
#include <vector>

#include "fsm/executor/records.hpp"
#include "fsm/scheduler/lab_model.hpp"

namespace platehand::fsm::scheduler {

class ActionTimeEstimator {
 public:
  explicit ActionTimeEstimator(const ActionTimes& prior = {});

  // One visit's record; `previous_station` is where the base drove from ("" for none).
  // Steps that did not succeed, and runs (no robot action), are left out. The lab gives
  // the drive's distance time.
  void observe(const LabModel& lab, const executor::StepRecord& step, const std::string& previous_station);
  // A run's steps in order.
  void observe_run(const LabModel& lab, const std::vector<executor::StepRecord>& steps);

  ActionTimes estimate() const noexcept;
  // Each phase's shortest observed time (0 for a phase never observed): the times no
  // action has been seen to beat, for a lower bound over measured runs.
  ActionTimes minimum() const noexcept;
  int visits() const noexcept { return visits_; }

 private:
  enum Phase { kDock, kLook, kTouch, kPick, kPlace, kRetract, kDrive, kRedock, kPhaseCount };
  void add(Phase phase, double seconds) noexcept;
  ActionTimes prior_;
  std::array<double, kPhaseCount> sum_{};
  std::array<int, kPhaseCount> count_{};
  std::array<double, kPhaseCount> min_{};
  int visits_ = 0;
};

}  // namespace platehand::fsm::scheduler
