#include "hal/command_check.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace platehand::hal {
namespace {

ArmCommand position_at(double x) {
  ArmCommand c;
  c.mode = ArmMode::kPosition;
  c.position.T_base_tcp.translation() = Eigen::Vector3d(x, 0, 0);
  return c;
}

TEST(CommandCheck, AcceptsASaneCommand) {
  EXPECT_EQ(check_arm_command(position_at(0.3), nullptr, 0.001, {}), CommandCheck::kOk);
}

TEST(CommandCheck, RejectsNonFiniteTargets) {
  ArmCommand c = position_at(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(check_arm_command(c, nullptr, 0.001, {}), CommandCheck::kNonFinite);
  c = position_at(0.1);
  c.position.max_linear_speed_mps = std::numeric_limits<double>::infinity();
  EXPECT_EQ(check_arm_command(c, nullptr, 0.001, {}), CommandCheck::kNonFinite);
}

TEST(CommandCheck, RejectsANonRotation) {
  ArmCommand c = position_at(0.1);
  c.position.T_base_tcp.linear() *= 2.0;
  EXPECT_EQ(check_arm_command(c, nullptr, 0.001, {}), CommandCheck::kNotOrthonormal);
}

TEST(CommandCheck, RateLimitsTargetJumps) {
  const ArmCommand a = position_at(0.3);
  // 0.5 m/s * 1 ms = 0.5 mm allowed.
  EXPECT_EQ(check_arm_command(position_at(0.3004), &a, 0.001, {}), CommandCheck::kOk);
  EXPECT_EQ(check_arm_command(position_at(0.302), &a, 0.001, {}), CommandCheck::kLinearRateExceeded);
  ArmCommand turned = a;
  turned.position.T_base_tcp.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_EQ(check_arm_command(turned, &a, 0.001, {}), CommandCheck::kAngularRateExceeded);
}

TEST(CommandCheck, ImpedanceGainsAndForceLimit) {
  ArmCommand c;
  c.mode = ArmMode::kImpedance;
  c.impedance.stiffness.setConstant(500);
  c.impedance.damping.setConstant(20);
  EXPECT_EQ(check_arm_command(c, nullptr, 0.001, {}), CommandCheck::kOk);
  c.impedance.stiffness(2) = -1;
  EXPECT_EQ(check_arm_command(c, nullptr, 0.001, {}), CommandCheck::kNegativeGain);
  c.impedance.stiffness(2) = 500;
  c.impedance.force_limit_n = 1000;
  EXPECT_EQ(check_arm_command(c, nullptr, 0.001, {}), CommandCheck::kBadLimit);
}

}  // namespace
}  // namespace platehand::hal
