// Proves that a steady-state RT cycle (sim arm read/write, stream monitor, touch routine,
// contact detector, trajectories, libccd contact) makes zero heap allocations, and so does
// a cycle of each CAN driver with its device side: bus send/receive, frame encode/decode,
// RFT reply assembly, CANopen PDO/heartbeat handling and the set-point handshake.
#include <atomic>
#include <chrono>
#include <thread>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "drivers/sim/world/sim_params.hpp"
#include "config/robot_config.hpp"
#include "drivers/abb_egm/egm_driver.hpp"
#include "drivers/can/candump_log.hpp"
#include "drivers/can/udp_multicast_protocol.hpp"
#include "drivers/canopen_gripper/gripper_driver.hpp"
#include "drivers/sim/device_ends/cia402_drive.hpp"
#include "drivers/sim/world/device_thread.hpp"
#include "drivers/sim/device_ends/egm_robot.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "fsm/controller_cycle.hpp"
#include "geometry/se3.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/session/sim_touch_session.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::size_t> g_allocations{0};
// Counts on this thread only: for drivers whose own non-RT I/O thread allocates freely.
thread_local bool t_counting_this_thread = false;
bool counting() noexcept { return t_counting_this_thread || g_counting.load(std::memory_order_relaxed); }
}  // namespace

