// The RT thread and the executor's link to it: cycles never stop while a job runs.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "drivers/sim/world/sim_cell.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "drivers/sim/referee/placement_judge.hpp"
#include "fsm/controller_cycle.hpp"
#include "fsm/executor/controller_link.hpp"
#include "geometry/se3.hpp"
#include "rt/clock.hpp"

namespace platehand::fsm::executor {
namespace {

// R2's simulated gripper, with what a test makes it report on top: a plate gripped, and
// from a given loop time a fault (a Compute Box that stopped answering).
class ScriptedGripper final : public hal::GripperInterface {
 public:
  explicit ScriptedGripper(drivers::sim::SimCell& cell) : inner_(cell) {}
  bool report_grip = false;
  std::atomic<std::int64_t> fault_from_ns{-1};
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept override {
    const hal::ReturnType r = inner_.read(cycle, state);
    if (report_grip) state.grip_detected = true;
    if (const std::int64_t t = fault_from_ns.load(); t >= 0 && cycle.now_ns >= t) {
      state.fault = true;
      state.fault_cause = hal::GripperFault::kTimeout;
      return hal::ReturnType::kError;
    }
    return r;
  }
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::GripperCommand& command) noexcept override {
    return inner_.write(cycle, command);
  }

 protected:
  hal::CallbackReturn on_configure() override { return inner_.configure(); }
  hal::CallbackReturn on_activate() override { return inner_.activate(); }
  hal::CallbackReturn on_deactivate() override { return inner_.deactivate(); }

 private:
  drivers::sim::SimGripperDriver inner_;
};

struct Rig {
  explicit Rig(rt::Clock& c, std::int64_t period_ns, rt::RtPolicy policy = rt::RtPolicy::kBestEffort)
      : clock(c), cell(drivers::sim::default_cell_params()), r1(cell, drivers::sim::ArmId::kR1, clock),
        r2(cell, drivers::sim::ArmId::kR2, clock), ft(cell, drivers::sim::ArmId::kR1), tool(cell), gripper(cell),
        cycle(r1, ft, tool, r2, gripper, TouchParams{}, geometry::MotionLimits{0.15, 0.6, 6.0, 1.0, 4.0},
              geometry::MotionLimits{0.10, 0.6, 6.0, 1.0, 4.0}, 20'000'000, 20'000'000),
        loop(clock, period_ns, cycle, options(policy)),
        link(loop, cycle) {
    for (hal::LifecycleComponent* c : {static_cast<hal::LifecycleComponent*>(&r1), static_cast<hal::LifecycleComponent*>(&r2),
                                       static_cast<hal::LifecycleComponent*>(&ft), static_cast<hal::LifecycleComponent*>(&gripper),
                                       static_cast<hal::LifecycleComponent*>(&tool)}) {
      EXPECT_EQ(c->configure(), hal::CallbackReturn::kSuccess);
      EXPECT_EQ(c->activate(), hal::CallbackReturn::kSuccess);
    }
    const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
    cell.set_arm_pose(drivers::sim::ArmId::kR1, geometry::make_pose(down, Eigen::Vector3d(0.3, 0, 0.45)), clock.now_ns());
    cell.set_arm_pose(drivers::sim::ArmId::kR2, geometry::make_pose(down, Eigen::Vector3d(0.3, 0, 0.45)), clock.now_ns());
    loop.start();
  }
  static rt::RtSetupOptions options(rt::RtPolicy policy) {
    rt::RtSetupOptions o;
    o.policy = policy;
    o.prefault_stack_bytes = 64 * 1024;
    return o;
  }
  rt::Clock& clock;
  drivers::sim::SimCell cell;
  drivers::sim::SimArmDriver r1, r2;
  drivers::sim::SimForceTorqueDriver ft;
  drivers::sim::SimToolGripperDriver tool;
  ScriptedGripper gripper;
  ControllerCycle cycle;
  rt::RtLoopThread loop;
  ControllerLink link;
};

TEST(ControllerLink, CyclesKeepRunningDuringASlowJobUnderTheRealClock) {
  rt::MonotonicClock clock;
  constexpr std::int64_t kPeriodNs = 2'000'000;
  Rig rig(clock, kPeriodNs);
  JobRunner jobs;
  rig.link.hold_for(0.05);
  const std::uint64_t before = rig.loop.heartbeat();
  const auto t0 = std::chrono::steady_clock::now();
  const std::optional<int> answer = rig.link.run_job(jobs, [] {
    std::this_thread::sleep_for(std::chrono::milliseconds(400));  // a deliberately slow vision job
    return 42;
  }, 0.0);
  const double job_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::uint64_t during = rig.loop.heartbeat() - before;
  EXPECT_EQ(answer.value_or(0), 42);
  EXPECT_GE(static_cast<double>(during), 0.9 * job_s / (kPeriodNs * 1e-9)) << during << " cycles in " << job_s << " s";
  rig.loop.stop();
}

TEST(ControllerLink, VirtualClockAJobsResultArrivesAtItsBudget) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  JobRunner jobs;
  const std::int64_t t0 = clock.now_ns();
  const std::uint64_t before = rig.loop.heartbeat();
  (void)rig.link.run_job(jobs, [] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));  // its real duration does not matter
    return 0;
  }, 0.025);
  EXPECT_EQ(clock.now_ns() - t0, 25'000'000);
  EXPECT_EQ(rig.loop.heartbeat() - before, 25u);  // the arms held for every one of those cycles
  rig.loop.stop();
}

