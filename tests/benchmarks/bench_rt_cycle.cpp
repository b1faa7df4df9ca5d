// One RT cycle with the sim drivers: read -> touch routine/detector -> write, with the
// probe pressed on a face (the contact phase, libccd running every substep) and in free
// space (approach). Run: build/bin/bench_rt_cycle
#include <benchmark/benchmark.h>

#include "drivers/sim/world/sim_params.hpp"
#include "config/robot_config.hpp"
#include "tools/session/sim_touch_session.hpp"

namespace platehand {
namespace {

void run_cycles(benchmark::State& state, bool in_contact) {
  const config::RobotConfig cfg = config::default_robot_config();
  const drivers::sim::SimWorldParams sim_world = drivers::sim::parse_sim_params(cfg);
  rt::VirtualClock clock(0);
  app::TouchRig rig(cfg, 1, clock);  // this thread steps the loop: one cycle per iteration
  const auto& box = rig.cell->box(0);
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d p = box.T_world_box * Eigen::Vector3d(0, 0, box.half_extents_m.z());
  fsm::TouchRequest request;
  const Eigen::Isometry3d T_base_world = sim_world.cell.r1.T_world_base.inverse();
  request.T_base_standoff.linear() = T_base_world.linear() * app::SimTouchSession::probe_orientation_world();
  // In contact: a "touch" whose standoff sits 1 mm inside the face keeps the probe pressed.
  request.T_base_standoff.translation() = T_base_world * (p + n * (in_contact ? 0.004 : 0.5));
  request.approach_direction_base = T_base_world.linear() * -n;
  request.max_travel_m = 1e6;  // never a miss
  rig.cell->set_arm_pose(drivers::sim::ArmId::kR1, request.T_base_standoff, 0);
  auto& cycle = *rig.touch_cycle;
  cycle.request_touch(request);
  for (auto _ : state) {
    benchmark::DoNotOptimize(rig.loop->run_one_cycle(cycle));
    if (cycle.last_outputs().finished) cycle.request_touch(request);
  }
  state.counters["in_contact"] = rig.cell->arm_truth(drivers::sim::ArmId::kR1).in_contact;
}

void BM_RtCycleFreeSpace(benchmark::State& state) { run_cycles(state, false); }
void BM_RtCycleInContact(benchmark::State& state) { run_cycles(state, true); }
BENCHMARK(BM_RtCycleFreeSpace);
BENCHMARK(BM_RtCycleInContact);

}  // namespace
}  // namespace platehand
