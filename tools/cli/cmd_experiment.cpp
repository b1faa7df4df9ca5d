// platehand experiment <mockup|instruments>: the study's experiments (section 4) in the
// simulated lab. Writes JSON, a Markdown report and PNG plots into --out; the statistics
// (one-way ANOVA, Tukey HSD) and plots come from tools/experiment_stats.py (SciPy and
// Matplotlib from Debian), run by /usr/bin/python3.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "geometry/se3.hpp"
#include "tools/session/lab_session.hpp"
#include "tools/cli/stop_signal.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/helper_scripts.hpp"
#include "tools/cli/profile_option.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/stats.hpp"

#ifndef PLATEHAND_SOURCE_DIR
#define PLATEHAND_SOURCE_DIR "."
#endif

extern char** environ;

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand experiment mockup [--reps N] [--seed S] [--out DIR] [--config FILE] [--profile ideal|study] [--json]\n"
    "       platehand experiment instruments [--trials N] [--seed S] [--out DIR] [--config FILE] [--lab FILE]\n"
    "                                        [--profile ideal|study] [--json]\n"
    "       platehand experiment throughput [--plates 1,2,4,8] [--seed S] [--out DIR] [--config FILE] [--lab FILE]\n"
    "                                       [--localize on_change|every_visit] [--profile ideal|study] [--json]\n"
    "  mockup: mockup1 at seven orientations (-90..+90 deg) x N reps x strategies VL, CV, CV+TF (section 4.1).\n"
    "  instruments: each real instrument re-posed with +-10 mm / +-5 deg noise per trial, CV+TF (section 4.2).\n"
    "  throughput: batches of N copies of the lab's protocol run on the simulated robot, scheduled (dispatch) and\n"
    "  sequential: makespan, plates/h, utilisation, time in the lab, the lower bound on any schedule's makespan\n"
    "  (docs/scheduling.md) costed with the shortest action times measured, the ratios; report.md, results.json\n"
    "  and a Gantt chart per batch and policy. --localize overrides the lab's `localize` (every_visit: a touch\n"
    "  at every visit, as the study does).\n"
    "  mockup and instruments write results.json (every trial), stats.json (the statistics: rates and intervals, spreads, ANOVA\n"
    "  and Tukey for mockup), report.md and PNG plots into --out (default out/experiment-<name>).\n"
    "  --profile: the simulated world's realism profile over robot.yaml's sim.profile (ideal; study: the study's\n"
    "  robot, docs/sim.md); the reports name it, and mockup's and instruments' put the study's figures beside ours.\n"
    "  Defaults: --reps 3 (1..1000), --trials 10 (1..10000), --seed 1, the built-in robot.yaml and lab.\n";

std::string stats_script() { return helper_script("experiment_stats.py"); }

// The statistics need Debian's python3-numpy, python3-scipy and python3-matplotlib under
// /usr/bin/python3: checked before an experiment starts, not after it ran.
void preflight_stats() {
  const std::string script = stats_script();
  if (!std::filesystem::exists(script)) throw InputError("the statistics script is missing: " + script);
  if (!std::filesystem::exists("/usr/bin/python3"))
    throw InputError("/usr/bin/python3 is missing (apt install python3 python3-numpy python3-scipy python3-matplotlib)");
  const std::filesystem::path scratch = std::filesystem::temp_directory_path() / ("platehand-pycheck-" + std::to_string(getpid()));
  const int rc = run_program({"/usr/bin/python3", "-c", "import numpy, scipy.stats, matplotlib"}, scratch);
  std::error_code ec;
  std::filesystem::remove(scratch, ec);
  if (rc != 0)
    throw InputError("the statistics need python3-numpy, python3-scipy and python3-matplotlib for /usr/bin/python3 "
                     "(apt install python3-numpy python3-scipy python3-matplotlib; tools/setup does it)");
}

// Runs the stats/plots script on results.json; returns its JSON (stdout).
nlohmann::json run_stats(const std::string& kind, const std::filesystem::path& out) {
  const std::string script = stats_script();
  const std::filesystem::path stats_file = out / "stats.json";
  if (run_program({"/usr/bin/python3", script, kind, (out / "results.json").string(), out.string()}, stats_file) != 0)
    throw std::runtime_error("the statistics script " + script + " failed on " + (out / "results.json").string());
  std::ifstream in(stats_file);
  return nlohmann::json::parse(in);
}

