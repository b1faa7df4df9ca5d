#pragma once
// Robot-world / hand-eye calibration (study equations 1-2): find X = T_R1tool_cam and
// Y = T_R1_0_marker from observations A_i = T_R1_0_R1tool_i, B_i = T_cam_marker_i, with
// A_i · X · B_i = Y. Closed-form start (Kronecker-product null space for the rotations,
// linear least squares for the translations), then Levenberg-Marquardt on SE(3)
// minimising the marker-observation error, which is where the noise is. Non-RT.
#include <string>
#include <vector>

#include "geometry/se3.hpp"

namespace platehand::geometry {

struct HandEyeObservation {
  Pose T_R1_0_R1tool = Pose::Identity();
  Pose T_cam_marker = Pose::Identity();
};

struct HandEyeOptions {
  // Rotation residuals are scaled to metres by this (≈ sigma_t / sigma_r of the marker).
  double rotation_weight_m_per_rad = 0.15;
  int max_iterations = 50;
  double min_rotation_spread_rad = deg_to_rad(10.0);  // per axis, below this: warning
  bool refine = true;
};

struct HandEyeResult {
  bool ok = false;
  std::string error;                 // why not ok
  Pose T_R1tool_cam = Pose::Identity();
  Pose T_R1_0_marker = Pose::Identity();
  Pose closed_form_T_R1tool_cam = Pose::Identity();
  Pose closed_form_T_R1_0_marker = Pose::Identity();
  std::vector<double> residual_translation_m;   // per observation, in the camera frame
  std::vector<double> residual_rotation_rad;
  double rms_translation_m = 0.0;
  double rms_rotation_rad = 0.0;
  Eigen::Vector3d rotation_spread_rad = Eigen::Vector3d::Zero();  // RMS of relative rotations per principal axis
  bool poorly_conditioned = false;
  std::string conditioning_warning;
  int iterations = 0;
};

HandEyeResult solve_hand_eye(const std::vector<HandEyeObservation>& observations,
                             const HandEyeOptions& options = {});

}  // namespace platehand::geometry
