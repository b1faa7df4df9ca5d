#include "geometry/handover.hpp"

#include <cmath>

namespace platehand::geometry {

Pose handover_in_r2(const Pose& T_world_R2_0, const Pose& T_world_R1_0, const Pose& T_R1_0_inst,
                    const Pose& T_inst_handover) noexcept {
  return T_world_R2_0.inverse() * T_world_R1_0 * T_R1_0_inst * T_inst_handover;
}

bool plan_handover(const Pose& T_R2_0_handover, const HandoverApproach& a, HandoverPoses& out) noexcept {
  if (!a.slide_in_direction.allFinite() || a.slide_in_direction.norm() < 1e-9 || !std::isfinite(a.clearance_m) ||
      !std::isfinite(a.retreat_m) || !std::isfinite(a.release_drop_m))
    return false;
  const Eigen::Vector3d slide_h = a.slide_in_direction.normalized();
  const Eigen::Vector3d slide_r2 = T_R2_0_handover.linear() * slide_h;
  out.T_R2_0_handover = T_R2_0_handover;
  out.T_R2_0_insertion = T_R2_0_handover;
  out.T_R2_0_insertion.translation() -= slide_r2 * a.release_drop_m;
  out.T_R2_0_approach = T_R2_0_handover;
  out.T_R2_0_approach.translation() -= slide_r2 * a.clearance_m;
  out.T_R2_0_retreat = T_R2_0_handover;
  out.T_R2_0_retreat.translation() -= slide_r2 * a.retreat_m;
  return true;
}

}  // namespace platehand::geometry
