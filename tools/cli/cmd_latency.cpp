// platehand latency: the RT loop on the real monotonic clock, with the RT set-up applied,
// running repeated touches in the simulated cell; reports wake-up latency and execution
// time histograms. This is the latency-profiling entry point.
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>
#include <cstdio>
#include <iostream>
#include <thread>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "drivers/sim/world/sim_params.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "fsm/touch_cycle.hpp"
#include "rt/clock.hpp"
#include "rt/loop.hpp"
#include "rt/rt_log.hpp"
#include "rt/rt_setup.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/session/sim_touch_session.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/helper_scripts.hpp"
#include "tools/cli/schema_args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand latency [--config FILE] [--seconds S] [--period-us US] [--rt-policy enforce|best_effort|off]\n"
    "                         [--priority P] [--cpu N] [--vs-cyclictest [--png FILE]] [--json]\n"
    "  Runs the fixed-rate loop on CLOCK_MONOTONIC with mlockall + SCHED_FIFO, touching the\n"
    "  first sim box over and over, and reports wake-up latency and cycle execution time\n"
    "  (p50/p99/p99.9/max) and overruns.\n"
    "  Defaults: --seconds 5, --period-us from loop.period_ms (1000; 50..20000), --rt-policy from rt.policy\n"
    "  (best_effort), --priority rt.priority (80; 1..99), --cpu rt.cpu (-1: no pinning).\n"
    "  --vs-cyclictest: then runs cyclictest (Debian's rt-tests) with the same period, priority, CPU and\n"
    "  duration, reports both wake-up distributions and the ratios of p99 and max (ours / cyclictest),\n"
    "  and draws both as step CCDFs with p50/p99/max and the host, kernel, CPU, policy and load to --png\n"
    "  (default latency_vs_cyclictest.png).\n";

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
// Quantile of a histogram given as (us, count) bins.
double quantile_us(const std::vector<std::pair<double, std::uint64_t>>& bins, double q) {
  std::uint64_t total = 0;
  for (const auto& b : bins) total += b.second;
  if (total == 0) return 0.0;
  const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(total)));
  std::uint64_t seen = 0;
  for (const auto& b : bins) {
    seen += b.second;
    if (seen >= std::max<std::uint64_t>(rank, 1)) return b.first;
  }
  return bins.back().first;
}