struct Trial {
  std::string group;      // strategy or instrument
  double orientation_deg = 0;
  double score = 0;
  double dx_mm = 0, dy_mm = 0, dyaw_deg = 0;  // meaningful only when released
  bool released = false;                      // the plate was let go (a trial without has no offset)
  double duration_s = 0;
  std::map<std::string, double> phases;
  std::vector<std::string> phase_order;  // execution order
  std::vector<std::string> recoveries;
  std::string outcome, error;
};

nlohmann::json trial_json(const Trial& t) {
  return {{"group", t.group}, {"orientation_deg", t.orientation_deg}, {"score", t.score}, {"released", t.released}, {"dx_mm", t.dx_mm},
          {"dy_mm", t.dy_mm}, {"dyaw_deg", t.dyaw_deg}, {"duration_s", t.duration_s}, {"phases_s", t.phases},
          {"phase_order", t.phase_order}, {"recoveries", t.recoveries}, {"outcome", t.outcome}, {"error", t.error}};
}

Trial place_once(app::LabSession& session, const std::string& group, double orientation_deg) {
  session.give_plate_to_r2();
  const app::StepRecord rec = session.do_step(session.lab().protocol.front(), 0);
  Trial t;
  t.group = group;
  t.orientation_deg = orientation_deg;
  t.score = std::max(0.0, rec.score);
  t.dx_mm = rec.dx_mm;
  t.dy_mm = rec.dy_mm;
  t.dyaw_deg = rec.dyaw_deg;
  t.released = rec.released;
  t.duration_s = rec.duration_s;
  for (const auto& p : rec.phases) {
    if (!t.phases.count(p.state)) t.phase_order.push_back(p.state);
    t.phases[p.state] += p.seconds;
  }
  t.recoveries = rec.recoveries;
  t.outcome = fsm::executor::to_string(rec.outcome);
  t.error = rec.error;
  session.remove_plate();
  return t;
}

// The phases in the order the trials ran them (first appearance).
void add_phase_order(std::vector<std::string>& order, const Trial& t) {
  for (const auto& p : t.phase_order)
    if (std::find(order.begin(), order.end(), p) == order.end()) order.push_back(p);
}

// What a reader of report.md needs to reproduce and judge it: the command, the build, the
// seed and the noise the simulated world applied.
nlohmann::json provenance(const std::string& kind, const Argv& argv, const config::RobotConfig& robot,
                          const config::LabConfig& lab) {
  std::string command = "platehand experiment " + kind;
  for (const auto& a : argv) command += " " + (a.find(' ') == std::string::npos ? a : "'" + a + "'");
  const drivers::sim::SimWorldParams world = drivers::sim::parse_sim_params(robot);
  const auto& r1 = world.cell.r1;
  const Eigen::Isometry3d mount_error = robot.robot.T_R1tool_cam.inverse() * world.T_R1tool_cam;
  nlohmann::json noise = {
      {"base_after_slam", {{"mm", lab.base.slam_error_m * 1e3}, {"deg", geometry::rad_to_deg(lab.base.slam_error_rad)}}},
      {"base_after_vl_docking", {{"mm", lab.base.vl_error_m * 1e3}, {"deg", geometry::rad_to_deg(lab.base.vl_error_rad)}}},
      {"arm_position_sigma_mm", r1.noise.position_sigma_m * 1e3},
      {"arm_velocity_sigma_mm_s", r1.noise.velocity_sigma_mps * 1e3},
      {"force_sigma_n", r1.noise.force_sigma_n},
      {"plate_grip_error_mm", lab.plate_grip_error_m * 1e3},
      {"camera_mount_error", {{"mm", mount_error.translation().norm() * 1e3},
                              {"deg", geometry::rad_to_deg(Eigen::AngleAxisd(mount_error.linear()).angle())}}},
      {"camera", "rendered frames of the true lens (sim.camera) from R1's true pose"},
  };
  return {{"command_line", command},
          {"version", PLATEHAND_VERSION},
          {"commit", PLATEHAND_GIT_COMMIT},
          {"robot_config", robot.source.empty() ? "<built-in robot.yaml>" : robot.source},
          {"lab", lab.source.empty() ? "<built-in>" : lab.source},
          {"profile", drivers::sim::to_string(world.profile)},
          {"noise_model", noise}};
}

// Inputs and outputs are checked before any work starts.
void preflight_out_dir(const std::filesystem::path& out) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec || !std::filesystem::is_directory(out)) throw UsageError("--out " + out.string() + ": cannot create the folder (" + ec.message() + ")");
  const std::filesystem::path probe = out / ".platehand-write-test";
  if (!std::ofstream(probe)) throw UsageError("--out " + out.string() + ": the folder is not writable");
  std::filesystem::remove(probe, ec);
}

