#include "fsm/executor/touch_localizer.hpp"

#include <algorithm>

namespace platehand::fsm::executor {

bool TouchLocalizer::touch_one(int i, bool retouch, TouchLocalizeOutcome& out) {
  const geometry::PlannedTouch& t = plan_.touches[static_cast<std::size_t>(i)];
  fsm::TouchResult o;
  // A failed touch (miss, force limit, timeout) is tried again up to the limit.
  for (int attempt = 0; attempt < std::max(1, options_.touch_attempts); ++attempt) {
    if (before_touch) before_touch(i, t, retouch || attempt > 0);
    const bool pre_position = !transfer;
    if (!pre_position) {
      geometry::Pose pre = geometry::Pose::Identity();
      pre.linear() = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();  // probe down
      pre.translation() = t.point_ref + t.outward_normal_ref * (options_.probe_radius_m + options_.standoff_m + 0.010);
      transfer(pre);
    }
    o = touch_(t.point_ref, t.outward_normal_ref, options_.standoff_m, options_.approach_speed_mps, pre_position);
    ++out.touches;
    if (after_touch) after_touch(i, o);
    if (o.failure == fsm::TouchFailure::kNone && o.has_contact) break;
  }
  if (o.failure != fsm::TouchFailure::kNone || !o.has_contact) {
    out.touch_failure = o.failure;
    out.failed_face = t.face;
    return false;
  }
  geometry::FaceContact c;
  c.face = t.face;
  c.centre = o.contact_point_base;
  c.approach = o.approach_direction_base;
  out.contacts.contacts[static_cast<std::size_t>(i)] = c;
  return true;
}

void TouchLocalizer::retouch(TouchLocalizeOutcome& out, const std::array<bool, 3>& faces) {
  const double t0 = now_s_();
  ++out.retouch_rounds;
  for (int i = 0; i < plan_.count; ++i) {
    const int face = plan_.touches[static_cast<std::size_t>(i)].face;
    if (!faces[static_cast<std::size_t>(face - 1)]) continue;
    out.retouched_face[static_cast<std::size_t>(face - 1)] = true;
    if (!touch_one(i, true, out)) {
      out.ok = false;
      out.duration_s += now_s_() - t0;
      return;
    }
  }
  if (options_.solve) {
    out.result = geometry::solve_touch_localization(out.contacts, options_.solver);
    out.ok = out.result.ok();
  }
  out.duration_s += now_s_() - t0;
}

TouchLocalizeOutcome TouchLocalizer::localize(const geometry::Pose& T_world_corner_prior) {
  TouchLocalizeOutcome out;
  const double t0 = now_s_();
  if (!geometry::plan_corner_touches(T_world_corner_prior, options_.plan, plan_)) {
    out.result.error = geometry::LocalizationError::kTooFewPoints;
    return out;
  }
  out.plan = plan_;
  out.contacts.count = 0;
  out.contacts.probe_radius_m = options_.probe_radius_m;
  for (int i = 0; i < plan_.count; ++i)
    if (!touch_one(i, false, out)) {
      out.duration_s = now_s_() - t0;
      return out;
    }
  out.contacts.count = plan_.count;
  out.duration_s = now_s_() - t0;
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
  out.duration_s = now_s_() - t0;
  return out;
}

}  // namespace platehand::fsm::executor
