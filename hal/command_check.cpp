#include "hal/command_check.hpp"

#include <cmath>

namespace platehand::hal {

const char* to_string(CommandCheck check) noexcept {
  switch (check) {
    case CommandCheck::kOk: return "ok";
    case CommandCheck::kNonFinite: return "non_finite";
    case CommandCheck::kNotOrthonormal: return "not_orthonormal";
    case CommandCheck::kNegativeGain: return "negative_gain";
    case CommandCheck::kLinearRateExceeded: return "linear_rate_exceeded";
    case CommandCheck::kAngularRateExceeded: return "angular_rate_exceeded";
    case CommandCheck::kBadLimit: return "bad_limit";
  }
  return "?";
}

namespace {
bool pose_is_finite(const Eigen::Isometry3d& T) noexcept { return T.matrix().allFinite(); }
bool rotation_is_orthonormal(const Eigen::Isometry3d& T) noexcept {
  const Eigen::Matrix3d R = T.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 && R.determinant() > 0.0;
}
const Eigen::Isometry3d& target_of(const ArmCommand& c) noexcept {
  return c.mode == ArmMode::kImpedance ? c.impedance.T_base_tcp : c.position.T_base_tcp;
}
}  // namespace

CommandCheck check_arm_command(const ArmCommand& command, const ArmCommand* previous, double dt_s,
                               const CommandLimits& limits) noexcept {
  if (command.mode == ArmMode::kIdle) return CommandCheck::kOk;
  const Eigen::Isometry3d& target = target_of(command);
  if (!pose_is_finite(target)) return CommandCheck::kNonFinite;
  if (!rotation_is_orthonormal(target)) return CommandCheck::kNotOrthonormal;
  if (command.mode == ArmMode::kPosition) {
    const auto& p = command.position;
    if (!std::isfinite(p.max_linear_speed_mps) || !std::isfinite(p.max_angular_speed_radps))
      return CommandCheck::kNonFinite;
    if (p.max_linear_speed_mps <= 0.0 || p.max_angular_speed_radps <= 0.0) return CommandCheck::kBadLimit;
  } else {
    const auto& i = command.impedance;
    if (!i.stiffness.allFinite() || !i.damping.allFinite() || !std::isfinite(i.force_limit_n) ||
        !i.measured_wrench_base.allFinite())
      return CommandCheck::kNonFinite;
    if ((i.stiffness.array() < 0.0).any() || (i.damping.array() < 0.0).any())
      return CommandCheck::kNegativeGain;
    if (i.force_limit_n <= 0.0 || i.force_limit_n > limits.max_force_limit_n) return CommandCheck::kBadLimit;
  }
  if (previous != nullptr && previous->mode == command.mode && dt_s > 0.0) {
    const Eigen::Isometry3d& before = target_of(*previous);
    const double jump_m = (target.translation() - before.translation()).norm();
    if (jump_m > limits.max_target_speed_mps * dt_s + 1e-9) return CommandCheck::kLinearRateExceeded;
    const double turn_rad = Eigen::AngleAxisd(before.linear().transpose() * target.linear()).angle();
    if (turn_rad > limits.max_target_angular_speed_radps * dt_s + 1e-9)
      return CommandCheck::kAngularRateExceeded;
  }
  return CommandCheck::kOk;
}

}  // namespace platehand::hal
