#include "fsm/scheduler/action_times.hpp"

#include <algorithm>
#include <cmath>

namespace platehand::fsm::scheduler {

ActionTimeEstimator::ActionTimeEstimator(const ActionTimes& prior) : prior_(prior) {}

void ActionTimeEstimator::add(Phase phase, double seconds) noexcept {
  if (!std::isfinite(seconds) || seconds < 0) return;
  const auto i = static_cast<std::size_t>(phase);
  min_[i] = count_[i] == 0 ? seconds : std::min(min_[i], seconds);
  sum_[i] += seconds;
  ++count_[i];
}

void ActionTimeEstimator::observe(const LabModel& lab, const executor::StepRecord& step, const std::string& previous_station) {
  if (!step.ok || step.action == config::StepAction::kRun) return;
  ++visits_;
  double touch = 0.0;
  bool touched = false;
  for (const executor::PhaseTime& p : step.phases) {
    if (p.state == "DockVL") add(kDock, p.seconds);
    else if (p.state == "LocalizeMarker") add(kLook, p.seconds);
    else if (p.state == "PickPlate") add(kPick, p.seconds);
    else if (p.state == "PlacePlate") add(kPlace, p.seconds);
    else if (p.state == "Retract") add(kRetract, p.seconds);
    else if (p.state == "Touch" || p.state == "SolvePose") {
      touch += p.seconds;
      touched = touched || p.state == "Touch";
    } else if (p.state == "Navigate" && previous_station == step.station) {
      add(kRedock, p.seconds);
    } else if (p.state == "Navigate" && !previous_station.empty()) {
      // The drive beyond its distance time: turning, settling.
      const SiteIndex from = lab.find_site(previous_station), to = lab.find_site(step.station);
      // The model's travel holds its own overhead estimate: the distance time is the rest.
      if (from >= 0 && to >= 0)
        add(kDrive, std::max(0.0, p.seconds - (lab.travel_s[static_cast<std::size_t>(from)][static_cast<std::size_t>(to)] -
                                               lab.times.drive_overhead_s)));
    }
  }
  // A visit that reused a touch pose has no touch to count.
  if (touched) add(kTouch, touch);
}

void ActionTimeEstimator::observe_run(const LabModel& lab, const std::vector<executor::StepRecord>& steps) {
  std::string previous;
  for (const executor::StepRecord& s : steps) {
    observe(lab, s, previous);
    if (s.action != config::StepAction::kRun) previous = s.station;
  }
}

ActionTimes ActionTimeEstimator::estimate() const noexcept {
  auto mean = [&](Phase p, double prior) {
    const auto i = static_cast<std::size_t>(p);
    return (sum_[i] + prior) / static_cast<double>(count_[i] + 1);
  };
  ActionTimes t;
  t.dock_s = mean(kDock, prior_.dock_s);
  t.marker_look_s = mean(kLook, prior_.marker_look_s);
  t.touch_s = mean(kTouch, prior_.touch_s);
  t.pick_s = mean(kPick, prior_.pick_s);
  t.place_s = mean(kPlace, prior_.place_s);
  t.retract_s = mean(kRetract, prior_.retract_s);
  t.drive_overhead_s = mean(kDrive, prior_.drive_overhead_s);
  t.redock_drive_s = mean(kRedock, prior_.redock_drive_s);
  return t;
}

}  // namespace platehand::fsm::scheduler

namespace platehand::fsm::scheduler {

ActionTimes ActionTimeEstimator::minimum() const noexcept {
  auto least = [&](Phase p) { return count_[static_cast<std::size_t>(p)] > 0 ? min_[static_cast<std::size_t>(p)] : 0.0; };
  ActionTimes t;
  t.dock_s = least(kDock);
  t.marker_look_s = least(kLook);
  t.touch_s = least(kTouch);
  t.pick_s = least(kPick);
  t.place_s = least(kPlace);
  t.retract_s = least(kRetract);
  t.drive_overhead_s = least(kDrive);
  t.redock_drive_s = least(kRedock);
  return t;
}

}  // namespace platehand::fsm::scheduler