// Progress: one line redrawn in place on a terminal, one line per update in a log.
void progress(const std::string& line) {
  static const bool tty = isatty(STDERR_FILENO) != 0;
  std::fprintf(stderr, tty ? "\r\033[K%s" : "%s\n", line.c_str());
}

// Ctrl-C or SIGTERM: the trials so far go to results.json (no statistics) and stdout.
int interrupted(const std::string& kind, const std::filesystem::path& out, nlohmann::json results, bool json) {
  results["interrupted_by_signal"] = StopSignalScope::received();
  std::ofstream(out / "results.json") << results.dump(2);
  if (json) std::cout << results.dump(2) << std::endl;
  std::fprintf(stderr, "\nexperiment %s: stopped by signal %d after %zu trials; they are in %s (no statistics)\n",
               kind.c_str(), StopSignalScope::received(), results["trials"].size(), (out / "results.json").string().c_str());
  return StopSignalScope::exit_code();
}

int finish(const std::string& kind, const std::filesystem::path& out, nlohmann::json results, bool json) {
  std::ofstream(out / "results.json") << results.dump(2);
  const nlohmann::json stats = run_stats(kind, out);
  for (auto it = stats.begin(); it != stats.end(); ++it) results[it.key()] = it.value();
  results.erase("trials_detail");
  std::ofstream(out / "results.json") << results.dump(2);
  if (json) std::cout << results.dump(2) << std::endl;
  else std::printf("%s", stats.value("summary_text", std::string()).c_str());
  std::fprintf(stderr, "experiment %s: results.json, report.md and plots in %s\n", kind.c_str(), out.string().c_str());
  return kExitOk;
}