// These replacements pair malloc with free by design; GCC cannot see that through them.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (counting()) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (counting()) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace platehand {
namespace {

TEST(Allocation, CounterSeesAllocations) {
  g_allocations = 0;
  g_counting = true;
  auto* p = new int(3);
  g_counting = false;
  delete p;
  EXPECT_EQ(g_allocations.load(), 1u);
}

void touch_cycles_allocate_nothing(const config::RobotConfig& cfg) {
  // The synchronous rig: this thread is the RT thread, so only the cycles are counted.
  rt::VirtualClock clock(0);
  app::TouchRig rig(cfg, 5, clock);
  const drivers::sim::SimWorldParams sim_world = drivers::sim::parse_sim_params(cfg);
  const auto box = rig.cell->box(0);
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d p = box.T_world_box * Eigen::Vector3d(0, 0, box.half_extents_m.z());
  fsm::TouchRequest request;
  const Eigen::Isometry3d T_base_world = sim_world.cell.r1.T_world_base.inverse();
  request.T_base_standoff.linear() = T_base_world.linear() * app::SimTouchSession::probe_orientation_world();
  request.T_base_standoff.translation() = T_base_world * (p + n * 0.013);
  request.approach_direction_base = T_base_world.linear() * -n;
  auto touch_once = [&] {
    rig.touch_cycle->request_touch(request);
    for (int i = 0; i < 20000; ++i) {
      (void)rig.loop->run_one_cycle(*rig.touch_cycle);
      if (rig.touch_cycle->last_outputs().finished) break;
    }
  };
  touch_once();  // warm-up: everything sized and touched once
  // Second touch, cycle by cycle, counting only inside the cycles.
  rig.touch_cycle->request_touch(request);
  std::size_t cycles = 0;
  bool contact_phase_seen = false;
  g_allocations = 0;
  for (; cycles < 20000; ++cycles) {
    g_counting = true;
    const hal::ReturnType r = rig.loop->run_one_cycle(*rig.touch_cycle);
    g_counting = false;
    ASSERT_EQ(r, hal::ReturnType::kOk);
    contact_phase_seen |= rig.cell->arm_truth(drivers::sim::ArmId::kR1).in_contact;
    if (rig.touch_cycle->last_outputs().finished) break;
  }
  EXPECT_TRUE(contact_phase_seen);
  EXPECT_EQ(rig.touch_cycle->routine().result().failure, fsm::TouchFailure::kNone);
  EXPECT_GT(cycles, 100u);
  EXPECT_EQ(g_allocations.load(), 0u) << "over " << cycles << " cycles";
}

TEST(Allocation, RtCycleAllocatesNothingInSteadyState) { touch_cycles_allocate_nothing(config::default_robot_config()); }

TEST(Allocation, TouchOverTheRftCanDriverAllocatesNothing) {
  const config::RobotConfig cfg = config::load_robot_config_text(
      "drivers: {r1_ft: {type: robotous_rft, params: {bus: 'mem:alloc-rft'}}}", "alloc.yaml");
  touch_cycles_allocate_nothing(cfg);
}

TEST(Allocation, ThePoseHistoryAllocatesNothingWhenPushedOrRead) {
  static fsm::R1PoseHistory history;  // 128 KB: not on the stack
  rt::StampedSample<fsm::ToolPoseWords> before, after;
  g_allocations = 0;
  g_counting = true;
  for (std::int64_t i = 1; i <= 3000; ++i) history.push_from_rt(i * 1'000'000, fsm::ToolPoseWords{{0.1, 0.2, 0.3}, {1, 0, 0, 0}});
  const auto found = history.find_from_non_rt(2'500'500'000, before, after);
  g_counting = false;
  EXPECT_EQ(found, fsm::R1PoseHistory::Lookup::kFound);
  EXPECT_EQ(g_allocations.load(), 0u);
}

TEST(Allocation, WireCodecsAllocateNothing) {
  namespace can = drivers::can;
  can::udp_wire::Decoder decoder;  // reserves its parse stack here
  const can::CanFrame frame = can::make_frame(0x181, {1, 2, 3, 4, 5, 6});
  char datagram[can::udp_wire::kMaxDatagramBytes];
  char line[can::candump::kMaxLineBytes];
  g_allocations = 0;
  g_counting = true;
  for (int i = 0; i < 100; ++i) {
    const std::size_t n = can::udp_wire::encode(frame, 1.0 * i, datagram);
    can::CanFrame out;
    double t = 0;
    (void)decoder.decode(std::span<const char>(datagram, n), out, t);
    const std::size_t m = can::candump::format_line(out, "vcan0", i, line);
    can::candump::LogLine parsed;
    (void)can::candump::parse_line(std::string_view(line, m), parsed);
  }
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0u);
}

TEST(Allocation, CanopenGripperCycleAllocatesNothing) {
  rt::VirtualClock clock;
  drivers::sim::SimCell cell(drivers::sim::default_cell_params());
  drivers::canopen::GripperParams p = drivers::canopen::default_gripper_params();
  p.bus = "mem:alloc-grip";
  drivers::sim::SimCia402Drive drive(cell, drivers::can::open_can_bus(p.bus), drivers::sim::SimCia402Params{});
  drivers::canopen::GripperDriver driver(p, clock);
  driver.set_bring_up_pump([&] { drive.poll(clock.now_ns()); });
  ASSERT_EQ(driver.configure(), hal::CallbackReturn::kSuccess) << driver.last_error();
  ASSERT_EQ(driver.activate(), hal::CallbackReturn::kSuccess) << driver.last_error();
  cell.set_object_between_fingers(0.08548);
  hal::GripperCommand command;
  hal::GripperState state;
  auto cycle = [&] {
    clock.advance(1'000'000);
    drive.poll(clock.now_ns());
    (void)driver.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, state);
    (void)driver.write(hal::CycleInfo{clock.now_ns(), 1'000'000}, command);
  };
  command.width_m = 0.105;
  for (int i = 0; i < 300; ++i) cycle();  // warm-up
  g_allocations = 0;
  command.width_m = 0.075;
  command.force_n = 20;
  for (int i = 0; i < 1000; ++i) {
    g_counting = true;
    cycle();
    g_counting = false;
  }
  EXPECT_TRUE(state.grip_detected);
  EXPECT_EQ(g_allocations.load(), 0u);
}

}  // namespace
}  // namespace platehand

