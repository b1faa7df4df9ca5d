#pragma once
// Where to touch: points on the three faces around an instrument corner, planned from a
// prior estimate of the corner frame (from the marker). Pure geometry.
#include <array>

#include "geometry/se3.hpp"

namespace platehand::geometry {

// Corner frame (as `inst`): origin at the corner, z = face 1 outward (up), x = face 2
// outward, y = z × x; face 3's outward normal is face3_sign · y.
struct TouchPlanSpec {
  std::array<int, 3> points_per_face{3, 2, 1};   // the study's 3-2-1
  double spacing_m = 0.040;                      // between co-planar points (study: 40 mm)
  double edge_inset_m = 0.012;                   // first point this far from the edges
  double side_depth_m = 0.012;                   // side-face points this far below face 1
  double face3_sign = 1.0;
};

struct PlannedTouch {
  int face = 0;
  Eigen::Vector3d point_ref = Eigen::Vector3d::Zero();   // on the (prior) face
  Eigen::Vector3d outward_normal_ref = Eigen::Vector3d::Zero();
};

struct TouchPlan {
  static constexpr int kMax = 24;
  std::array<PlannedTouch, kMax> touches{};
  int count = 0;
};

// Returns false if the spec asks for more than kMax points or under 1 per face.
bool plan_corner_touches(const Pose& T_ref_corner, const TouchPlanSpec& spec, TouchPlan& out) noexcept;

}  // namespace platehand::geometry
