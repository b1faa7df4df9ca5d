// Proves that a steady-state RT cycle (sim arm read/write, stream monitor, touch routine,
// contact detector, trajectories, libccd contact) makes zero heap allocations.
#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "config/robot_config.hpp"
#include "tools/app/sim_touch_session.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::size_t> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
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

TEST(Allocation, RtCycleAllocatesNothingInSteadyState) {
  const config::RobotConfig cfg = config::default_robot_config();
  app::SimTouchSession session(cfg, 5);
  const auto& box = session.cell().box(0);
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d p = box.T_world_box * Eigen::Vector3d(0, 0, box.half_extents_m.z());
  session.touch(p, n, 0.008, 0.010);  // warm-up: everything sized and touched once

  // Second touch, cycle by cycle, counting only inside the cycles.
  fsm::TouchRequest request;
  const Eigen::Isometry3d T_base_world = cfg.sim.r1.T_world_base.inverse();
  request.T_base_standoff.linear() = T_base_world.linear() * app::SimTouchSession::probe_orientation_world();
  request.T_base_standoff.translation() = T_base_world * (p + n * 0.013);
  request.approach_direction_base = T_base_world.linear() * -n;
  session.touch_cycle().request_touch(request);
  std::size_t cycles = 0;
  bool contact_phase_seen = false;
  g_allocations = 0;
  for (; cycles < 20000; ++cycles) {
    g_counting = true;
    session.loop().run_one_cycle(session.touch_cycle());
    g_counting = false;
    contact_phase_seen |= session.cell().arm_truth(drivers::sim::ArmId::kR1).in_contact;
    if (session.touch_cycle().last_outputs().finished) break;
  }
  EXPECT_TRUE(contact_phase_seen);
  EXPECT_EQ(session.touch_cycle().routine().result().failure, fsm::TouchFailure::kNone);
  EXPECT_GT(cycles, 100u);
  EXPECT_EQ(g_allocations.load(), 0u) << "over " << cycles << " cycles";
}

}  // namespace
}  // namespace platehand
