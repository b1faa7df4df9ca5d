#include "geometry/touch_plan.hpp"

namespace platehand::geometry {

bool plan_corner_touches(const Pose& T_ref_corner, const TouchPlanSpec& spec, TouchPlan& out) noexcept {
  out.count = 0;
  int total = 0;
  for (int n : spec.points_per_face) {
    if (n < 1) return false;
    total += n;
  }
  if (total > TouchPlan::kMax) return false;
  const double s3 = spec.face3_sign >= 0.0 ? 1.0 : -1.0;
  const double a = spec.edge_inset_m, d = spec.spacing_m, h = spec.side_depth_m;
  const Eigen::Vector3d n_local[3] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), s3 * Eigen::Vector3d::UnitY()};
  auto add = [&](int face, const Eigen::Vector3d& p_local) {
    PlannedTouch& t = out.touches[static_cast<std::size_t>(out.count++)];
    t.face = face;
    t.point_ref = T_ref_corner * p_local;
    t.outward_normal_ref = T_ref_corner.linear() * n_local[face - 1];
  };
  // Face 1 (z = 0): a grid inside both edges, -x inward, -s3 y inward.
  for (int i = 0; i < spec.points_per_face[0]; ++i) {
    const int col = i % 2, row = (i / 2) % 2, extra = i / 4;
    add(1, Eigen::Vector3d(-a - d * col - 0.5 * d * extra, -s3 * (a + d * row + 0.5 * d * extra), 0.0));
  }
  // Face 2 (x = 0): a row along -s3 y, further rows lower down.
  for (int i = 0; i < spec.points_per_face[1]; ++i) {
    const int col = i % 2, row = i / 2;
    add(2, Eigen::Vector3d(0.0, -s3 * (a + d * col + 0.5 * d * row), -h - 0.5 * h * row));
  }
  // Face 3 (y = 0): a row along -x.
  for (int i = 0; i < spec.points_per_face[2]; ++i) {
    const int col = i % 2, row = i / 2;
    add(3, Eigen::Vector3d(-a - d * col - 0.5 * d * row, 0.0, -h - 0.5 * h * row));
  }
  return true;
}

}  // namespace platehand::geometry