// cyclictest (rt-tests) with the same period, priority, CPU and duration, one thread,
// mlockall, a 1 us histogram; its report parsed and set beside ours.
nlohmann::json compare_with_cyclictest(const Args& args, const config::RobotConfig& cfg, double seconds,
                                       const rt::LatencyHistogram& ours, const rt::CycleStatsSummary& s) {
  const std::string cyclictest = "/usr/bin/cyclictest";
  if (!std::filesystem::exists(cyclictest)) throw InputError("--vs-cyclictest: /usr/bin/cyclictest is missing (apt install rt-tests)");
  const long hist_max_us = 20000;
  std::vector<std::string> cmd = {cyclictest, "-q", "-m", "-t1", "-p", std::to_string(cfg.rt.fifo_priority),
                                  "-i", std::to_string(cfg.loop.period_ns / 1000),
                                  "-D", std::to_string(std::max(1L, static_cast<long>(std::lround(seconds)))),
                                  "-h", std::to_string(hist_max_us)};
  if (cfg.rt.cpu >= 0) {
    cmd.push_back("-a");
    cmd.push_back(std::to_string(cfg.rt.cpu));
  }
  const std::filesystem::path out = std::filesystem::temp_directory_path() / ("platehand-cyclictest-" + std::to_string(getpid()));
  if (run_program(cmd, out) != 0) throw std::runtime_error("--vs-cyclictest: cyclictest failed (does it have the rights for SCHED_FIFO?)");
  std::ifstream in(out);
  std::vector<std::pair<double, std::uint64_t>> theirs;
  double their_max = 0;
  std::uint64_t overflows = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# Max Latencies:", 0) == 0) their_max = std::stod(line.substr(16));
    else if (line.rfind("# Histogram Overflows:", 0) == 0) overflows = std::stoull(line.substr(22));
    else if (!line.empty() && std::isdigit(static_cast<unsigned char>(line[0]))) {
      std::istringstream fields(line);
      long us = 0;
      unsigned long long n = 0;
      if (fields >> us >> n) theirs.emplace_back(static_cast<double>(us), n);
    }
  }
  std::error_code ec;
  std::filesystem::remove(out, ec);
  if (theirs.empty()) throw std::runtime_error("--vs-cyclictest: no histogram in cyclictest's output");
  if (overflows > 0) theirs.emplace_back(their_max, overflows);  // beyond the histogram: counted at the max
  std::uint64_t their_cycles = 0;
  for (const auto& b : theirs) their_cycles += b.second;
  // Ours in the same 1 us bins (exact up to 2 ms, then 100 us bins).
  nlohmann::json our_bins = nlohmann::json::array(), their_bins = nlohmann::json::array();
  for (int b = 0; b < rt::LatencyHistogram::kBins; ++b)
    if (ours.bin_count(b) > 0) our_bins.push_back({static_cast<double>(rt::LatencyHistogram::bin_upper_edge_ns(b)) / 1000.0, ours.bin_count(b)});
  for (const auto& b : theirs) their_bins.push_back({b.first, b.second});
  const double their_p99 = quantile_us(theirs, 0.99);
  nlohmann::json versus = {
      {"period_us", cfg.loop.period_ns / 1000},
      {"priority", cfg.rt.fifo_priority},
      {"cpu", cfg.rt.cpu},
      {"seconds", seconds},
      {"platehand", {{"p50_us", s.wakeup_p50_us}, {"p99_us", s.wakeup_p99_us}, {"p999_us", s.wakeup_p999_us},
                     {"max_us", s.wakeup_max_us}, {"cycles", s.cycles}, {"histogram", our_bins}}},
      {"cyclictest", {{"p50_us", quantile_us(theirs, 0.5)}, {"p99_us", their_p99}, {"p999_us", quantile_us(theirs, 0.999)},
                      {"max_us", their_max}, {"cycles", their_cycles}, {"histogram", their_bins}}},
      {"ratio_p99", their_p99 > 0 ? s.wakeup_p99_us / their_p99 : 0.0},
      {"ratio_max", their_max > 0 ? s.wakeup_max_us / their_max : 0.0},
  };
  const std::string png = args.text("--png", "latency_vs_cyclictest.png");
  const std::filesystem::path data = std::filesystem::temp_directory_path() / ("platehand-latency-" + std::to_string(getpid()) + ".json");
  std::ofstream(data) << versus.dump();
  const std::filesystem::path log = std::filesystem::temp_directory_path() / ("platehand-latency-plot-" + std::to_string(getpid()));
  const int rc = run_program({"/usr/bin/python3", helper_script("latency_plot.py"), data.string(), png}, log);
  std::filesystem::remove(data, ec);
  std::filesystem::remove(log, ec);
  if (rc != 0) throw std::runtime_error("--vs-cyclictest: the plot script failed (python3-matplotlib for /usr/bin/python3?)");
  for (auto* side : {&versus["platehand"], &versus["cyclictest"]}) side->erase("histogram");
  versus["png"] = png;
  return versus;
}

}  // namespace

int cmd_latency(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json", "--vs-cyclictest"},
                  {"--config", "--seconds", "--period-us", "--rt-policy", "--priority", "--cpu", "--png"});
  config::RobotConfig cfg =
      bringup::load_robot_config_checked(args.text("--config", ""));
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
  drivers::sim::InProcessWorld in_process(cell, nullptr, nullptr);
  const std::unique_ptr<hal::ForceTorqueInterface> ft =
      bringup::make_r1_force_torque({cfg, nullptr, clock, nullptr, &in_process, &in_process, sim_world.cell.seed});
  fsm::TouchCycle touch(arm, *ft, cfg.touch.params, cfg.loop.stale_after_ns, bringup::force_torque_stale_after_ns(cfg));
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
  nlohmann::json versus;
  if (args.flag("--vs-cyclictest")) versus = compare_with_cyclictest(args, cfg, seconds, loop.stats().wakeup(), s);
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
  if (!versus.is_null()) report["vs_cyclictest"] = versus;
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
    if (!versus.is_null())
      std::printf("  cyclictest       p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f us (%llu cycles)\n"
                  "  ratio ours/cyclictest: p99 %.3g, max %.3g; histograms in %s\n",
                  versus["cyclictest"]["p50_us"].get<double>(), versus["cyclictest"]["p99_us"].get<double>(),
                  versus["cyclictest"]["p999_us"].get<double>(), versus["cyclictest"]["max_us"].get<double>(),
                  static_cast<unsigned long long>(versus["cyclictest"]["cycles"].get<std::uint64_t>()),
                  versus["ratio_p99"].get<double>(), versus["ratio_max"].get<double>(), versus["png"].get<std::string>().c_str());
  }
  return kExitOk;
}

}  // namespace platehand::tools
