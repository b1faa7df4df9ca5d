#include "drivers/sim/world/sim_cell.hpp"

#include <gtest/gtest.h>

#include "drivers/sim/in_process/sim_drivers.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::sim {
namespace {

SimCellParams quiet_params() {
  SimCellParams p = default_cell_params();
  p.r1.noise = ArmNoise{0, 0, 0, 0};
  p.r2.noise = ArmNoise{0, 0, 0, 0};
  return p;
}

void run(SimCell& cell, ArmId id, const hal::ArmCommand& cmd, std::int64_t& t, double seconds) {
  cell.latch_arm_command(id, cmd);
  for (int i = 0; i < static_cast<int>(seconds * 1000); ++i) {
    t += 1'000'000;
    cell.advance_arm(id, t);
  }
}

TEST(SimCell, PositionModeReachesTargetWithinSpeedLimit) {
  SimCell cell(quiet_params());
  std::int64_t t = 0;
  cell.advance_arm(ArmId::kR2, t);
  const Eigen::Vector3d start = cell.arm_truth(ArmId::kR2).position_base_m;
  hal::ArmCommand cmd;
  cmd.mode = hal::ArmMode::kPosition;
  cmd.position.T_base_tcp.translation() = start + Eigen::Vector3d(0.1, 0.05, 0.0);
  cmd.position.T_base_tcp.linear() = cell.arm_truth(ArmId::kR2).R_base_tcp;
  cmd.position.max_linear_speed_mps = 0.2;
  double peak_speed = 0;
  cell.latch_arm_command(ArmId::kR2, cmd);
  for (int i = 0; i < 3000; ++i) {
    t += 1'000'000;
    cell.advance_arm(ArmId::kR2, t);
    peak_speed = std::max(peak_speed, cell.arm_truth(ArmId::kR2).velocity_base_mps.norm());
  }
  EXPECT_LT((cell.arm_truth(ArmId::kR2).position_base_m - cmd.position.T_base_tcp.translation()).norm(), 1e-5);
  EXPECT_LE(peak_speed, 0.2 + 1e-9);
  EXPECT_GT(peak_speed, 0.15);
}

TEST(SimCell, ImpedanceSettlesOnItsTargetInFreeSpace) {
  SimCell cell(quiet_params());
  std::int64_t t = 0;
  cell.advance_arm(ArmId::kR2, t);
  hal::ArmCommand cmd;
  cmd.mode = hal::ArmMode::kImpedance;
  cmd.impedance.T_base_tcp.linear() = cell.arm_truth(ArmId::kR2).R_base_tcp;
  cmd.impedance.T_base_tcp.translation() = cell.arm_truth(ArmId::kR2).position_base_m + Eigen::Vector3d(0, 0, 0.002);
  cmd.impedance.stiffness.setConstant(800);
  cmd.impedance.damping.setConstant(40);
  run(cell, ArmId::kR2, cmd, t, 1.0);
  EXPECT_LT((cell.arm_truth(ArmId::kR2).position_base_m - cmd.impedance.T_base_tcp.translation()).norm(), 1e-6);
}

TEST(SimCell, ProbePressedIntoBoxFeelsForceAndStopsMoving) {
  SimCell cell(quiet_params());
  const OrientedBox& box = cell.box(0);
  const Eigen::Isometry3d T_base_world = cell.arm_params(ArmId::kR1).T_world_base.inverse();
  const Eigen::Vector3d above_world = box.T_world_box * Eigen::Vector3d(0, 0, box.half_extents_m.z() + 0.006);
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  start.translation() = T_base_world * above_world;
  std::int64_t t = 0;
  cell.set_arm_pose(ArmId::kR1, start, t);
  hal::ArmCommand cmd;
  cmd.mode = hal::ArmMode::kImpedance;
  cmd.impedance.T_base_tcp = start;
  cmd.impedance.T_base_tcp.translation().z() -= 0.010;  // 9 mm into the box: pushes 7.2 N
  cmd.impedance.stiffness.setConstant(800);
  cmd.impedance.damping.setConstant(40);
  run(cell, ArmId::kR1, cmd, t, 1.0);
  const ArmTruth& x = cell.arm_truth(ArmId::kR1);
  EXPECT_TRUE(x.in_contact);
  EXPECT_LT(x.velocity_base_mps.norm(), 1e-5);
  EXPECT_NEAR(x.contact_force_base_n.z(), 800 * 0.009, 0.1);
  EXPECT_LT(x.contact_depth_m, 2e-5);  // a rigid instrument: microns
  EXPECT_GE(cell.first_contact_ns(ArmId::kR1), 0);
}

TEST(SimCell, WorkspaceSphereLimitsReach) {
  SimCell cell(quiet_params());
  std::int64_t t = 0;
  cell.advance_arm(ArmId::kR2, t);
  hal::ArmCommand cmd;
  cmd.mode = hal::ArmMode::kPosition;
  cmd.position.T_base_tcp.translation() = Eigen::Vector3d(5.0, 0, 0.3);
  cmd.position.T_base_tcp.linear() = cell.arm_truth(ArmId::kR2).R_base_tcp;
  cmd.position.max_linear_speed_mps = 1.0;
  run(cell, ArmId::kR2, cmd, t, 3.0);
  const auto& P = cell.arm_params(ArmId::kR2);
  EXPECT_LE((cell.arm_truth(ArmId::kR2).position_base_m - P.workspace_centre_base_m).norm(), P.workspace_radius_m + 1e-9);
  EXPECT_GT(cell.workspace_violations(ArmId::kR2), 0u);
}

TEST(SimCell, RejectsZeroSizeBox) {
  SimCellParams p = default_cell_params();
  p.boxes[0].size_m.y() = 0.0;
  EXPECT_THROW(SimCell cell(p), std::invalid_argument);
}

TEST(SimGripper, ClosesOnAPlateAndDetectsTheGrip) {
  rt::VirtualClock clock;
  SimCell cell(quiet_params());
  SimGripperDriver gripper(cell);
  ASSERT_EQ(gripper.configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(gripper.activate(), hal::CallbackReturn::kSuccess);
  cell.set_object_between_fingers(0.08548);
  hal::GripperCommand close;
  close.width_m = 0.07;
  close.force_n = 20;
  close.speed_mps = 0.05;
  hal::GripperState s;
  ASSERT_EQ(gripper.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s), hal::ReturnType::kOk);
  ASSERT_EQ(gripper.write(hal::CycleInfo{clock.now_ns(), 1'000'000}, close), hal::ReturnType::kOk);
  for (int i = 0; i < 2000; ++i) {
    clock.advance(1'000'000);
    ASSERT_EQ(gripper.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s), hal::ReturnType::kOk);
  }
  EXPECT_TRUE(s.grip_detected);
  EXPECT_FALSE(s.busy);
  EXPECT_NEAR(s.width_m, 0.08548, 3e-4);
  close.width_m = -1;  // garbage never reaches the fingers
  EXPECT_EQ(gripper.write(hal::CycleInfo{clock.now_ns(), 1'000'000}, close), hal::ReturnType::kError);
  EXPECT_EQ(gripper.rejected_commands(), 1u);
}

