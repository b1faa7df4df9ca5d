#pragma once
// Cartesian arm stream: state in, command out, once per RT cycle. The measured wrench
// is not part of it: it has its own stream (hal/force_torque.hpp), as on the real robot.
#include <cstdint>

#include "hal/lifecycle.hpp"
#include "hal/types.hpp"

namespace platehand::hal {

enum class ArmMode : std::uint8_t { kIdle, kPosition, kImpedance };
const char* to_string(ArmMode mode) noexcept;

struct ArmState {
  StreamHeader header;
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();  // metres
  Vector6d tcp_twist = Vector6d::Zero();    // [v (m/s); w (rad/s)] in the base frame
  ArmMode active_mode = ArmMode::kIdle;
  // The wrench the robot itself measures at the TCP, where it reports one (EGM's
  // measuredForce); has_measured_wrench is false otherwise.
  Vector6d measured_wrench = Vector6d::Zero();
  bool has_measured_wrench = false;
};

struct CartesianPositionTarget {
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();
  double max_linear_speed_mps = 0.1;
  double max_angular_speed_radps = 0.5;
};

struct CartesianImpedanceTarget {
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();
  Vector6d stiffness = Vector6d::Zero();  // [N/m x3; N m/rad x3]
  Vector6d damping = Vector6d::Zero();    // [N s/m x3; N m s/rad x3]
  double force_limit_n = 15.0;            // spring force saturates here
  // The wrench the F/T stream measured this cycle, on the tool, in the base frame. A
  // driver whose robot takes positions only (ABB EGM) realises the impedance as an
  // admittance against it; a robot with its own impedance controller ignores it.
  Vector6d measured_wrench_base = Vector6d::Zero();
};

struct ArmCommand {
  StreamHeader header;
  ArmMode mode = ArmMode::kIdle;
  CartesianPositionTarget position;    // used when mode == kPosition
  CartesianImpedanceTarget impedance;  // used when mode == kImpedance
};

class ArmInterface : public LifecycleComponent {
 public:
  // RT: latest streamed state. A driver whose stream has not delivered a new sample
  // returns the previous one unchanged (same sequence), so staleness is visible.
  [[nodiscard]] virtual ReturnType read(const CycleInfo& cycle, ArmState& state) noexcept = 0;
  // RT: validated command for this cycle (see command_check.hpp).
  [[nodiscard]] virtual ReturnType write(const CycleInfo& cycle, const ArmCommand& command) noexcept = 0;
};

}  // namespace platehand::hal
