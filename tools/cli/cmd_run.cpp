// platehand run: the CMC protocol in the simulated lab (the main job).
#include <chrono>
#include <cstdio>
#include <iostream>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "drivers/sim/world/sim_params.hpp"
#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "tools/session/lab_session.hpp"
#include "tools/bringup/device_table.hpp"
#include "config/batch_config.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/profile_option.hpp"
#include "tools/cli/batch_report.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/run_report.hpp"
#include "tools/cli/stop_signal.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand run [--lab FILE] [--config FILE] [--runs N] [--seed S] [--strategy VL|CV|CV+TF] [--json] [--quiet]\n"
    "                    [--trace FILE] [--plates N | --batch FILE] [--schedule dispatch|sequential] [--profile ideal|study]\n"
    "  Runs the lab's protocol (built-in: the CMC protocol storage -> pipetting station (Run) ->\n"
    "  plate sealer (Run) -> plate reader (Run) -> discard) N times in the simulated lab. The RT loop runs\n"
    "  on its own thread for the whole session, on robot.yaml's loop.clock (virtual: lockstep, faster than\n"
    "  real time; real: the configured period with the rt: settings); the summary reports its statistics.\n"
    "  Live progress goes to stderr; the summary (or --json) to stdout. A run completes when the controller\n"
    "  carried out every step as it sensed them (an instrument's plate sensor confirms each placement); the\n"
    "  referee scores every placement from the world's truth but never steers the run. Exit 0 when every run\n"
    "  completed and every placement scored 1, 1 otherwise (the summary names the step and the score).\n"
    "  SIGINT or SIGTERM: the motion under way ends, R1 parks, R2 keeps the plate, the partial summary (or\n"
    "  JSON) is printed and the exit code is 130 or 143.\n"
    "  With drivers.instruments: hil (a robot.yaml from `platehand hil --write-robot`) the world is another\n"
    "  process's: every device is reached over its wire and that process's referee scores the placements.\n"
    "  --trace FILE writes the executor's trace (every state change, touch, solve and recovery, with its\n"
    "  loop time) when the session ends.\n"
    "  --plates N runs a batch of N plates (P001 ...) on the lab's protocol at once, --batch FILE the plates a\n"
    "  batch file names (ids, workflows, start slots; docs/scheduling.md). The scheduler picks each next\n"
    "  transfer so that the instruments run in parallel (--schedule dispatch, the default) or runs one plate\n"
    "  after another (--schedule sequential, the baseline); the summary gives the makespan and plates/h.\n"
    "  Against platehand hil, start it with the same --plates N or --batch FILE (it puts those plates in its\n"
    "  stores); the batch is refused before anything moves when a store's report of its slots disagrees.\n"
    "  Defaults: the built-in lab and robot.yaml, --runs 1 (1..1000), --seed sim.seed (1), --strategy CV+TF,\n"
    "  --profile: robot.yaml's sim.profile (ideal; study: the study's robot, docs/sim.md).\n";
}  // namespace

fsm::Strategy parse_strategy_arg(const Args& args, fsm::Strategy fallback) {
  if (!args.has("--strategy")) return fallback;
  fsm::Strategy s;
  const std::string text = args.text("--strategy", "");
  if (!fsm::parse_strategy(text.c_str(), s)) throw UsageError("--strategy must be VL, CV or CV+TF, got '" + text + "'");
  return s;
}

// The plate's path through the protocol must make sense before anything moves: a pick
// where a plate is, a place with a plate in R2, a run on a loaded instrument.
void check_protocol_custody(const config::LabConfig& lab) {
  std::string at = lab.storage() ? lab.storage()->name : "";  // where the plate is: an instrument, "R2" or nowhere
  for (std::size_t k = 0; k < lab.protocol.size(); ++k) {
    const auto& step = lab.protocol[k];
    const std::string inst = lab.station(step.station).instrument;
    const std::string key = "protocol[" + std::to_string(k) + "]";
    auto fail = [&](const std::string& why) {
      std::string hint;
      if (k == 0 && step.action == config::StepAction::kPlace)
        hint = "; a lab whose protocol starts with a place (the mockup bench) is for `platehand experiment mockup`";
      throw config::ConfigError(lab.source, key, why + hint);
    };
    switch (step.action) {
      case config::StepAction::kPick:
        if (at != inst) fail("picks from " + inst + " but the plate is " + (at.empty() ? "nowhere (no storage instrument)" : "at " + at));
        at = "R2";
        break;
      case config::StepAction::kPlace:
        if (at != "R2") fail("places at " + inst + " but R2 holds no plate" + (at.empty() ? "" : " (it is at " + at + ")"));
        at = lab.instrument(inst).kind == config::InstrumentKind::kDiscard ? "" : inst;
        break;
      case config::StepAction::kRun:
        if (at != inst) fail("runs " + inst + " without a plate in it");
        break;
    }
  }
}

