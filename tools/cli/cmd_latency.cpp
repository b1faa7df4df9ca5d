// platehand latency: the RT loop on the real monotonic clock, with the RT set-up applied,
// running repeated touches in the simulated cell; reports wake-up latency and execution
// time histograms. This is the latency-profiling entry point.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <thread>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "drivers/sim/sim_params.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim/sim_drivers.hpp"
#include "fsm/touch_cycle.hpp"
#include "rt/clock.hpp"
#include "rt/loop.hpp"
#include "rt/rt_log.hpp"
#include "rt/rt_setup.hpp"
#include "tools/app/driver_registry.hpp"
#include "tools/app/sim_touch_session.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/schema_args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand latency [--config FILE] [--seconds S] [--period-us US] [--rt-policy enforce|best_effort|off]\n"
    "                         [--priority P] [--cpu N] [--json]\n"
    "  Runs the fixed-rate loop on CLOCK_MONOTONIC with mlockall + SCHED_FIFO, touching the\n"
    "  first sim box over and over, and reports wake-up latency and cycle execution time\n"
    "  (p50/p99/p99.9/max) and overruns.\n"
    "  Defaults: --seconds 5, --period-us from loop.period_ms (1000; 50..20000), --rt-policy from rt.policy\n"
    "  (best_effort), --priority rt.priority (80; 1..99), --cpu rt.cpu (-1: no pinning).\n";

// Repeats a touch on the top face of box 0 whenever the previous one finished.
class RepeatingTouch final : public rt::CycleParticipant {
 public:
  RepeatingTouch(fsm::TouchCycle& cycle, const fsm::TouchRequest& request) : cycle_(cycle), request_(request) {}
  hal::ReturnType read(const rt::CycleTime& t) noexcept override {
    if (first_ || cycle_.last_outputs().finished) {
      cycle_.request_touch(request_);
      first_ = false;
      ++touches_;
    }
    return cycle_.read(t);
  }
  hal::ReturnType update(const rt::CycleTime& t) noexcept override { return cycle_.update(t); }
  hal::ReturnType write(const rt::CycleTime& t) noexcept override { return cycle_.write(t); }
  std::uint64_t touches() const noexcept { return touches_; }

 private:
  fsm::TouchCycle& cycle_;
  fsm::TouchRequest request_;
  bool first_ = true;
  std::uint64_t touches_ = 0;
};
}  // namespace