// A job that never finishes (a hung vision call) is no answer after its wall-time bound:
// the caller fails the step while the arms hold, and the runner's teardown does not hang
// on it or free what it uses.
TEST(ControllerLink, AStuckJobIsNoAnswerAfterItsBoundAndItsRunnerDoesNotHangOnIt) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  auto release = std::make_shared<std::atomic<bool>>(false);
  auto finished = std::make_shared<std::atomic<bool>>(false);
  {
    JobRunner jobs;
    const std::uint64_t before = rig.loop.heartbeat();
    const auto t0 = std::chrono::steady_clock::now();
    const std::optional<int> answer = rig.link.run_job(
        jobs,
        [release, finished] {
          while (!release->load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
          finished->store(true);
          return 1;
        },
        0.010, 0.2);
    EXPECT_FALSE(answer.has_value());
    EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.2);
    EXPECT_EQ(rig.loop.heartbeat() - before, 10u);  // the budget's cycles ran: the arms held
    // ~JobRunner here: waits kStuckJobWaitS, then leaves the stuck job to its own thread.
  }
  release->store(true);
  for (int i = 0; i < 1000 && !finished->load(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_TRUE(finished->load());  // it ran to its end on state it owns
  rig.loop.stop();
}

TEST(ControllerLink, MovesAndHoldsThroughTheRtThread) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Isometry3d goal = geometry::make_pose(down, Eigen::Vector3d(0.35, 0.05, 0.40));
  EXPECT_EQ(rig.link.move_r1(goal, 0.0005), MoveStatus::kArrived);
  EXPECT_LT((rig.link.status().r1_state.T_base_tcp.translation() - goal.translation()).norm(), 0.001);
  rig.link.hold_for(1.0);  // held, not drifting
  EXPECT_LT((rig.link.status().r1_state.T_base_tcp.translation() - goal.translation()).norm(), 0.001);
  EXPECT_EQ(rig.link.move_r2(goal, 0.0005), MoveStatus::kArrived);
  rig.loop.stop();
}

// A new controller (a restart, reload or reset) must not open a gripper that may hold a
// plate: R2's gripper keeps what it was doing until the executor commands it.
TEST(ControllerLink, R2sGripperIsLeftAsItIsUntilTheExecutorCommandsIt) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  hal::GripperCommand closed;  // what the last session left it doing
  closed.width_m = 0.075;
  rig.cell.latch_gripper_command(closed);
  rig.link.hold_for(1.0);
  EXPECT_NEAR(rig.cell.gripper_true_width_m(), 0.075, 1e-4);  // neither opened nor closed further
  EXPECT_EQ(rig.link.status().rejected_commands, 0u);
  hal::GripperCommand open;
  open.width_m = 0.105;
  rig.link.command_gripper(open);
  rig.link.hold_for(1.0);
  EXPECT_NEAR(rig.cell.gripper_true_width_m(), 0.105, 1e-4);
  rig.loop.stop();
}