namespace {
// One line per network driver: what crossed its wire and what went wrong on it.
void print_driver_summary(const nlohmann::json& drivers) {
  for (const auto& [device, d] : drivers.items()) {
    const std::string type = d.value("type", "");
    if (type == "abb_egm") {
      std::printf("  %-10s EGM: %llu received, %llu lost, %llu undecodable; reply p99 %.0f us", device.c_str(),
                  static_cast<unsigned long long>(d["received"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(d["lost"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(d["decode_errors"].get<std::uint64_t>()),
                  d["reply_latency_us"]["p99"].get<double>());
      if (d.contains("round_trip_us"))
        std::printf(", round trip p50 %.0f p99 %.0f max %.0f us", d["round_trip_us"]["p50"].get<double>(),
                    d["round_trip_us"]["p99"].get<double>(), d["round_trip_us"]["max"].get<double>());
      std::printf("\n");
    } else if (type == "onrobot") {
      std::printf("  %-10s Modbus (%s): %llu status reads, %llu commands, %llu timeouts, %llu exceptions, %llu disconnects\n",
                  device.c_str(), d["model"].get<std::string>().c_str(),
                  static_cast<unsigned long long>(d["status_reads"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(d["commands_written"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(d["timeouts"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(d["exceptions"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(d["disconnects"].get<std::uint64_t>()));
    } else if (type == "mir") {
      std::printf("  %-10s MiR REST: %llu failed requests\n", device.c_str(),
                  static_cast<unsigned long long>(d["failed_requests"].get<std::uint64_t>()));
    }
  }
}
}  // namespace

int cmd_run(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json", "--quiet"},
                  {"--lab", "--config", "--runs", "--seed", "--strategy", "--trace", "--plates", "--batch", "--schedule", "--profile"});
  std::FILE* trace_file = nullptr;
  if (args.has("--trace")) {
    trace_file = std::fopen(args.text("--trace", "").c_str(), "w");
    if (trace_file == nullptr) throw UsageError("--trace: cannot write '" + args.text("--trace", "") + "'");
  }
  config::RobotConfig robot = bringup::load_robot_config_checked(args.text("--config", ""));
  (void)apply_profile_option(args, robot);
  const drivers::sim::SimWorldParams sim_world = drivers::sim::parse_sim_params(robot);
  const config::LabConfig lab = args.has("--lab") ? config::load_lab_config(args.text("--lab", "")) : config::default_lab_config();
  const bool batch_mode = args.has("--plates") || args.has("--batch");
  if (batch_mode && args.has("--runs")) throw UsageError("--runs: a batch (--plates, --batch) runs once");
  if (args.has("--schedule") && !batch_mode) throw UsageError("--schedule: only with --plates or --batch");
  fsm::scheduler::Policy policy = fsm::scheduler::Policy::kDispatch;
  if (args.has("--schedule")) {
    const std::string p = args.text("--schedule", "");
    if (p == "sequential") policy = fsm::scheduler::Policy::kSequential;
    else if (p != "dispatch") throw UsageError("--schedule must be dispatch or sequential, got '" + p + "'");
  }
  const std::optional<config::BatchConfig> named = batch_from_args(args, lab);
  if (!named) check_protocol_custody(lab);
  const config::BatchConfig batch = named.value_or(config::BatchConfig{});
  const long runs = batch_mode ? 1 : args.integer("--runs", 1, 1, 1000);
  if (runs > 1 && bringup::world_is_remote(robot))
    throw UsageError("--runs: with drivers.instruments: hil the plate is platehand hil's, which starts one run's plate "
                     "in storage; run once per platehand hil");
  const std::uint64_t seed = args.seed("--seed", sim_world.cell.seed);
  const fsm::Strategy strategy = parse_strategy_arg(args, fsm::Strategy::kCvTf);
  const bool json = args.flag("--json"), quiet = args.flag("--quiet");
  const bool tty = isatty(STDERR_FILENO) != 0;

  const auto wall_start = std::chrono::steady_clock::now();
  app::LabSession session(robot, lab, seed, strategy);
  if (session.real_clock() && !session.rt_setup_report().failures.empty())
    std::fprintf(stderr, "platehand run: warning: real-time set-up incomplete (rt.policy %s): %s\n",
                 rt::to_string(robot.rt.policy), session.rt_setup_report().failures.c_str());
  const StopSignalScope stop;  // Ctrl-C / SIGTERM: a safe stop, a partial summary, exit 130 / 143
  session.set_stop_request(&g_stop_signal);
  std::string last;
  const app::ProgressFn progress = [&](const fsm::executor::Progress& p) {
    if (quiet) return;
    const std::string line = fsm::executor::to_text(p);
    // Same station and state: overwrite the line on a terminal, skip it in a log.
    const std::string key = std::to_string(p.run) + p.station + config::to_string(p.action) + p.state;
    if (key == last && !tty) return;
    std::fprintf(stderr, tty ? "\r\033[K%s" : "%s\n", line.c_str());
    last = key;
  };
  std::vector<app::RunRecord> records;
  long completed = 0;
  fsm::batch::BatchRecord batch_record;
  if (batch_mode) batch_record = session.run_batch(batch, policy, progress);
  for (long r = 0; r < (batch_mode ? 0 : runs); ++r) {
    records.push_back(session.run_protocol(static_cast<int>(r), progress));
    if (records.back().completed) ++completed;
    else break;  // a failed run leaves the lab in a state the next run cannot start from
    if (StopSignalScope::received()) break;
  }
  if (tty && !quiet) std::fprintf(stderr, "\n");
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (trace_file != nullptr) {
    std::fprintf(trace_file,
                 "# platehand run trace: each line starts with the loop time in s. Lengths in mm and angles in degrees in\n"
                 "# the frame named, forces in N. Lines: state changes (State -> event), contacts (face, probe centre,\n"
                 "# time, peak force), solves (residuals, outliers, pose), recoveries, plans and device events.\n");
    for (const std::string& line : session.trace()) std::fprintf(trace_file, "%s\n", line.c_str());
    std::fclose(trace_file);
  }
  LoopReport loop;
  loop.real_clock = session.real_clock();
  loop.period_ms = static_cast<double>(robot.loop.period_ns) * 1e-6;
  loop.stats = session.loop_stats();
  loop.failed_cycles = session.failed_cycles();
  loop.setup = session.rt_setup_report();
  const nlohmann::json drivers = session.stop_and_report_drivers();
  nlohmann::json report = batch_mode ? batch_report_json(batch_record)
                                     : run_report_json(records, completed, session.sim_time_s(), wall_s, strategy, seed);
  if (batch_mode) {
    report["sim_time_s"] = session.sim_time_s();
    report["wall_time_s"] = wall_s;
    report["strategy"] = fsm::to_string(strategy);
    report["seed"] = seed;
  }
  report["loop"] = loop_json(loop);
  if (!drivers.empty()) report["drivers"] = drivers;
  report["judged_here"] = session.has_world();  // false: platehand hil's referee judges
  if (StopSignalScope::received()) report["interrupted_by_signal"] = StopSignalScope::received();
  warn_if_overloaded("platehand run", loop.stats.cycles, loop.stats.missed_cycles, loop.stats.longest_gap_us / 1e3);
  if (json) {
    std::cout << report.dump(2) << std::endl;
  } else if (batch_mode) {
    print_batch_summary(batch_record);
    std::printf("%.1f min simulated in %.1f s wall (%.0fx real time)\n", session.sim_time_s() / 60, wall_s,
                wall_s > 0 ? session.sim_time_s() / wall_s : 0.0);
    print_loop_summary(loop);
  } else {
    print_run_summary(records, completed, runs, session.sim_time_s(), wall_s);
    print_loop_summary(loop);
    print_driver_summary(drivers);
    if (!session.has_world())
      std::printf("  no referee in this process: platehand hil judges the placements (its report, at its end)\n");
  }
  if (StopSignalScope::received()) {
    std::fprintf(stderr, "platehand run: interrupted (%s) after %ld of %ld runs; the arms are parked%s\n",
                 StopSignalScope::received() == SIGINT ? "SIGINT" : StopSignalScope::received() == SIGTERM ? "SIGTERM" : "a signal",
                 completed, runs, session.plate_in_gripper() ? " and R2 holds the plate" : "");
    return StopSignalScope::exit_code();
  }
  if (batch_mode) {
    bool ok = batch_record.completed;
    if (!ok) std::fprintf(stderr, "platehand run: the batch stopped: %s\n", batch_record.failure.c_str());
    for (const std::string& b : batch_placements_below_one(batch_record)) {
      std::fprintf(stderr, "platehand run: the referee scored %s\n", b.c_str());
      ok = false;
    }
    return ok ? kExitOk : kExitFailure;
  }
  bool ok = true;
  if (completed != runs) {
    std::fprintf(stderr, "platehand run: %ld of %ld runs completed; stopped at %s\n", completed, runs,
                 records.empty() ? "start" : records.back().failure.c_str());
    ok = false;
  }
  // The referee's scores decide the exit code after the run, never the run itself.
  for (const std::string& b : placements_below_one(records)) {
    std::fprintf(stderr, "platehand run: the referee scored %s\n", b.c_str());
    ok = false;
  }
  return ok ? kExitOk : kExitFailure;
}

}  // namespace platehand::tools
