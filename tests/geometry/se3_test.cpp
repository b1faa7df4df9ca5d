#include "geometry/se3.hpp"

#include <random>

#include <gtest/gtest.h>

namespace platehand::geometry {
namespace {

TEST(Se3, ComposesInTheTabConvention) {
  const Pose T_a_b = make_pose_rpy(1, 0, 0, 0, 0, kPi / 2);
  const Pose T_b_c = make_pose_rpy(0, 1, 0, 0, 0, 0);
  const Pose T_a_c = T_a_b * T_b_c;
  // c's origin is 1 along b's y, which is a's -x after the 90 deg yaw.
  EXPECT_LT(T_a_c.translation().norm(), 1e-12);
}

TEST(Se3, ExpLogRoundTripAndBoxOperators) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d w(u(rng), u(rng), u(rng));
    EXPECT_TRUE(log_so3(exp_so3(w)).isApprox(w, 1e-9));
    const Pose T = make_pose_rpy(u(rng), u(rng), u(rng), u(rng), u(rng), u(rng));
    Vector6d d;
    d << u(rng) * 0.1, u(rng) * 0.1, u(rng) * 0.1, u(rng) * 0.1, u(rng) * 0.1, u(rng) * 0.1;
    EXPECT_TRUE(boxminus(boxplus(T, d), T).isApprox(d, 1e-9));
  }
}

TEST(Se3, NearestRotationIsProper) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  M(2, 2) = -1.0;  // a reflection: the nearest proper rotation is not M itself
  const Eigen::Matrix3d R = nearest_rotation(M);
  EXPECT_TRUE(is_proper_rotation(R));
  const Eigen::Matrix3d noisy = exp_so3(Eigen::Vector3d(0.2, -0.1, 0.3)) + 0.01 * Eigen::Matrix3d::Ones();
  EXPECT_TRUE(is_proper_rotation(nearest_rotation(noisy)));
}

TEST(Se3, Errors) {
  const Pose a = make_pose_rpy(0, 0, 0, 0, 0, 0);
  const Pose b = make_pose_rpy(0.003, 0.004, 0, 0, 0, deg_to_rad(2.0));
  EXPECT_NEAR(translation_error(a, b), 0.005, 1e-12);
  EXPECT_NEAR(rad_to_deg(rotation_error_rad(a, b)), 2.0, 1e-9);
}

}  // namespace
}  // namespace platehand::geometry