// R2 carrying a plate watches its gripper every cycle: a gripper that faults mid-move
// stops the arm where it is within a cycle, and the move says why.
TEST(ControllerLink, R2CarryingAPlateStopsWithinACycleWhenItsGripperFaults) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  rig.gripper.report_grip = true;
  rig.link.hold_for(0.01);
  EXPECT_TRUE(rig.link.status().r2_holds_plate);
  const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Isometry3d far = geometry::make_pose(down, Eigen::Vector3d(0.30, 0.25, 0.45));  // 2.5 s at 0.1 m/s
  const std::int64_t fault_ns = clock.now_ns() + 500'000'000;
  rig.gripper.fault_from_ns = fault_ns;
  EXPECT_EQ(rig.link.move_r2(far, 0.0005), MoveStatus::kGripperFault);
  EXPECT_LE(clock.now_ns() - fault_ns, 2'000'000) << "ended more than 2 cycles after the fault";
  const Eigen::Vector3d at = rig.link.status().r2_state.T_base_tcp.translation();
  rig.link.hold_for(0.5);
  EXPECT_LT((rig.link.status().r2_state.T_base_tcp.translation() - at).norm(), 0.002) << "it held where it stopped";
  EXPECT_GT((at - far.translation()).norm(), 0.1);
  rig.loop.stop();
}

// Every transfer move watches force: a box moved into R1's path stops it on the contact,
// below the touch's force limit, instead of a blind push through it.
TEST(ControllerLink, R1MeetingAnObstacleInItsTransferPathStopsBelowTheForceLimit) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  const drivers::sim::SimCellParams params = drivers::sim::default_cell_params();
  drivers::sim::SceneEdit box;
  box.kind = drivers::sim::SceneEdit::Kind::kObstacle;
  box.obstacle.T_world_box = params.r1.T_world_base * Eigen::Translation3d(0.30, 0.10, 0.45);
  box.obstacle.half_extents_m = Eigen::Vector3d(0.05, 0.01, 0.10);
  ASSERT_TRUE(rig.cell.edits().push_from_non_rt(box));
  rig.link.hold_for(0.01);
  const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Isometry3d goal = geometry::make_pose(down, Eigen::Vector3d(0.30, 0.20, 0.45));
  EXPECT_EQ(rig.link.move_r1(goal, 0.0005), MoveStatus::kUnexpectedContact);
  const ControllerStatus st = rig.link.status();
  EXPECT_GT(st.r1_stop_force_n, TouchParams{}.transfer_contact_force_n);
  rig.link.hold_for(0.2);
  drivers::sim::CellTruth truth;
  ASSERT_TRUE(rig.cell.truth_out().read_from_non_rt(truth));
  // Stopped on the first cycle over 10 N and backed off 2 mm: the impact peaks below the
  // touch's force limit (15 N), far below the hardware's (60 N), and is relieved.
  EXPECT_LT(truth.peak_contact_force_n[0], TouchParams{}.force_limit_n) << "the impact's peak force";
  EXPECT_LT(rig.link.status().r1_state.T_base_tcp.translation().y(), 0.10) << "it stopped at the box, not through it";
  EXPECT_LT(truth.arms[0].contact_force_base_n.norm(), 1.0) << "the contact is relieved";
  std::printf("unexpected contact: stopped on %.1f N measured, impact peak %.1f N, %.2f N after backing off\n",
              st.r1_stop_force_n, truth.peak_contact_force_n[0], truth.arms[0].contact_force_base_n.norm());
  rig.loop.stop();
}

