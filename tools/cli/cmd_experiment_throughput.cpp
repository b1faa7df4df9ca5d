// platehand experiment throughput: batches of the lab's protocol run on the simulated
// robot, scheduled and sequential, against the lower bound on any schedule's makespan.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>

#include "config/batch_config.hpp"
#include "fsm/batch/batch_runner.hpp"
#include "fsm/scheduler/schedule.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/profile_option.hpp"
#include "tools/cli/batch_report.hpp"
#include "tools/cli/batch_tables.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/schedule_gantt.hpp"
#include "tools/cli/stop_signal.hpp"
#include "tools/session/lab_session.hpp"

namespace platehand::tools {

namespace {
namespace sched = fsm::scheduler;
namespace batch = fsm::batch;

struct Measured {
  int plates = 0;
  sched::Policy policy = sched::Policy::kDispatch;
  batch::BatchRecord record;
  double wall_s = 0.0;
};

// What the robot and each processor did over a batch, from its records.
nlohmann::json measured_json(const Measured& m, const sched::LabModel& model) {
  const batch::BatchRecord& b = m.record;
  const double span = b.makespan_s();
  double robot = 0.0;
  for (const auto& s : b.steps)
    if (s.action != config::StepAction::kRun) {
      robot += s.duration_s;
      for (const auto& p : s.phases)
        if (p.state == "WaitForRun") robot -= p.seconds;
    }
  std::map<std::string, double> busy;
  for (const auto& t : b.transfers) busy[t.to] += t.run_end_s - t.end_s;
  nlohmann::json util = nlohmann::json::object();
  for (const auto& site : model.sites)
    if (site.kind == sched::SiteKind::kProcessor) util[site.name] = span > 0 ? busy[site.name] / span : 0.0;
  util["robot"] = span > 0 ? robot / span : 0.0;
  double in_lab = 0.0;
  int timed = 0;
  for (const auto& p : b.plates)
    if (p.first_pick_s >= 0 && p.last_place_s >= 0) {
      in_lab += p.last_place_s - p.first_pick_s;
      ++timed;
    }
  nlohmann::json j = batch_report_json(b);
  j.erase("steps");
  j["utilisation"] = util;
  j["mean_time_in_lab_s"] = timed > 0 ? in_lab / timed : 0.0;
  j["wall_time_s"] = m.wall_s;
  return j;
}

// The executed batch in the scheduler's shape, for the Gantt chart (times from its start).
sched::ScheduleResult as_schedule(const batch::BatchRecord& b, const sched::LabModel& model) {
  sched::ScheduleResult r;
  r.stop = b.completed ? sched::DecisionKind::kDone : sched::DecisionKind::kBlocked;
  r.makespan_s = b.makespan_s();
  for (const auto& e : b.transfers) {
    sched::Transfer t;
    t.plate = e.plate;
    t.from = model.site(e.from);
    t.to = model.site(e.to);
    t.start_s = e.start_s - b.start_s;
    t.arrive_s = e.arrive_s - b.start_s;
    t.ready_s = t.pick_start_s = e.ready_s - b.start_s;
    t.pick_end_s = t.place_start_s = e.pick_end_s - b.start_s;
    t.end_s = e.end_s - b.start_s;
    r.transfers.push_back(t);
  }
  return r;
}

void write_report(const std::filesystem::path& out, const nlohmann::json& report) {
  std::ofstream(out / "results.json") << report.dump(2) << "\n";
  std::ofstream md(out / "report.md");
  md << "# experiment throughput\n\n`" << report["command_line"].get<std::string>() << "` (seed " << report["seed"].get<std::uint64_t>()
     << ", " << report["lab"].get<std::string>()
     << "): batches of the lab's protocol run on the simulated robot, every placement judged by the referee.\n\n"
     << batch_table_markdown(report["batches"], true);
  md << "\nUtilisation (dispatch) and each plate's mean time in the lab:\n\n| plates |";
  const auto& first = report["batches"].front()["dispatch"]["utilisation"];
  for (const auto& [name, u] : first.items()) md << " " << name << " |";
  md << " time in lab (min) |\n|---|";
  for (std::size_t i = 0; i <= first.size(); ++i) md << "---|";
  md << "\n";
  for (const auto& b : report["batches"]) {
    md << "| " << b["plates"].get<int>() << " |";
    for (const auto& [name, u] : b["dispatch"]["utilisation"].items()) {
      char c[32];
      std::snprintf(c, sizeof c, " %.2f |", u.get<double>());
      md << c;
    }
    char c[32];
    std::snprintf(c, sizeof c, " %.1f |\n", b["dispatch"]["mean_time_in_lab_s"].get<double>() / 60);
    md << c;
  }
  const auto& mn = report["action_times_min_s"];
  char line[400];
  std::snprintf(line, sizeof line,
                "\nThe bound (docs/scheduling.md) is costed with the shortest action times the robot showed over all "
                "these batches: dock %.1f, look %.1f, touch %.1f, pick %.1f, place %.1f, retract %.1f s, drives +%.1f s over "
                "distance / speed, a re-docking drive %.1f s.\n",
                mn["dock"].get<double>(), mn["marker_look"].get<double>(), mn["touch"].get<double>(), mn["pick"].get<double>(),
                mn["place"].get<double>(), mn["retract"].get<double>(), mn["drive_overhead"].get<double>(),
                mn["redock_drive"].get<double>());
  md << line << "\nGantt charts (robot row and one per instrument; grey: the robot waits for a run): "
     << gantt_links_markdown(report["batches"]);
  if (!md) throw std::runtime_error("cannot write " + (out / "report.md").string());
}

nlohmann::json times_json(const sched::ActionTimes& t) {
  return {{"dock", t.dock_s},          {"marker_look", t.marker_look_s}, {"touch", t.touch_s},
          {"pick", t.pick_s},          {"place", t.place_s},             {"retract", t.retract_s},
          {"drive_overhead", t.drive_overhead_s}, {"redock_drive", t.redock_drive_s}};
}

}  // namespace

int experiment_throughput(const Argv& argv) {
  const Args args(argv, {"--json"}, {"--plates", "--seed", "--out", "--config", "--lab", "--localize", "--profile"});
  const std::vector<int> counts = parse_count_list("--plates", args.text("--plates", "1,2,4,8"), 64);
  const std::uint64_t seed = args.seed("--seed", 1);
  const std::string localize_text = args.text("--localize", "");  // absent: the lab's
  const std::optional<config::LocalizeMode> localize = config::parse_localize_mode(localize_text);
  if (args.has("--localize") && !localize)
    throw UsageError("--localize must be on_change or every_visit, not '" + localize_text + "'");
  const std::filesystem::path out = args.text("--out", "out/experiment-throughput");
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec || !std::filesystem::is_directory(out)) throw UsageError("--out " + out.string() + ": cannot create the folder");
  config::RobotConfig robot = bringup::load_robot_config_checked(args.text("--config", ""));
  const std::string profile = apply_profile_option(args, robot);
  if (bringup::world_is_remote(robot))
    throw UsageError("--config: the experiment runs in the simulated lab of this process (drivers.instruments: sim)");
  config::LabConfig lab = args.has("--lab") ? config::load_lab_config(args.text("--lab", "")) : config::default_lab_config();
  if (localize) lab.localize = *localize;
  std::vector<config::BatchConfig> batches;
  for (const int n : counts) batches.push_back(config::protocol_batch_config(lab, n));  // errors before any run

