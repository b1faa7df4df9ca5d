#include "drivers/sim/world/box_contact.hpp"

#include <random>

#include <gtest/gtest.h>

namespace platehand::drivers::sim {
namespace {

OrientedBox rotated_box() {
  OrientedBox b;
  b.T_world_box = Eigen::Isometry3d(Eigen::Translation3d(0.4, 0.1, 0.2)) *
                  Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX());
  b.half_extents_m = Eigen::Vector3d(0.05, 0.04, 0.03);
  return b;
}

TEST(BoxContact, SignedDistance) {
  OrientedBox b;
  b.half_extents_m = Eigen::Vector3d(1, 1, 1);
  EXPECT_NEAR(signed_distance_to_box(b, Eigen::Vector3d(3, 0, 0)), 2.0, 1e-12);
  EXPECT_NEAR(signed_distance_to_box(b, Eigen::Vector3d(0.5, 0, 0)), -0.5, 1e-12);
  EXPECT_NEAR(signed_distance_to_box(b, Eigen::Vector3d(2, 2, 1)), std::sqrt(2.0), 1e-12);
}

TEST(BoxContact, NoContactWhenSeparated) {
  const OrientedBox b = rotated_box();
  const Eigen::Vector3d top = b.T_world_box * Eigen::Vector3d(0, 0, 0.03 + 0.0051);
  EXPECT_FALSE(sphere_box_contact(b, top, 0.005).in_contact);
}

TEST(BoxContact, MatchesAnalyticFaceContactOnEveryFace) {
  const OrientedBox b = rotated_box();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.6, 0.6), depth(1e-6, 2e-4);
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {-1.0, 1.0}) {
      for (int k = 0; k < 20; ++k) {
        Eigen::Vector3d p_box(u(rng) * b.half_extents_m.x(), u(rng) * b.half_extents_m.y(), u(rng) * b.half_extents_m.z());
        const double d = depth(rng);
        p_box[axis] = sign * (b.half_extents_m[axis] + 0.005 - d);
        const SphereContact c = sphere_box_contact(b, b.T_world_box * p_box, 0.005);
        ASSERT_TRUE(c.in_contact);
        EXPECT_NEAR(c.depth_m, d, 1e-8);
        Eigen::Vector3d n_box = Eigen::Vector3d::Zero();
        n_box[axis] = sign;
        EXPECT_GT(c.normal.dot(b.T_world_box.linear() * n_box), 1.0 - 1e-6);
      }
    }
  }
}

}  // namespace
}  // namespace platehand::drivers::sim