TEST(SimArmDriver, RejectsNonFiniteCommandAndKeepsSafeOne) {
  rt::VirtualClock clock;
  SimCell cell(quiet_params());
  SimArmDriver arm(cell, ArmId::kR2, clock);
  hal::ArmState s;
  EXPECT_EQ(arm.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s), hal::ReturnType::kError);  // not active yet
  ASSERT_EQ(arm.configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(arm.activate(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(arm.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s), hal::ReturnType::kOk);
  hal::ArmCommand cmd;
  cmd.mode = hal::ArmMode::kPosition;
  cmd.position.T_base_tcp = s.T_base_tcp;
  EXPECT_EQ(arm.write(hal::CycleInfo{clock.now_ns(), 1'000'000}, cmd), hal::ReturnType::kOk);
  cmd.position.T_base_tcp.translation().x() = std::nan("");
  EXPECT_EQ(arm.write(hal::CycleInfo{clock.now_ns(), 1'000'000}, cmd), hal::ReturnType::kError);
  EXPECT_EQ(arm.last_rejection(), hal::CommandCheck::kNonFinite);
  EXPECT_EQ(arm.rejected_commands(), 1u);
}

TEST(SimArm, FrozenStreamRepeatsTheLastSample) {
  SimCell cell(default_cell_params());
  hal::ArmState a, b;
  cell.advance_arm(ArmId::kR1, 0);
  cell.sample_arm(ArmId::kR1, a);
  cell.arm_faults(ArmId::kR1).freeze_stream = true;
  cell.advance_arm(ArmId::kR1, 1'000'000);
  cell.sample_arm(ArmId::kR1, b);
  EXPECT_EQ(a.header.sequence, b.header.sequence);
  EXPECT_EQ(a.header.stamp_ns, b.header.stamp_ns);
}

}  // namespace
}  // namespace platehand::drivers::sim
