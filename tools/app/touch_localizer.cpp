#include "tools/app/touch_localizer.hpp"

namespace platehand::app {

TouchLocalizeOutcome TouchLocalizer::localize(const geometry::Pose& T_world_corner_prior) {
  TouchLocalizeOutcome out;
  const double t0 = session_.sim_time_s();
  geometry::TouchPlan plan;
  if (!geometry::plan_corner_touches(T_world_corner_prior, options_.plan, plan)) {
    out.result.error = geometry::LocalizationError::kTooFewPoints;
    return out;
  }
  const geometry::Pose T_base_world =
      session_.cell().arm_params(drivers::sim::ArmId::kR1).T_world_base.inverse();
  out.contacts.count = 0;
  out.contacts.probe_radius_m = session_.cell().arm_params(drivers::sim::ArmId::kR1).probe_sphere_radius_m;

  auto touch_one = [&](int i, bool retouch) -> bool {
    const geometry::PlannedTouch& t = plan.touches[static_cast<std::size_t>(i)];
    SimTouchOutcome o;
    // A failed touch (miss, force limit, timeout) is tried once more before giving up.
    for (int attempt = 0; attempt < 2; ++attempt) {
      if (before_touch) before_touch(i, t, retouch || attempt > 0);
      o = session_.touch(t.point_ref, t.outward_normal_ref, options_.standoff_m, options_.approach_speed_mps);
      ++out.touches;
      if (after_touch) after_touch(i, o);
      if (o.result.failure == fsm::TouchFailure::kNone && o.result.has_contact) break;
    }
    if (o.result.failure != fsm::TouchFailure::kNone || !o.result.has_contact) {
      out.touch_failure = o.result.failure;
      out.failed_face = t.face;
      return false;
    }
    geometry::FaceContact c;
    c.face = t.face;
    c.centre = o.result.contact_point_base;
    c.approach = o.result.approach_direction_base;
    out.contacts.contacts[static_cast<std::size_t>(i)] = c;
    (void)T_base_world;
    return true;
  };

  for (int i = 0; i < plan.count; ++i)
    if (!touch_one(i, false)) {
      out.sim_duration_s = session_.sim_time_s() - t0;
      return out;
    }
  out.contacts.count = plan.count;
  out.result = geometry::solve_touch_localization(out.contacts, options_.solver);
  for (;;) {
    // Outliers name their faces; a failed geometric check names the face it concerns.
    auto faces = out.result.retouch_face;
    if (!out.result.ok() && out.result.error_face >= 1) faces[static_cast<std::size_t>(out.result.error_face - 1)] = true;
    if (!(faces[0] || faces[1] || faces[2]) || out.retouch_rounds >= options_.max_retouch_rounds) break;
    ++out.retouch_rounds;
    for (int i = 0; i < plan.count; ++i) {
      const int face = plan.touches[static_cast<std::size_t>(i)].face;
      if (!faces[static_cast<std::size_t>(face - 1)]) continue;
      out.retouched_face[static_cast<std::size_t>(face - 1)] = true;
      if (!touch_one(i, true)) {
        out.sim_duration_s = session_.sim_time_s() - t0;
        return out;
      }
    }
    out.result = geometry::solve_touch_localization(out.contacts, options_.solver);
  }
  out.ok = out.result.ok();
  out.sim_duration_s = session_.sim_time_s() - t0;
  return out;
}

}  // namespace platehand::app