  const StopSignalScope stop;
  std::vector<Measured> runs;
  sched::ActionTimeEstimator pooled;  // every batch's visits, for the measured minima
  const sched::LabModel base_model = batch::batch_lab_model(lab, {});
  for (std::size_t i = 0; i < counts.size(); ++i)
    for (const sched::Policy policy : {sched::Policy::kDispatch, sched::Policy::kSequential}) {
      std::fprintf(stderr, "experiment throughput: %d plates, %s ...\n", counts[i], sched::to_string(policy));
      const auto t0 = std::chrono::steady_clock::now();
      app::LabSession session(robot, lab, seed, fsm::Strategy::kCvTf);
      session.set_stop_request(&g_stop_signal);
      Measured m;
      m.plates = counts[i];
      m.policy = policy;
      m.record = session.run_batch(batches[i], policy);
      m.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::string previous;
      for (const auto& s : m.record.steps) {
        pooled.observe(base_model, s, previous);
        if (s.action != config::StepAction::kRun && s.ok) previous = s.station;
      }
      runs.push_back(std::move(m));
      if (StopSignalScope::received()) break;
    }
  if (StopSignalScope::received()) {
    std::fprintf(stderr, "experiment throughput: stopped by signal %d; no report\n", StopSignalScope::received());
    return StopSignalScope::exit_code();
  }

  std::string command = "platehand experiment throughput";
  for (const auto& a : argv) command += " " + a;
  const sched::ActionTimes least = pooled.minimum();
  const sched::LabModel bound_model = batch::batch_lab_model(lab, least);
  nlohmann::json report = {{"experiment", "throughput"}, {"command_line", command}, {"seed", seed},
                           {"lab", lab.source.empty() ? "<built-in lab.yaml>" : lab.source},
                           {"localize", config::to_string(lab.localize)},
                           {"action_times_min_s", times_json(least)}, {"action_times_mean_s", times_json(pooled.estimate())},
                           {"batches", nlohmann::json::array()}};
  bool all_good = true;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const Measured& d = runs[2 * i];
    const Measured& q = runs[2 * i + 1];
    const sched::Batch sb = batch::scheduler_batch(batches[i], bound_model);
    const sched::LowerBound bound = sched::lower_bound(bound_model, sb);
    const std::string stem = (out / ("gantt_" + std::to_string(counts[i]))).string();
    char title[200];
    std::snprintf(title, sizeof title, "%d plates, dispatch (run): %.1f min (bound %.1f min, %s)", counts[i],
                  d.record.makespan_s() / 60, bound.makespan_s / 60, bound.binding.c_str());
    write_gantt_png(stem + "_dispatch.png", bound_model, sb, as_schedule(d.record, bound_model), title);
    std::snprintf(title, sizeof title, "%d plates, sequential (run): %.1f min", counts[i], q.record.makespan_s() / 60);
    write_gantt_png(stem + "_sequential.png", bound_model, sb, as_schedule(q.record, bound_model), title);
    all_good = all_good && d.record.completed && q.record.completed && batch_placements_below_one(d.record).empty() &&
               batch_placements_below_one(q.record).empty();
    report["batches"].push_back(batch_comparison_json(counts[i], measured_json(d, base_model), measured_json(q, base_model), bound,
                                                      d.record.makespan_s(), q.record.makespan_s()));
  }
  write_report(out, report);
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("experiment throughput: %s, seed %llu, localize %s (measured on the simulated robot)\n",
                report["lab"].get<std::string>().c_str(), static_cast<unsigned long long>(seed), report["localize"].get<std::string>().c_str());
    print_batch_table(report["batches"]);
    std::printf("  %s\n", all_good ? "every batch completed, every placement scored 1"
                                   : "NOT every batch completed with every placement at 1: see results.json");
  }
  std::fprintf(stderr, "experiment throughput: results.json, report.md and Gantt charts in %s\n", out.string().c_str());
  return all_good ? kExitOk : kExitFailure;
}

}  // namespace platehand::tools
