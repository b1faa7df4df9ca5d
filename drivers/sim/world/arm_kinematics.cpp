#include "drivers/sim/world/arm_kinematics.hpp"

#include <algorithm>
#include <cmath>

namespace platehand::drivers::sim {

TcpPose physical_tcp(const ArmKinematicErrors& k, const Eigen::Vector3d& shoulder, const Eigen::Vector3d& p,
                     const Eigen::Matrix3d& R) noexcept {
  TcpPose out{p, R};
  if (!k.any()) return out;
  const Eigen::Vector3d tool = Eigen::Vector3d(0, 0, k.tool_length_m);
  const Eigen::Vector3d r = p - R * tool - shoulder;  // wrist centre from the shoulder
  // The nominal model's joint angles for that wrist centre (the controller's IK).
  const double l1 = k.upper_arm_m, l2 = k.forearm_m;
  const double q1 = std::atan2(r.y(), r.x());
  const double s = std::hypot(r.x(), r.y()), z = r.z();
  const double d = std::clamp(std::hypot(s, z), std::abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6);
  const double q3 = std::acos(std::clamp((d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0));
  const double q2 = std::atan2(z, s) - std::atan2(l2 * std::sin(q3), l1 + l2 * std::cos(q3));
  // The same joint angles on the real arm.
  const auto& o = k.joint_offset_rad;
  const double a1 = q1 + o[0], a2 = q2 + o[1], a3 = q3 + o[2];
  const double L1 = l1 + k.upper_arm_error_m, L2 = l2 + k.forearm_error_m;
  const double radial = L1 * std::cos(a2) + L2 * std::cos(a2 + a3), height = L1 * std::sin(a2) + L2 * std::sin(a2 + a3);
  // The nominal solve may have clamped an unreachable centre: keep the radial excess.
  const double excess = std::hypot(s, z) - d;
  const Eigen::Vector3d dir_nominal = std::hypot(s, z) > 1e-9 ? Eigen::Vector3d(r / std::hypot(s, z)) : Eigen::Vector3d::Zero();
  const Eigen::Vector3d wrist =
      shoulder + Eigen::Vector3d(std::cos(a1) * radial, std::sin(a1) * radial, height) + dir_nominal * excess;
  // The forearm turns by the yaw and pitch offsets, and the wrist joints' offsets turn the tool.
  const Eigen::Matrix3d turn = (Eigen::AngleAxisd(a1, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(-(o[1] + o[2]), Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(-q1, Eigen::Vector3d::UnitZ())).toRotationMatrix();
  const Eigen::Matrix3d wrist_offset = (Eigen::AngleAxisd(o[3], Eigen::Vector3d::UnitX()) *
                                        Eigen::AngleAxisd(o[4], Eigen::Vector3d::UnitY()) *
                                        Eigen::AngleAxisd(o[5], Eigen::Vector3d::UnitZ())).toRotationMatrix();
  out.R_base_tcp = turn * R * wrist_offset;
  out.position_base_m = wrist + out.R_base_tcp * tool;
  return out;
}

}  // namespace platehand::drivers::sim
