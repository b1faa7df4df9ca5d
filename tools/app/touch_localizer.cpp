#include "tools/app/touch_localizer.hpp"

#include <algorithm>

namespace platehand::app {

bool TouchLocalizer::touch_one(int i, bool retouch, TouchLocalizeOutcome& out) {
  const geometry::PlannedTouch& t = plan_.touches[static_cast<std::size_t>(i)];
  SimTouchOutcome o;
  // A failed touch (miss, force limit, timeout) is tried again up to the limit.
  for (int attempt = 0; attempt < std::max(1, options_.touch_attempts); ++attempt) {
    if (before_touch) before_touch(i, t, retouch || attempt > 0);
    const bool teleport = options_.teleport_between_touches || !transfer;
    if (!teleport) {
      geometry::Pose pre = geometry::Pose::Identity();
      pre.linear() = SimTouchSession::probe_orientation_world();
      pre.translation() = t.point_ref + t.outward_normal_ref *
          (session_.cell().arm_params(drivers::sim::ArmId::kR1).probe_sphere_radius_m + options_.standoff_m + 0.010);
      transfer(pre);
    }
    o = session_.touch(t.point_ref, t.outward_normal_ref, options_.standoff_m, options_.approach_speed_mps, teleport);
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
  return true;
}

void TouchLocalizer::retouch(TouchLocalizeOutcome& out, const std::array<bool, 3>& faces) {
  const double t0 = session_.sim_time_s();
  ++out.retouch_rounds;
  for (int i = 0; i < plan_.count; ++i) {
    const int face = plan_.touches[static_cast<std::size_t>(i)].face;
    if (!faces[static_cast<std::size_t>(face - 1)]) continue;
    out.retouched_face[static_cast<std::size_t>(face - 1)] = true;
    if (!touch_one(i, true, out)) {
      out.ok = false;
      out.sim_duration_s += session_.sim_time_s() - t0;
      return;
    }
  }
  if (options_.solve) {
    out.result = geometry::solve_touch_localization(out.contacts, options_.solver);
    out.ok = out.result.ok();
  }
  out.sim_duration_s += session_.sim_time_s() - t0;
}

TouchLocalizeOutcome TouchLocalizer::localize(const geometry::Pose& T_world_corner_prior) {
  TouchLocalizeOutcome out;
  const double t0 = session_.sim_time_s();
  if (!geometry::plan_corner_touches(T_world_corner_prior, options_.plan, plan_)) {
    out.result.error = geometry::LocalizationError::kTooFewPoints;
    return out;
  }
  out.plan = plan_;
  out.contacts.count = 0;
  out.contacts.probe_radius_m = session_.cell().arm_params(drivers::sim::ArmId::kR1).probe_sphere_radius_m;
  for (int i = 0; i < plan_.count; ++i)
    if (!touch_one(i, false, out)) {
      out.sim_duration_s = session_.sim_time_s() - t0;
      return out;
    }
  out.contacts.count = plan_.count;
  out.sim_duration_s = session_.sim_time_s() - t0;
  if (!options_.solve) return out;
  out.result = geometry::solve_touch_localization(out.contacts, options_.solver);
  out.ok = out.result.ok();
  for (int round = 0; round < options_.max_retouch_rounds; ++round) {
    // Outliers name their faces; a failed geometric check names the face it concerns.
    auto faces = out.result.retouch_face;
    if (!out.result.ok() && out.result.error_face >= 1) faces[static_cast<std::size_t>(out.result.error_face - 1)] = true;
    if (!(faces[0] || faces[1] || faces[2])) break;
    retouch(out, faces);
    if (out.touch_failure != fsm::TouchFailure::kNone) break;
  }
  out.sim_duration_s = session_.sim_time_s() - t0;
  return out;
}

}  // namespace platehand::app
