// platehand probe: N touch trials against the simulated instrument's faces.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>

#include <nlohmann/json.hpp>

#include "drivers/sim/world/sim_params.hpp"
#include "config/robot_config.hpp"
#include "tools/session/sim_touch_session.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/profile_option.hpp"
#include "tools/cli/schema_args.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/stats.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand probe [--config FILE] [--trials N] [--seed S] [--speed MM_S] [--profile ideal|study] [--json]\n"
    "  Touches random points on the top and side faces of the configured sim boxes with the\n"
    "  real touch routine and reports contact error (along the face normal, probe radius\n"
    "  removed), detection delay after first true contact, misses and peak contact force.\n"
    "  Defaults: --trials 200, --seed sim.seed (1), --speed touch.approach_speed_mm_s (10; > 0 and <= 100).\n";

struct Face {
  Eigen::Vector3d normal_box;   // outward, box frame
  int u_axis, v_axis, n_axis;
};
const Face kFaces[] = {
    {Eigen::Vector3d::UnitZ(), 0, 1, 2},  {Eigen::Vector3d::UnitX(), 1, 2, 0},  {-Eigen::Vector3d::UnitX(), 1, 2, 0},
    {Eigen::Vector3d::UnitY(), 0, 2, 1},  {-Eigen::Vector3d::UnitY(), 0, 2, 1},
};
}  // namespace

int cmd_probe(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--config", "--trials", "--seed", "--speed", "--profile"});
  config::RobotConfig cfg = bringup::load_robot_config_checked(args.text("--config", ""));
  const std::string profile = apply_profile_option(args, cfg);
  const drivers::sim::SimWorldParams sim_world = drivers::sim::parse_sim_params(cfg);
  const long trials = args.integer("--trials", 200, 1, 1'000'000);
  const std::uint64_t seed = args.seed("--seed", sim_world.cell.seed);
  const double speed_mps =
      schema_number(args, "--speed", cfg.touch.approach_speed_mps * 1e3, "robot", "touch.approach_speed_mm_s") * 1e-3;
  const bool json = args.flag("--json");
  if (sim_world.cell.boxes.empty()) throw config::ConfigError(cfg.source, "sim.boxes", "probe needs at least one box");

  const auto wall_start = std::chrono::steady_clock::now();
  app::SimTouchSession session(cfg, seed);
  std::mt19937_64 rng(seed ^ 0x5eed5eedULL);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> standoff_jitter(0.0, 0.003);

  std::vector<double> errors_mm, abs_errors_mm, delays_ms;
  double peak_force_max = 0.0;
  long misses = 0;
  nlohmann::json failures = nlohmann::json::object();
  const double radius = session.probe_radius_m();
  for (long t = 0; t < trials; ++t) {
    const std::size_t box_index = static_cast<std::size_t>(t) % session.box_count();
    const drivers::sim::OrientedBox& box = session.box(box_index);
    const Face& face = kFaces[static_cast<std::size_t>(t / static_cast<long>(session.box_count())) % 5];
    // Random point on the face, 8 mm clear of its edges, side faces in their upper part.
    Eigen::Vector3d p_box = Eigen::Vector3d::Zero();
    p_box[face.n_axis] = box.half_extents_m[face.n_axis] * face.normal_box[face.n_axis];
    const double margin = 0.008;
    p_box[face.u_axis] = unit(rng) * std::max(0.0, box.half_extents_m[face.u_axis] - margin);
    p_box[face.v_axis] = unit(rng) * std::max(0.0, box.half_extents_m[face.v_axis] - margin);
    const Eigen::Vector3d point_world = box.T_world_box * p_box;
    const Eigen::Vector3d normal_world = box.T_world_box.linear() * face.normal_box;
    const app::SimTouchOutcome o =
        session.touch(point_world, normal_world, cfg.touch.standoff_m + standoff_jitter(rng), speed_mps);
    peak_force_max = std::max(peak_force_max, o.true_peak_force_n);
    if (o.result.failure != fsm::TouchFailure::kNone || !o.result.has_contact) {
      ++misses;
      failures[fsm::to_string(o.result.failure)] = failures.value(fsm::to_string(o.result.failure), 0) + 1;
      continue;
    }
    const double error_m = normal_world.dot(o.contact_centre_world - point_world) - radius;
    errors_mm.push_back(error_m * 1e3);
    abs_errors_mm.push_back(std::abs(error_m) * 1e3);
    if (o.first_true_contact_ns >= 0)
      delays_ms.push_back(static_cast<double>(o.result.detected_ns - o.first_true_contact_ns) * 1e-6);
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();

  nlohmann::json report = {
      {"trials", trials},
      {"misses", misses},
      {"failures", failures},
      {"seed", seed},
      {"profile", profile},
      {"speed_mm_s", speed_mps * 1e3},
      {"contact_error_mm",
       {{"mean", mean_of(errors_mm)}, {"std", std_of(errors_mm)}, {"p95", percentile_of(abs_errors_mm, 95)},
        {"max", max_of(abs_errors_mm)}}},
      {"detection_delay_ms", {{"median", percentile_of(delays_ms, 50)}, {"max", max_of(delays_ms)}}},
      {"peak_force_n_max", peak_force_max},
      {"sim_time_s", session.sim_time_s()},
      {"wall_time_s", wall_s},
  };
  if (json) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("probe: %ld trials at %.1f mm/s (seed %llu), %ld misses\n", trials, speed_mps * 1e3,
                static_cast<unsigned long long>(seed), misses);
    std::printf("  contact error  mean %+.4f mm  std %.4f mm  p95 |e| %.4f mm  max |e| %.4f mm\n", mean_of(errors_mm),
                std_of(errors_mm), percentile_of(abs_errors_mm, 95), max_of(abs_errors_mm));
    std::printf("  detection delay  median %.2f ms  max %.2f ms\n", percentile_of(delays_ms, 50), max_of(delays_ms));
    std::printf("  peak contact force  %.2f N\n", peak_force_max);
    std::printf("  %.1f s simulated in %.2f s wall (%.0fx real time)\n", session.sim_time_s(), wall_s,
                session.sim_time_s() / std::max(wall_s, 1e-9));
  }
  return misses == 0 ? kExitOk : kExitFailure;
}

}  // namespace platehand::tools