namespace platehand {
namespace {

// The controller's whole cycle (both arms, R1's touch routine, R2's gripper, the command
// and status hand-offs) and the cell's edit/event rings: a grasp, a release and a scene
// change all happen inside the counted window.
TEST(Allocation, ControllerCycleWithSceneEditsAllocatesNothing) {
  rt::VirtualClock clock;
  drivers::sim::SimCellParams params = drivers::sim::default_cell_params();
  drivers::sim::SimCell cell(params);
  drivers::sim::SimArmDriver r1(cell, drivers::sim::ArmId::kR1, clock), r2(cell, drivers::sim::ArmId::kR2, clock);
  drivers::sim::SimForceTorqueDriver ft(cell, drivers::sim::ArmId::kR1);
  drivers::sim::SimGripperDriver gripper(cell);
  drivers::sim::SimToolGripperDriver tool(cell);
  for (hal::LifecycleComponent* c : std::initializer_list<hal::LifecycleComponent*>{&r1, &r2, &ft, &gripper, &tool}) {
    ASSERT_EQ(c->configure(), hal::CallbackReturn::kSuccess);
    ASSERT_EQ(c->activate(), hal::CallbackReturn::kSuccess);
  }
  const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Isometry3d home = geometry::make_pose(down, Eigen::Vector3d(0.3, 0, 0.45));
  cell.set_arm_pose(drivers::sim::ArmId::kR1, home, 0);
  cell.set_arm_pose(drivers::sim::ArmId::kR2, home, 0);
  fsm::ControllerCycle cycle(r1, ft, tool, r2, gripper, fsm::TouchParams{}, geometry::MotionLimits{0.15, 0.6, 6.0, 1.0, 4.0},
                             geometry::MotionLimits{0.10, 0.6, 6.0, 1.0, 4.0}, 3'000'000, 5'000'000);
  rt::FixedRateLoop loop(clock, 1'000'000);
  fsm::ControllerCommand command;
  hal::GripperCommand open;
  open.width_m = 0.105;
  command.gripper = open;
  cycle.commands().write_from_non_rt(command);
  // The plate square under R2's TCP (R2 in the world at params.r2.T_world_base).
  drivers::sim::SceneEdit plate;
  plate.kind = drivers::sim::SceneEdit::Kind::kPlateAt;
  plate.T_world_plate = params.r2.T_world_base * home * Eigen::Isometry3d(down.transpose());
  drivers::sim::SceneEdit boxes;
  boxes.kind = drivers::sim::SceneEdit::Kind::kBoxes;
  boxes.box_count = 2;
  auto run = [&](int n) {
    for (int i = 0; i < n; ++i) (void)loop.run_one_cycle(cycle);
  };
  run(50);  // warm-up
  ASSERT_TRUE(cell.edits().push_from_non_rt(plate));
  g_allocations = 0;
  g_counting = true;
  command.r1_sequence = 1;
  command.r1_goal = geometry::make_pose(down, Eigen::Vector3d(0.35, 0.05, 0.40));
  command.gripper_sequence = 2;
  command.gripper.width_m = 0.075;
  command.gripper.force_n = 20;
  cycle.commands().write_from_non_rt(command);
  run(1500);  // R1 moves, the fingers close on the plate
  const bool captured = cell.plate_state() == drivers::sim::SimCell::PlateState::kGripped;
  command.r2_sequence = 3;
  command.r2_goal = geometry::make_pose(down, Eigen::Vector3d(0.32, 0.0, 0.40));
  command.gripper_sequence = 4;
  command.gripper = open;
  cycle.commands().write_from_non_rt(command);
  (void)cell.edits().push_from_non_rt(boxes);
  run(1500);  // R2 moves, the fingers open: a release event
  g_counting = false;
  EXPECT_TRUE(captured);
  drivers::sim::CellEvent ev;
  int releases = 0;
  while (cell.events().pop_from_non_rt(ev))
    if (ev.kind == drivers::sim::CellEvent::Kind::kPlateReleased) ++releases;
  EXPECT_EQ(releases, 1);
  EXPECT_EQ(cell.box_count(), 2u);
  EXPECT_EQ(g_allocations.load(), 0u) << "over 3000 controller cycles";
}

TEST(Allocation, EgmArmReadAndWriteAllocateNothing) {
  // The RT side of the EGM driver (mailboxes, command check, admittance) against the
  // simulated controller over loopback; the I/O thread's protobuf work is not counted.
  rt::MonotonicClock clock;
  drivers::sim::SimCell cell(drivers::sim::default_cell_params());
  drivers::abb_egm::EgmParams p;
  p.listen_address = "127.0.0.1";
  p.port = 0;
  p.io_priority = 0;
  drivers::abb_egm::EgmArmDriver driver(p, clock);
  ASSERT_EQ(driver.configure(), hal::CallbackReturn::kSuccess) << driver.last_error();
  drivers::sim::SimEgmRobotParams rp;
  rp.sensor_port = driver.bound_port();
  drivers::sim::SimEgmRobot robot(cell, drivers::sim::ArmId::kR1, rp);
  driver.set_bring_up_pump([&] {
    cell.advance_arm(drivers::sim::ArmId::kR1, clock.now_ns());
    robot.poll(clock.now_ns());
  });
  ASSERT_EQ(driver.activate(), hal::CallbackReturn::kSuccess) << driver.last_error();
  hal::ArmState state;
  hal::ArmCommand command;
  command.mode = hal::ArmMode::kImpedance;
  command.impedance.stiffness.setConstant(800);
  command.impedance.damping.setConstant(40);
  std::uint64_t fresh = 0, last = 0;
  for (int i = 0; i < 600; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const std::int64_t now = clock.now_ns();
    cell.advance_arm(drivers::sim::ArmId::kR1, now);
    robot.poll(now);
    t_counting_this_thread = i >= 100;  // after a warm-up
    (void)driver.read(hal::CycleInfo{now, 1'000'000}, state);
    if (i == 0) command.impedance.T_base_tcp = state.T_base_tcp;
    (void)driver.write(hal::CycleInfo{now, 1'000'000}, command);
    t_counting_this_thread = false;
    if (state.header.sequence != last) ++fresh;
    last = state.header.sequence;
  }
  EXPECT_GT(fresh, 50u) << "the stream ran";
  EXPECT_EQ(g_allocations.load(), 0u);
}


// With a simulated peer on the real clock the world's work (the cell, the simulated EGM
// controller's protobuf and sockets) runs on the world's thread: the RT thread's read()
// and write() are what they are with a real robot, and allocate nothing. (When the peer
// was polled inside read(), its protobuf allocated on the RT thread.)
TEST(Allocation, ASimulatedPeerOnTheRealClockRunsOnTheWorldsThreadNotInRead) {
  config::RobotConfig c = config::default_robot_config();
  c.loop.clock = config::ClockKind::kReal;
  c.drivers.r1.type = "abb_egm";
  c.drivers.r1.peer = config::PeerKind::kSim;
  ASSERT_TRUE(bringup::needs_world_thread(c));
  rt::MonotonicClock clock;
  drivers::sim::SimCell cell(drivers::sim::default_cell_params());
  drivers::sim::SimDeviceThread world(clock, 1'000'000);
  drivers::sim::InProcessWorld in_process(cell, nullptr, &world);
  const bringup::BringUpContext ctx{c, nullptr, clock, nullptr, &in_process, &in_process, 1};
  const auto r1 = bringup::make_arm(config::DriverDevice::kR1, ctx);
  const auto r2 = bringup::make_arm(config::DriverDevice::kR2, ctx);
  hal::ArmState s1, s2;
  hal::ArmCommand hold1, hold2;
  std::uint64_t fresh1 = 0, fresh2 = 0, last1 = 0, last2 = 0;
  const std::uint64_t ticks_before = world.ticks();
  for (int i = 0; i < 600; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const hal::CycleInfo cycle{clock.now_ns(), 1'000'000};
    t_counting_this_thread = i >= 100;  // after a warm-up
    const hal::ReturnType a = r1->read(cycle, s1);
    const hal::ReturnType b = r2->read(cycle, s2);
    if (i == 0) {
      hold1.mode = hold2.mode = hal::ArmMode::kPosition;
      hold1.position.T_base_tcp = s1.T_base_tcp;
      hold2.position.T_base_tcp = s2.T_base_tcp;
    }
    (void)r1->write(cycle, hold1);
    (void)r2->write(cycle, hold2);
    t_counting_this_thread = false;
    if (a == hal::ReturnType::kOk && s1.header.sequence != last1) ++fresh1;
    if (b == hal::ReturnType::kOk && s2.header.sequence != last2) ++fresh2;
    last1 = s1.header.sequence;
    last2 = s2.header.sequence;
  }
  EXPECT_GT(fresh1, 50u) << "R1's EGM stream ran";
  EXPECT_GT(fresh2, 300u) << "R2's in-process samples came from the world's thread";
  EXPECT_GT(world.ticks() - ticks_before, 300u);
  EXPECT_EQ(g_allocations.load(), 0u);
  world.stop();  // before the drivers whose device sides it steps
}

}  // namespace
}  // namespace platehand