// R2 carrying a plate watches the force its robot measures (EGM measuredForce): a box
// moved into its path stops it on the plate's contact, and the plate stays in the fingers.
TEST(ControllerLink, R2CarryingAPlateIntoAnObstacleStopsBelowTheForceLimitAndKeepsIt) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  const drivers::sim::SimCellParams params = drivers::sim::default_cell_params();
  drivers::sim::SceneEdit plate;
  plate.kind = drivers::sim::SceneEdit::Kind::kPlateIntoR2;
  drivers::sim::SceneEdit box;
  box.kind = drivers::sim::SceneEdit::Kind::kObstacle;
  box.obstacle.T_world_box = params.r2.T_world_base * Eigen::Translation3d(0.30, 0.10, 0.45);
  box.obstacle.half_extents_m = Eigen::Vector3d(0.05, 0.01, 0.10);
  ASSERT_TRUE(rig.cell.edits().push_from_non_rt(plate));
  ASSERT_TRUE(rig.cell.edits().push_from_non_rt(box));
  rig.link.hold_for(0.01);
  const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Isometry3d goal = geometry::make_pose(down, Eigen::Vector3d(0.30, 0.20, 0.45));
  EXPECT_EQ(rig.link.move_r2(goal, 0.0005), MoveStatus::kUnexpectedContact);
  const ControllerStatus st = rig.link.status();
  EXPECT_GT(st.r2_stop_force_n, TouchParams{}.transfer_contact_force_n);
  rig.link.hold_for(0.2);
  drivers::sim::CellTruth truth;
  ASSERT_TRUE(rig.cell.truth_out().read_from_non_rt(truth));
  EXPECT_LT(truth.peak_contact_force_n[1], TouchParams{}.force_limit_n) << "the impact's peak force";
  // The plate's edge (42.7 mm from the TCP) met the box's face at y = 90 mm.
  EXPECT_LT(rig.link.status().r2_state.T_base_tcp.translation().y(), 0.09 - 0.0427 + 0.001) << "stopped at the box";
  EXPECT_LT(truth.arms[1].contact_force_base_n.norm(), 1.0) << "the contact is relieved";
  EXPECT_EQ(rig.cell.plate_state(), drivers::sim::SimCell::PlateState::kGripped) << "the plate is kept";
  std::printf("R2 unexpected contact: stopped on %.1f N measured, impact peak %.1f N\n", st.r2_stop_force_n,
              truth.peak_contact_force_n[1]);
  rig.loop.stop();
}

// R2's insertion is compliant: it ends on contact, on the seat where the plate is over the
// pocket and on the lip (lip_m higher) where it is not, both below the transfer limit.
TEST(ControllerLink, R2sInsertionEndsOnTheSeatOrOnTheLipBelowTheForceLimit) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  const drivers::sim::SimCellParams params = drivers::sim::default_cell_params();
  drivers::sim::NestPocket nest;
  nest.T_world_nest = params.r2.T_world_base * Eigen::Translation3d(0.30, 0.0, 0.20);
  drivers::sim::SceneEdit plate, pocket;
  plate.kind = drivers::sim::SceneEdit::Kind::kPlateIntoR2;
  pocket.kind = drivers::sim::SceneEdit::Kind::kNest;
  const double outset = nest.chamfer_m + nest.minor_tolerance_m;
  for (const auto& wall : drivers::sim::nest_walls(nest, outset)) pocket.boxes[pocket.box_count++] = wall;
  pocket.boxes[pocket.box_count++] = drivers::sim::nest_floor(nest, outset);
  ASSERT_TRUE(rig.cell.edits().push_from_non_rt(plate));
  ASSERT_TRUE(rig.cell.edits().push_from_non_rt(pocket));
  const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const double seat_tcp_z = 0.20 + 0.5 * drivers::sim::kPlateHeightM;  // the plate's centre on the seat
  auto insert_at = [&](double x_offset_m) {
    EXPECT_EQ(rig.link.move_r2(geometry::make_pose(down, Eigen::Vector3d(0.30 + x_offset_m, 0.0, seat_tcp_z + 0.03)), 0.0005),
              MoveStatus::kArrived);
    const MoveStatus s =
        rig.link.insert_r2(geometry::make_pose(down, Eigen::Vector3d(0.30 + x_offset_m, 0.0, seat_tcp_z - 0.003)), 5.0, 0.010);
    const ControllerStatus st = rig.link.status();
    EXPECT_EQ(s, MoveStatus::kContact);
    EXPECT_GT(st.r2_stop_force_n, 5.0);
    EXPECT_LT(st.r2_stop_force_n, TouchParams{}.transfer_contact_force_n);
    return st.r2_state.T_base_tcp.translation().z() - seat_tcp_z;
  };
  EXPECT_NEAR(insert_at(0.0), 0.0, 0.0002) << "on the seat";
  EXPECT_NEAR(insert_at(outset + 0.004), nest.lip_m, 0.0002) << "on the lip";
  drivers::sim::CellTruth truth;
  ASSERT_TRUE(rig.cell.truth_out().read_from_non_rt(truth));
  EXPECT_LT(truth.peak_contact_force_n[1], TouchParams{}.transfer_contact_force_n);
  EXPECT_EQ(rig.cell.plate_state(), drivers::sim::SimCell::PlateState::kGripped);
  rig.loop.stop();
}

