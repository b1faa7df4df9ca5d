// The RT thread and the executor's link to it: cycles never stop while a job runs.
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "drivers/sim/sim_cell.hpp"
#include "drivers/sim/sim_drivers.hpp"
#include "fsm/controller_cycle.hpp"
#include "fsm/executor/controller_link.hpp"
#include "geometry/se3.hpp"
#include "rt/clock.hpp"

namespace platehand::fsm::executor {
namespace {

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
  drivers::sim::SimGripperDriver gripper;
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
  const int answer = rig.link.run_job(jobs, [] {
    std::this_thread::sleep_for(std::chrono::milliseconds(400));  // a deliberately slow vision job
    return 42;
  }, 0.0);
  const double job_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::uint64_t during = rig.loop.heartbeat() - before;
  EXPECT_EQ(answer, 42);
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
