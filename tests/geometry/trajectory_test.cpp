#include "geometry/trajectory.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace platehand::geometry {
namespace {

void expect_profile_respects_limits(const SpeedProfile& p, double v, double a) {
  double last_s = 0.0;
  for (double t = 0.0; t <= p.duration() + 0.01; t += 1e-4) {
    double s, ds, dds;
    p.evaluate(t, s, ds, dds);
    EXPECT_GE(s, last_s - 1e-12);
    EXPECT_LE(ds, v * (1 + 1e-9));
    EXPECT_LE(std::abs(dds), a * (1 + 1e-9));
    last_s = s;
  }
  double s, ds, dds;
  p.evaluate(p.duration(), s, ds, dds);
  EXPECT_NEAR(s, p.distance(), 1e-12);
  EXPECT_EQ(ds, 0.0);
}

TEST(SpeedProfile, JerkLimitedWithCruise) {
  SpeedProfile p;
  ASSERT_TRUE(p.plan(0.5, 0.1, 0.5, 5.0));
  expect_profile_respects_limits(p, 0.1, 0.5);
  // Cruise 0.1 m/s: total time > distance / speed.
  EXPECT_GT(p.duration(), 5.0);
  double s, ds, dds;
  p.evaluate(p.duration() / 2, s, ds, dds);
  EXPECT_NEAR(ds, 0.1, 1e-9);
  EXPECT_NEAR(s, 0.25, 1e-9);  // symmetric
}

TEST(SpeedProfile, ShortMoveNeverReachesLimits) {
  for (double jerk : {5.0, 0.0}) {  // S-curve and trapezoid
    SpeedProfile p;
    ASSERT_TRUE(p.plan(0.001, 0.1, 0.5, jerk));
    expect_profile_respects_limits(p, 0.1, 0.5);
  }
}

TEST(SpeedProfile, RejectsBadLimits) {
  SpeedProfile p;
  EXPECT_FALSE(p.plan(1.0, 0.0, 1.0, 1.0));
  EXPECT_FALSE(p.plan(std::numeric_limits<double>::quiet_NaN(), 1.0, 1.0, 1.0));
  EXPECT_FALSE(p.plan(-1.0, 1.0, 1.0, 1.0));
}

TEST(CartesianSegment, StraightLineWithSlerp) {
  const Pose a = make_pose_rpy(0, 0, 0, 0, 0, 0);
  const Pose b = make_pose_rpy(0.2, 0.1, 0, 0, 0, kPi / 2);
  CartesianSegment seg;
  ASSERT_TRUE(seg.plan(a, b, MotionLimits{}));
  EXPECT_GT(seg.duration(), 0.0);
  for (double t = 0; t <= seg.duration(); t += seg.duration() / 20) {
    const CartesianSample s = seg.evaluate(t);
    // Every point lies on the segment.
    const Eigen::Vector3d p = s.T_base_tcp.translation();
    EXPECT_NEAR(p.y(), 0.5 * p.x(), 1e-9);
    EXPECT_TRUE(is_proper_rotation(s.T_base_tcp.linear(), 1e-9));
    EXPECT_LE(s.twist.head<3>().norm(), MotionLimits{}.max_speed_mps * (1 + 1e-9));
    EXPECT_LE(s.twist.tail<3>().norm(), MotionLimits{}.max_angular_speed_radps * (1 + 1e-9));
  }
  const CartesianSample end = seg.evaluate(seg.duration() + 1);
  EXPECT_TRUE(end.finished);
  EXPECT_TRUE(end.T_base_tcp.isApprox(b, 1e-12));
  // Halfway in time the rotation is halfway (same normalised progress).
  const CartesianSample mid = seg.evaluate(seg.duration() / 2);
  EXPECT_NEAR(rotation_error_rad(a, mid.T_base_tcp), kPi / 4, 1e-6);
}

TEST(CartesianSegment, ZeroLengthFinishesImmediately) {
  CartesianSegment seg;
  const Pose a = make_pose_rpy(0.1, 0, 0, 0, 0, 0);
  ASSERT_TRUE(seg.plan(a, a, MotionLimits{}));
  EXPECT_TRUE(seg.evaluate(0).finished);
}

}  // namespace
}  // namespace platehand::geometry
