#pragma once
// Handover pose for R2 (study section 2.4.4) and the plate motions derived from it.
// T_R2_0_handover = T_R2_0_world · T_world_R1_0 · T_R1_0_inst · T_inst_handover.
#include "geometry/se3.hpp"

namespace platehand::geometry {

struct HandoverApproach {
  double clearance_m = 0.030;      // how far before the nest the plate is lined up
  // Direction the plate slides into the nest, in the handover frame (default: straight
  // down its -z, i.e. placed from above).
  Eigen::Vector3d slide_in_direction = -Eigen::Vector3d::UnitZ();
  double release_drop_m = 0.0;     // released this far above the nest seat
  double retreat_m = 0.040;        // after release, back out this far
};

struct HandoverPoses {
  Pose T_R2_0_handover = Pose::Identity();   // plate seated in the nest
  Pose T_R2_0_approach = Pose::Identity();   // lined up, clearance before insertion
  Pose T_R2_0_insertion = Pose::Identity();  // where the plate is released
  Pose T_R2_0_retreat = Pose::Identity();    // gripper after backing off
};

Pose handover_in_r2(const Pose& T_world_R2_0, const Pose& T_world_R1_0, const Pose& T_R1_0_inst,
                    const Pose& T_inst_handover) noexcept;

// Returns false if the slide-in direction is not a usable unit vector.
bool plan_handover(const Pose& T_R2_0_handover, const HandoverApproach& approach, HandoverPoses& out) noexcept;

}  // namespace platehand::geometry
