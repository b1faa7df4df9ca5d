#pragma once
// Six-point (or more) touch localisation: plan the touches from a prior corner estimate,
// run each through `touch` (the RT touch routine, on whatever arm drives it), solve, and
// re-touch the faces the solver names as holding outliers. Non-RT orchestration.
#include <functional>

#include "fsm/station_fsm.hpp"
#include "fsm/touch_routine.hpp"
#include "geometry/touch_localization.hpp"
#include "geometry/touch_plan.hpp"

namespace platehand::fsm::executor {

struct TouchLocalizerOptions {
  geometry::TouchPlanSpec plan;
  geometry::LocalizationOptions solver;
  double standoff_m = 0.008;
  double approach_speed_mps = 0.010;
  int max_retouch_rounds = 3;
  int touch_attempts = fsm::StationLimits{}.touch_attempts;  // tries of one touch before it counts as failed
  double probe_radius_m = 0.005;  // what the robot believes its probe sphere is
  // How R1 gets near each touch: `transfer` (a real move) or, when it is not set, the
  // touch function's own pre-positioning (evals of the touch itself).
  // Off: leave the solve to the caller (the lab runs it as a non-RT job).
  bool solve = true;
};

struct TouchLocalizeOutcome {
  bool ok = false;
  geometry::LocalizationResult result;     // in the plan's frame
  geometry::ContactSet contacts;           // the final contact set
  int touches = 0;
  int retouch_rounds = 0;
  std::array<bool, 3> retouched_face{};
  fsm::TouchFailure touch_failure = fsm::TouchFailure::kNone;
  int failed_face = 0;
  double duration_s = 0.0;  // on the loop clock
  geometry::TouchPlan plan;               // where it touched
};

// One touch: the probe starts standoff_m (sphere surface to face) out along
// `outward_normal`, approaches along -normal, and the routine's result comes back (in the
// frame of the plan). `pre_position`: the touch function places the probe itself.
using TouchFunction = std::function<fsm::TouchResult(const Eigen::Vector3d& face_point, const Eigen::Vector3d& outward_normal,
                                                     double standoff_m, double approach_speed_mps, bool pre_position)>;

class TouchLocalizer {
 public:
  TouchLocalizer(TouchFunction touch, std::function<double()> now_s, const TouchLocalizerOptions& options)
      : touch_(std::move(touch)), now_s_(std::move(now_s)), options_(options) {}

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
  std::function<void(int index, const fsm::TouchResult& result)> after_touch;
  // With teleport off: move R1 (really, through the loop) to this world pose before a touch.
  std::function<void(const geometry::Pose& T_world_tcp)> transfer;

 private:
  bool touch_one(int index, bool retouch, TouchLocalizeOutcome& out);
  TouchFunction touch_;
  std::function<double()> now_s_;
  TouchLocalizerOptions options_;
  geometry::TouchPlan plan_;
};

}  // namespace platehand::fsm::executor
