#include "geometry/pose_filter.hpp"

#include <random>

#include <gtest/gtest.h>

#include "geometry/handover.hpp"

namespace platehand::geometry {
namespace {

TEST(PoseFilter, AveragesNoiseAndRejectsAFlip) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n(0, 1);
  const Pose truth = make_pose_rpy(0.3, -0.1, 0.5, 0.1, -0.2, 0.7);
  PoseFilter f;
  for (int i = 0; i < 20; ++i) {
    Vector6d d;
    d << n(rng) * 1e-3, n(rng) * 1e-3, n(rng) * 1e-3, n(rng) * 0.005, n(rng) * 0.005, n(rng) * 0.005;
    f.add(boxplus(truth, d));
  }
  // A planar-marker flip: same position, mirrored tilt.
  f.add(truth * make_pose_rpy(0, 0, 0, deg_to_rad(40), 0, 0));
  const PoseFilterResult r = f.estimate();
  ASSERT_EQ(r.status, PoseFilterStatus::kOk);
  EXPECT_EQ(r.rejected, 1);
  EXPECT_LT(translation_error(r.mean, truth), 0.6e-3);
  EXPECT_LT(rotation_error_rad(r.mean, truth), deg_to_rad(0.2));
}

TEST(PoseFilter, LevelsZAxisForAssumptionIII) {
  PoseFilterOptions o;
  o.level_z = true;
  PoseFilter f(o);
  const Pose tilted = make_pose_rpy(0, 0, 0, deg_to_rad(2), deg_to_rad(-1), deg_to_rad(30));
  for (int i = 0; i < 3; ++i) f.add(tilted);
  const PoseFilterResult r = f.estimate();
  ASSERT_EQ(r.status, PoseFilterStatus::kOk);
  EXPECT_NEAR(r.mean.linear().col(2).z(), 1.0, 1e-12);
  // Heading kept.
  EXPECT_NEAR(std::atan2(r.mean.linear()(1, 0), r.mean.linear()(0, 0)), deg_to_rad(30), deg_to_rad(0.1));
}

TEST(PoseFilter, EmptyAndNonFinite) {
  PoseFilter f;
  EXPECT_EQ(f.estimate().status, PoseFilterStatus::kEmpty);
  Pose bad = Pose::Identity();
  bad.translation().x() = std::nan("");
  f.add(bad);
  EXPECT_EQ(f.estimate().status, PoseFilterStatus::kNonFinite);
}

TEST(QuaternionAverage, SignInvariant) {
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  Eigen::Quaterniond b = a;
  b.coeffs() *= -1.0;
  const Eigen::Quaterniond q[2] = {a, b};
  EXPECT_NEAR(average_quaternions(q, 2).angularDistance(a), 0.0, 1e-9);
}

TEST(Handover, ComposesThroughWorldAndPlansApproach) {
  const Pose T_world_R1 = make_pose_rpy(0, 0.2, 0, 0, 0, 0);
  const Pose T_world_R2 = make_pose_rpy(0, -0.2, 0, 0, 0, 0.1);
  const Pose T_R1_inst = make_pose_rpy(0.5, -0.1, 0.2, 0, 0, 0.3);
  const Pose T_inst_handover = make_pose_rpy(-0.05, -0.04, 0.01, 0, 0, kPi / 2);
  const Pose T_R2_handover = handover_in_r2(T_world_R2, T_world_R1, T_R1_inst, T_inst_handover);
  EXPECT_TRUE((T_world_R2 * T_R2_handover).isApprox(T_world_R1 * T_R1_inst * T_inst_handover, 1e-12));
  HandoverPoses p;
  HandoverApproach a;
  ASSERT_TRUE(plan_handover(T_R2_handover, a, p));
  // Placed from above: the approach is 30 mm above the seat along the handover frame's z.
  const Eigen::Vector3d up = T_R2_handover.linear().col(2);
  EXPECT_NEAR((p.T_R2_0_approach.translation() - T_R2_handover.translation()).dot(up), 0.030, 1e-12);
  EXPECT_NEAR((p.T_R2_0_retreat.translation() - T_R2_handover.translation()).dot(up), 0.040, 1e-12);
  a.slide_in_direction = Eigen::Vector3d::Zero();
  EXPECT_FALSE(plan_handover(T_R2_handover, a, p));
}

}  // namespace
}  // namespace platehand::geometry
