#include "geometry/hand_eye.hpp"

#include <random>

#include <gtest/gtest.h>

namespace platehand::geometry {
namespace {

std::vector<HandEyeObservation> make_data(const Pose& X, const Pose& Y, int n, double sigma_t, double sigma_r,
                                          double spread, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 1);
  std::vector<HandEyeObservation> obs;
  for (int i = 0; i < n; ++i) {
    const Pose T_marker_cam = make_pose_rpy(0.1 * u(rng), 0.1 * u(rng), 0.4, kPi + spread * u(rng), spread * u(rng),
                                            kPi * u(rng));
    HandEyeObservation o;
    o.T_R1_0_R1tool = Y * T_marker_cam * X.inverse();
    Vector6d d;
    d << g(rng) * sigma_t, g(rng) * sigma_t, g(rng) * sigma_t, g(rng) * sigma_r, g(rng) * sigma_r, g(rng) * sigma_r;
    o.T_cam_marker = T_marker_cam.inverse() * boxplus(Pose::Identity(), d);
    obs.push_back(o);
  }
  return obs;
}

TEST(HandEye, ExactDataIsRecoveredByTheClosedFormAlone) {
  std::mt19937_64 rng(1);
  const Pose X = make_pose_rpy(0.01, 0.06, 0.04, 0.1, -0.05, 0.4);
  const Pose Y = make_pose_rpy(0.5, 0.05, 0.2, 0, 0, 1.0);
  HandEyeOptions o;
  o.refine = false;
  const HandEyeResult r = solve_hand_eye(make_data(X, Y, 10, 0, 0, 0.6, rng), o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_LT(translation_error(r.T_R1tool_cam, X), 1e-9);
  EXPECT_LT(rotation_error_rad(r.T_R1tool_cam, X), 1e-9);
  EXPECT_LT(translation_error(r.T_R1_0_marker, Y), 1e-9);
  EXPECT_FALSE(r.poorly_conditioned);
}

TEST(HandEye, RefinementBeatsClosedFormOnNoisyData) {
  std::mt19937_64 rng(4);
  const Pose X = make_pose_rpy(0.01, 0.06, 0.04, 0.1, -0.05, 0.4);
  const Pose Y = make_pose_rpy(0.5, 0.05, 0.2, 0, 0, 1.0);
  double closed = 0, refined = 0;
  for (int k = 0; k < 20; ++k) {
    const HandEyeResult r = solve_hand_eye(make_data(X, Y, 15, 0.5e-3, deg_to_rad(0.2), 0.6, rng));
    ASSERT_TRUE(r.ok);
    closed += translation_error(r.closed_form_T_R1tool_cam, X);
    refined += translation_error(r.T_R1tool_cam, X);
    EXPECT_LT(rotation_error_rad(r.T_R1tool_cam, X), deg_to_rad(0.5));
    EXPECT_EQ(r.residual_translation_m.size(), 15u);
  }
  EXPECT_LT(refined, closed);
  EXPECT_LT(refined / 20, 2e-3);
}

TEST(HandEye, WarnsWhenRotationsSpanTooLittle) {
  std::mt19937_64 rng(9);
  const Pose X = make_pose_rpy(0.01, 0.06, 0.04, 0.1, -0.05, 0.4);
  const Pose Y = make_pose_rpy(0.5, 0.05, 0.2, 0, 0, 1.0);
  const HandEyeResult r = solve_hand_eye(make_data(X, Y, 10, 1e-4, 1e-4, 0.02, rng));
  EXPECT_TRUE(r.poorly_conditioned);
  EXPECT_FALSE(r.conditioning_warning.empty());
}

TEST(HandEye, RejectsTooFewOrNonFinite) {
  EXPECT_FALSE(solve_hand_eye({}).ok);
  std::vector<HandEyeObservation> obs(5);
  obs[2].T_cam_marker.translation().x() = std::nan("");
  EXPECT_FALSE(solve_hand_eye(obs).ok);
}

}  // namespace
}  // namespace platehand::geometry
