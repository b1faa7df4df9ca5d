#pragma once
// A TCP pose pointing down (the probe's way), turned by angle_z: the EGM tests' one helper.
#include <cmath>

#include <Eigen/Geometry>

namespace platehand::drivers::abb_egm {

inline Eigen::Isometry3d pose(double x, double y, double z, double angle_z = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(angle_z, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

}  // namespace platehand::drivers::abb_egm