int cmd_latency(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--config", "--seconds", "--period-us", "--rt-policy", "--priority", "--cpu"});
  config::RobotConfig cfg =
      app::load_robot_config_checked(args.text("--config", ""));
  const drivers::sim::SimWorldParams sim_world = drivers::sim::parse_sim_params(cfg);
  const double seconds = args.number("--seconds", 5.0, 0.01, 3600.0);
  cfg.loop.period_ns =
      static_cast<std::int64_t>(schema_number(args, "--period-us", cfg.loop.period_ns / 1e3, "robot", "loop.period_ms", 1e3) * 1e3);
  if (args.has("--rt-policy")) {
    try {
      cfg.rt.policy = rt::parse_rt_policy(args.text("--rt-policy", ""));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--rt-policy: ") + e.what());
    }
  }
  cfg.rt.fifo_priority = static_cast<int>(schema_integer(args, "--priority", cfg.rt.fifo_priority, "robot", "rt.priority"));
  cfg.rt.cpu = static_cast<int>(schema_integer(args, "--cpu", cfg.rt.cpu, "robot", "rt.cpu"));
  if (const long cpus = sysconf(_SC_NPROCESSORS_ONLN); cfg.rt.cpu >= cpus)
    throw UsageError("--cpu " + std::to_string(cfg.rt.cpu) + ": this machine has CPUs 0.." + std::to_string(cpus - 1));
  if (sim_world.cell.boxes.empty()) throw config::ConfigError(cfg.source, "sim.boxes", "latency needs at least one box");

  rt::MonotonicClock clock;
  drivers::sim::SimCell cell(sim_world.cell);
  drivers::sim::SimArmDriver arm(cell, drivers::sim::ArmId::kR1, clock);
  if (arm.configure() != hal::CallbackReturn::kSuccess || arm.activate() != hal::CallbackReturn::kSuccess)
    throw std::runtime_error("the simulated arm R1 did not activate");
  // The configured wrist sensor: a bus driver's frames then cross the real transport per cycle.
  const std::unique_ptr<hal::ForceTorqueInterface> ft = app::make_r1_force_torque(cfg, cell, clock);
  fsm::TouchCycle touch(arm, *ft, cfg.touch.params, cfg.loop.stale_after_ns, app::force_torque_stale_after_ns(cfg));
  const auto& box = cell.box(0);
  const Eigen::Isometry3d T_base_world = cell.arm_params(drivers::sim::ArmId::kR1).T_world_base.inverse();
  fsm::TouchRequest request;
  request.T_base_standoff.linear() = T_base_world.linear() * app::SimTouchSession::probe_orientation_world();
  request.T_base_standoff.translation() =
      T_base_world * (box.T_world_box * Eigen::Vector3d(0, 0, box.half_extents_m.z() + 0.005 + cfg.touch.standoff_m));
  request.approach_direction_base = T_base_world.linear() * (box.T_world_box.linear() * -Eigen::Vector3d::UnitZ());
  request.approach_speed_mps = cfg.touch.approach_speed_mps;
  request.max_travel_m = cfg.touch.max_travel_m;
  request.retract_distance_m = cfg.touch.retract_m;
  cell.set_arm_pose(drivers::sim::ArmId::kR1, request.T_base_standoff, clock.now_ns());
  RepeatingTouch participant(touch, request);

  rt::RtSetupReport setup;
  std::string setup_error;
  rt::FixedRateLoop loop(clock, cfg.loop.period_ns);
  const auto cycles = static_cast<std::uint64_t>(seconds * 1e9 / static_cast<double>(cfg.loop.period_ns));
  std::thread rt_thread([&] {
    try {
      setup = rt::configure_realtime_thread(cfg.rt);
    } catch (const std::exception& e) {
      setup_error = e.what();
      return;
    }
    loop.run(participant, cycles);
  });
  rt_thread.join();
  if (!setup_error.empty()) throw std::runtime_error(setup_error);
  if (!setup.failures.empty())
    std::fprintf(stderr, "platehand latency: warning: real-time set-up incomplete (rt.policy best_effort): %s\n",
                 setup.failures.c_str());

  const rt::CycleStatsSummary s = loop.stats().summary();
  nlohmann::json report = {
      {"period_us", cfg.loop.period_ns / 1e3},
      {"cycles", s.cycles},
      {"overruns", s.overruns},
      {"missed_cycles", s.missed_cycles},
      {"touches", participant.touches()},
      {"rt", {{"policy", rt::to_string(cfg.rt.policy)}, {"memory_locked", setup.memory_locked},
              {"sched_fifo", setup.fifo_set}, {"priority", setup.fifo_priority}, {"affinity_set", setup.affinity_set},
              {"failures", setup.failures}}},
      {"wakeup_latency_us", {{"p50", s.wakeup_p50_us}, {"p99", s.wakeup_p99_us}, {"p999", s.wakeup_p999_us},
                             {"max", s.wakeup_max_us}}},
      {"execution_us", {{"p50", s.exec_p50_us}, {"p99", s.exec_p99_us}, {"p999", s.exec_p999_us},
                        {"max", s.exec_max_us}}},
  };
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("latency: %llu cycles at %.0f us, %llu overruns (%llu missed cycles), %llu touches\n",
                static_cast<unsigned long long>(s.cycles), cfg.loop.period_ns / 1e3,
                static_cast<unsigned long long>(s.overruns), static_cast<unsigned long long>(s.missed_cycles),
                static_cast<unsigned long long>(participant.touches()));
    std::printf("  rt: mlockall %s, SCHED_FIFO %s (prio %d)\n", setup.memory_locked ? "yes" : "no",
                setup.fifo_set ? "yes" : "no", setup.fifo_priority);
    std::printf("  wake-up latency  p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f us\n", s.wakeup_p50_us, s.wakeup_p99_us,
                s.wakeup_p999_us, s.wakeup_max_us);
    std::printf("  execution        p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f us\n", s.exec_p50_us, s.exec_p99_us,
                s.exec_p999_us, s.exec_max_us);
  }
  return kExitOk;
}

}  // namespace platehand::tools