TEST(ControllerLink, R1sPoseAtAPastStampComesFromTheRtSidesHistory) {
  rt::VirtualClock clock(0);
  Rig rig(clock, 1'000'000);
  rig.link.hold_for(0.05);
  const Eigen::Isometry3d start = rig.link.status().r1_state.T_base_tcp;
  const std::int64_t t_start = rig.link.now_ns();
  Eigen::Isometry3d goal = start;
  goal.translation().x() += 0.08;
  ASSERT_EQ(rig.link.move_r1(goal, 0.0005), MoveStatus::kArrived);
  const std::int64_t t_end = rig.link.now_ns();
  ASSERT_LT(t_end - t_start, 900'000'000) << "the move must fit in the history";
  std::string why;
  // Along the move, the looked-up x grows with the stamp and stays between start and goal.
  double previous_x = start.translation().x() - 1e-6;
  int between = 0;
  for (std::int64_t t = t_start; t <= t_end; t += (t_end - t_start) / 20) {
    const auto T = rig.link.r1_tcp_at(t, why);
    ASSERT_TRUE(T.has_value()) << why;
    EXPECT_GE(T->translation().x(), previous_x - 1e-5);
    EXPECT_LE(T->translation().x(), goal.translation().x() + 1e-3);
    between += T->translation().x() > start.translation().x() + 0.01 && T->translation().x() < goal.translation().x() - 0.01;
    previous_x = T->translation().x();
  }
  EXPECT_GT(between, 5) << "mid-move stamps give mid-move poses, not the pose now";
  // Half way between two samples, the pose is half way between theirs.
  const auto a = rig.link.r1_tcp_at(t_start + 300'000'000, why), b = rig.link.r1_tcp_at(t_start + 301'000'000, why),
             mid = rig.link.r1_tcp_at(t_start + 300'500'000, why);
  ASSERT_TRUE(a && b && mid);
  EXPECT_NEAR(mid->translation().x(), 0.5 * (a->translation().x() + b->translation().x()), 1e-5);
  // Outside the history: named, not a guess.
  EXPECT_FALSE(rig.link.r1_tcp_at(t_end + 100'000'000, why).has_value());
  EXPECT_NE(why.find("after R1's newest pose"), std::string::npos) << why;
  EXPECT_TRUE(rig.link.r1_tcp_at(t_end + 5'000'000, why).has_value()) << "a frame newer than the last sample holds it";
  rig.link.hold_for(1.5);
  EXPECT_FALSE(rig.link.r1_tcp_at(t_start, why).has_value());
  EXPECT_NE(why.find("older than R1's pose history"), std::string::npos) << why;
  rig.loop.stop();
}

}  // namespace
}  // namespace platehand::fsm::executor
