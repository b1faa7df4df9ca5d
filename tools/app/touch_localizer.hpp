#pragma once
// Six-point (or more) touch localisation in the simulated cell: plan the touches from a
// prior corner estimate, run each with the real RT touch routine, solve, and re-touch the
// faces the solver names as holding outliers. Non-RT orchestration.
#include <functional>

#include "fsm/station_fsm.hpp"
#include "geometry/touch_localization.hpp"
#include "geometry/touch_plan.hpp"
#include "tools/app/sim_touch_session.hpp"

namespace platehand::app {

struct TouchLocalizerOptions {
  geometry::TouchPlanSpec plan;
  geometry::LocalizationOptions solver;
  double standoff_m = 0.008;
  double approach_speed_mps = 0.010;
  int max_retouch_rounds = 3;
  int touch_attempts = fsm::StationLimits{}.touch_attempts;  // tries of one touch before it counts as failed
  // How R1 gets near each touch: teleport (evals of the touch itself) or `transfer`.
  bool teleport_between_touches = true;
  // Off: leave the solve to the caller (the lab runs it as a non-RT job).
  bool solve = true;
};

struct TouchLocalizeOutcome {
  bool ok = false;
  geometry::LocalizationResult result;     // in R1_0
  geometry::ContactSet contacts;           // the final contact set (R1_0)
  int touches = 0;
  int retouch_rounds = 0;
  std::array<bool, 3> retouched_face{};
  fsm::TouchFailure touch_failure = fsm::TouchFailure::kNone;
  int failed_face = 0;
  double sim_duration_s = 0.0;
  geometry::TouchPlan plan;               // where it touched
};

class TouchLocalizer {
 public:
  TouchLocalizer(SimTouchSession& session, const TouchLocalizerOptions& options)
      : session_(session), options_(options) {}

  // T_world_corner_prior: the corner frame as the marker (or a nominal layout) puts it.
  TouchLocalizeOutcome localize(const geometry::Pose& T_world_corner_prior);

  TouchLocalizerOptions& options() noexcept { return options_; }

  // Touch the planned points of `faces` again, replace their contacts in `outcome` and
  // solve again (the station's "touch that face again" recovery).
  void retouch(TouchLocalizeOutcome& outcome, const std::array<bool, 3>& faces);
  // Re-plan for an outcome produced by another localizer instance (same plan spec).
  void adopt_plan(const TouchLocalizeOutcome& outcome) { plan_ = outcome.plan; }

  // Called before each touch with its plan index and whether it is a re-touch;
  // the eval uses it to script false early contacts.
  std::function<void(int index, const geometry::PlannedTouch& touch, bool retouch)> before_touch;
  std::function<void(int index, const SimTouchOutcome& outcome)> after_touch;
  // With teleport off: move R1 (really, through the loop) to this world pose before a touch.
  std::function<void(const geometry::Pose& T_world_tcp)> transfer;

 private:
  bool touch_one(int index, bool retouch, TouchLocalizeOutcome& out);
  SimTouchSession& session_;
  TouchLocalizerOptions options_;
  geometry::TouchPlan plan_;
};

}  // namespace platehand::app