int experiment_mockup(const Argv& argv) {
  const Args args(argv, {"--json"}, {"--reps", "--seed", "--out", "--config", "--profile"});
  const long reps = args.integer("--reps", 3, 1, 1000);
  const std::uint64_t seed = args.seed("--seed", 1);
  const std::filesystem::path out = args.text("--out", "out/experiment-mockup");
  config::RobotConfig robot = bringup::load_robot_config_checked(args.text("--config", ""));
  const std::string profile = apply_profile_option(args, robot);
  const config::LabConfig lab = config::load_lab_config_text(config::mockup_lab_yaml(), "<built-in mockup_lab.yaml>");
  preflight_out_dir(out);
  preflight_stats();
  const StopSignalScope stop;
  const auto& inst = lab.instruments.front();
  const auto wall_start = std::chrono::steady_clock::now();
  nlohmann::json trials = nlohmann::json::array();
  std::vector<std::string> phase_order;
  const double orientations[] = {-90, -60, -30, 0, 30, 60, 90};
  for (fsm::Strategy strategy : {fsm::Strategy::kVl, fsm::Strategy::kCv, fsm::Strategy::kCvTf}) {
    if (StopSignalScope::received()) break;
    app::LabSession session(robot, lab, seed * 101 + static_cast<std::uint64_t>(strategy), strategy);
    session.set_stop_request(&g_stop_signal);
    // Turn the cube about its own vertical axis through its centre.
    const Eigen::Vector3d centre_in_inst = inst.boxes.front().T_inst_box.translation();
    for (double deg : orientations) {
      if (StopSignalScope::received()) break;
      const Eigen::Isometry3d turn = Eigen::Translation3d(centre_in_inst) *
                                     Eigen::AngleAxisd(geometry::deg_to_rad(deg), Eigen::Vector3d::UnitZ()) *
                                     Eigen::Translation3d(-centre_in_inst);
      session.set_instrument_pose(inst.name, inst.T_map_inst * turn);
      session.teach_vl_handover(inst.name);  // the study hard-codes VL's handover before each test
      for (long r = 0; r < reps && !StopSignalScope::received(); ++r) {
        const Trial t = place_once(session, fsm::to_string(strategy), deg);
        if (StopSignalScope::received()) break;  // an interrupted trial is not a result
        trials.push_back(trial_json(t));
        add_phase_order(phase_order, t);
        char line[160];
        std::snprintf(line, sizeof line, "mockup %-5s %+4.0f deg rep %ld/%ld: %s", fsm::to_string(strategy), deg, r + 1,
                      reps, t.outcome.c_str());
        progress(line);
      }
    }
  }
  if (isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  nlohmann::json results = {{"experiment", "mockup"}, {"reps", reps}, {"seed", seed}, {"orientations_deg", orientations},
                            {"phase_order", phase_order}, {"trials", trials}, {"wall_time_s", wall_s},
                            {"provenance", provenance("mockup", argv, robot, lab)}};
  if (StopSignalScope::received()) return interrupted("mockup", out, results, args.flag("--json"));
  return finish("mockup", out, results, args.flag("--json"));
}

int experiment_instruments(const Argv& argv) {
  const Args args(argv, {"--json"}, {"--trials", "--seed", "--out", "--config", "--lab", "--profile"});
  const long n = args.integer("--trials", 10, 1, 10000);
  const std::uint64_t seed = args.seed("--seed", 1);
  const std::filesystem::path out = args.text("--out", "out/experiment-instruments");
  config::RobotConfig robot = bringup::load_robot_config_checked(args.text("--config", ""));
  const std::string profile = apply_profile_option(args, robot);
  const config::LabConfig base_lab =
      args.has("--lab") ? config::load_lab_config(args.text("--lab", "")) : config::default_lab_config();
  preflight_out_dir(out);
  preflight_stats();
  const StopSignalScope stop;
  const auto wall_start = std::chrono::steady_clock::now();
  std::mt19937_64 rng(seed * 7 + 3);
  std::uniform_real_distribution<double> u(-1, 1);
  nlohmann::json trials = nlohmann::json::array();
  std::vector<std::string> phase_order;
  for (const auto& station : base_lab.stations) {
    const auto& inst = base_lab.instrument(station.instrument);
    if (inst.kind != config::InstrumentKind::kProcessor || StopSignalScope::received()) continue;
    config::LabConfig lab = base_lab;
    lab.protocol = {{station.name, config::StepAction::kPlace}};
    lab.localize = config::LocalizeMode::kEveryVisit;  // the study touches at every trial (section 4.2)
    app::LabSession session(robot, lab, seed * 131 + std::hash<std::string>{}(inst.name) % 1000, fsm::Strategy::kCvTf);
    session.set_stop_request(&g_stop_signal);
    for (long t = 0; t < n && !StopSignalScope::received(); ++t) {
      // Back to the default position, then +-10 mm / +-5 deg of fresh noise (section 4.2).
      const Eigen::Isometry3d noise = geometry::make_pose_rpy(0.010 * u(rng), 0.010 * u(rng), 0, 0, 0, geometry::deg_to_rad(5) * u(rng));
      session.set_instrument_pose(inst.name, inst.T_map_inst * noise);
      const Trial trial = place_once(session, inst.name, 0);
      if (StopSignalScope::received()) break;
      trials.push_back(trial_json(trial));
      add_phase_order(phase_order, trial);
      char line[160];
      std::snprintf(line, sizeof line, "instruments %-18s trial %ld/%ld: %s", inst.name.c_str(), t + 1, n, trial.outcome.c_str());
      progress(line);
    }
  }
  if (isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  nlohmann::json results = {{"experiment", "instruments"}, {"trials_per_instrument", n}, {"seed", seed}, {"trials", trials},
                            {"phase_order", phase_order}, {"wall_time_s", wall_s},
                            // The experiment's own variable (section 4.2): uniform, about the default pose.
                            {"reposing", {{"mm", 10.0}, {"deg", 5.0}, {"distribution", "uniform in x, y and yaw"}}},
                            {"provenance", provenance("instruments", argv, robot, base_lab)}};
  if (StopSignalScope::received()) return interrupted("instruments", out, results, args.flag("--json"));
  return finish("instruments", out, results, args.flag("--json"));
}
}  // namespace

int cmd_experiment(const Argv& argv) {
  if (argv.empty() || argv[0] == "--help" || argv[0] == "-h") {
    std::fputs(kHelp, argv.empty() ? stderr : stdout);
    return argv.empty() ? kExitUsage : kExitOk;
  }
  const Argv rest(argv.begin() + 1, argv.end());
  if (wants_help(rest, kHelp)) return kExitOk;
  if (argv[0] == "mockup") return experiment_mockup(rest);
  if (argv[0] == "instruments") return experiment_instruments(rest);
  if (argv[0] == "throughput") return experiment_throughput(rest);
  throw UsageError("unknown experiment '" + argv[0] + "' (available: mockup, instruments, throughput)");
}

}  // namespace platehand::tools
