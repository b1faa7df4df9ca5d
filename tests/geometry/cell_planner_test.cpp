// The planner's collision checks (libccd GJK on swept volumes) and its re-planning over a
// transfer height, and the refusal that names the obstacle.
#include "geometry/cell_planner.hpp"

#include <gtest/gtest.h>

#include "geometry/se3.hpp"

namespace platehand::geometry {
namespace {

Eigen::Isometry3d at(double x, double y, double z) {
  return make_pose(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix(), Eigen::Vector3d(x, y, z));
}

ArmBody probe() {
  ArmBody b;
  b.parts.push_back({Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.025)), Eigen::Vector3d(0.005, 0.005, 0.025)});
  b.parts.push_back({Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.12)), Eigen::Vector3d(0.045, 0.045, 0.07)});
  return b;
}

CellBox instrument() {  // 200 mm cube on the deck, top at 200 mm
  return {"sealer box 0", Eigen::Isometry3d(Eigen::Translation3d(0.50, 0.0, 0.10)), Eigen::Vector3d(0.10, 0.10, 0.10)};
}

TEST(CellPlanner, AStraightPathThroughAnInstrumentIsPlannedOverIt) {
  CellPlanner cell;
  cell.add_box(instrument());
  const Eigen::Isometry3d start = at(0.30, 0.0, 0.15), goal = at(0.70, 0.0, 0.15);  // either side of it, below its top
  const SegmentCheck straight = cell.check_segment(probe(), start, goal);
  EXPECT_FALSE(straight.clear);
  EXPECT_EQ(straight.blocked_by, "sealer box 0");
  const PlannedPath p = cell.plan(probe(), start, goal, cell.top_z() + 0.05, 0.6);
  ASSERT_TRUE(p.ok) << p.blocked_by;
  ASSERT_EQ(p.waypoints.size(), 3u);  // up, across, down
  EXPECT_NEAR(p.waypoints[0].translation().z(), 0.25, 1e-9);
  Eigen::Isometry3d from = start;
  for (const auto& w : p.waypoints) {  // every leg of the plan is clear
    EXPECT_TRUE(cell.check_segment(probe(), from, w).clear);
    from = w;
  }
}

TEST(CellPlanner, ALowTransferHeightIsRaisedUntilTheWristClears) {
  CellPlanner cell;
  cell.add_box(instrument());
  // A transfer height below the instrument's top is raised step by step until every leg
  // clears it by the clearance.
  const PlannedPath p = cell.plan(probe(), at(0.30, 0.0, 0.15), at(0.70, 0.0, 0.15), 0.19, 0.6, 0.02);
  ASSERT_TRUE(p.ok);
  EXPECT_GT(p.transfer_z_m, 0.2 + 0.003);
}

TEST(CellPlanner, WithNoHeightClearTheMotionIsRefusedNamingTheObstacle) {
  CellPlanner cell;
  cell.add_box({"wall", Eigen::Isometry3d(Eigen::Translation3d(0.50, 0.0, 0.50)), Eigen::Vector3d(0.02, 0.5, 0.50)});
  const PlannedPath p = cell.plan(probe(), at(0.30, 0.0, 0.15), at(0.70, 0.0, 0.15), 0.25, 0.6);
  EXPECT_FALSE(p.ok);
  EXPECT_EQ(p.blocked_by, "wall");
  EXPECT_GT(p.checks, 0);
}

// R2's handover approach with R1 still beside the instrument after its touches: the other
// arm's volume is an obstacle; once R1 has parked, R2's path is clear.
TEST(CellPlanner, TheOtherArmStandingByTheInstrumentBlocksTheHandoverApproach) {
  ArmBody r2;
  r2.parts.push_back({Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.057)), Eigen::Vector3d(0.03, 0.07, 0.05)});
  r2.parts.push_back({Eigen::Isometry3d::Identity(), Eigen::Vector3d(0.064, 0.043, 0.007)});  // the plate
  const Eigen::Isometry3d r2_park = at(0.30, -0.20, 0.45), approach = at(0.50, -0.02, 0.25);
  CellPlanner near;
  near.add_arm("R1", probe(), at(0.50, 0.06, 0.22));  // R1 by the nest
  const SegmentCheck blocked = near.check_segment(r2, r2_park, approach);
  EXPECT_FALSE(blocked.clear);
  EXPECT_EQ(blocked.blocked_by, "R1");
  CellPlanner parked;
  parked.add_arm("R1", probe(), at(0.30, 0.20, 0.45));  // R1 at home
  EXPECT_TRUE(parked.check_segment(r2, r2_park, approach).clear);
}

TEST(CellPlanner, AClearStraightPathStaysStraight) {
  CellPlanner cell;
  cell.add_box(instrument());
  const PlannedPath p = cell.plan(probe(), at(0.30, 0.0, 0.40), at(0.70, 0.0, 0.40), cell.top_z() + 0.05, 0.6);
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.waypoints.size(), 1u);
}

}  // namespace
}  // namespace platehand::geometry
