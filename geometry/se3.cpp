#include "geometry/se3.hpp"

#include <cmath>

#include <Eigen/SVD>

namespace platehand::geometry {

Pose make_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) noexcept {
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

Pose make_pose_rpy(double x, double y, double z, double roll, double pitch, double yaw) noexcept {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return make_pose(R, Eigen::Vector3d(x, y, z));
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) noexcept {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) noexcept {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity() + skew(w);
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) noexcept {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

Pose boxplus(const Pose& T, const Vector6d& d) noexcept {
  return make_pose(exp_so3(d.tail<3>()) * T.linear(), T.translation() + d.head<3>());
}

Vector6d boxminus(const Pose& a, const Pose& b) noexcept {
  Vector6d d;
  d.head<3>() = a.translation() - b.translation();
  d.tail<3>() = log_so3(a.linear() * b.linear().transpose());
  return d;
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) noexcept {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

double translation_error(const Pose& a, const Pose& b) noexcept {
  return (a.translation() - b.translation()).norm();
}

double rotation_error_rad(const Pose& a, const Pose& b) noexcept {
  // Through the quaternion (atan2): precise near zero, unlike acos of the trace.
  return Eigen::AngleAxisd(Eigen::Matrix3d(a.linear().transpose() * b.linear())).angle();
}

bool is_proper_rotation(const Eigen::Matrix3d& R, double tolerance) noexcept {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() <= tolerance * 10.0 + 1e-12 &&
         std::abs(R.determinant() - 1.0) <= tolerance * 10.0 + 1e-12;
}

}  // namespace platehand::geometry
