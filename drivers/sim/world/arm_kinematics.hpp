#pragma once
// Where an arm really is for the pose its controller reports: the nominal kinematic model
// against the real arm's (joint zero offsets, link lengths). The arm is a shoulder (yaw,
// pitch) and an elbow placing a spherical wrist, which carries the TCP along its z. RT-safe.
#include <Eigen/Geometry>

#include "drivers/sim/world/sim_params.hpp"

namespace platehand::drivers::sim {

struct TcpPose {
  Eigen::Vector3d position_base_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_base_tcp = Eigen::Matrix3d::Identity();
};

// RT. The real TCP for a reported one; the reported one itself when `errors` has none.
TcpPose physical_tcp(const ArmKinematicErrors& errors, const Eigen::Vector3d& shoulder_base_m,
                     const Eigen::Vector3d& reported_position_base_m, const Eigen::Matrix3d& reported_R_base_tcp) noexcept;

}  // namespace platehand::drivers::sim
