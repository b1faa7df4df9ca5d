#pragma once
// SE(3) helpers on Eigen. Convention: T_a_b is the pose of frame b expressed in frame a,
// so p_a = T_a_b * p_b and T_a_c = T_a_b * T_b_c. (The study writes T_a_b as T^b_a.)
// Frames used across platehand are listed in docs/frames.md. All functions are RT-safe.
#include <Eigen/Geometry>

namespace platehand::geometry {

using Pose = Eigen::Isometry3d;
using Vector6d = Eigen::Matrix<double, 6, 1>;

Pose make_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) noexcept;
Pose make_pose_rpy(double x, double y, double z, double roll, double pitch, double yaw) noexcept;

// so(3)/SO(3) maps; the rotation-vector form (axis * angle).
Eigen::Matrix3d skew(const Eigen::Vector3d& v) noexcept;
Eigen::Matrix3d exp_so3(const Eigen::Vector3d& rotation_vector) noexcept;
Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) noexcept;

// Left-perturbation on SE(3) with decoupled [translation; rotation-vector] coordinates:
// boxplus(T, d) = (exp(d_w) * R, t + d_v). Simple, and exact enough for small steps.
Pose boxplus(const Pose& T, const Vector6d& delta) noexcept;
// [t_a - t_b; log(R_a * R_b^T)], the inverse of boxplus.
Vector6d boxminus(const Pose& T_a, const Pose& T_b) noexcept;

// Nearest rotation in the Frobenius sense (SVD, det forced +1).
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) noexcept;

double translation_error(const Pose& a, const Pose& b) noexcept;       // metres
double rotation_error_rad(const Pose& a, const Pose& b) noexcept;      // geodesic angle
bool is_proper_rotation(const Eigen::Matrix3d& R, double tolerance = 1e-9) noexcept;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double deg_to_rad(double deg) noexcept { return deg * kPi / 180.0; }
inline constexpr double rad_to_deg(double rad) noexcept { return rad * 180.0 / kPi; }

}  // namespace platehand::geometry
