// platehand eval schedule: the batch scheduler on the lab's timing model, against the
// lower bound on any schedule's makespan and against sequential execution.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "fsm/scheduler/action_times.hpp"
#include "fsm/scheduler/lab_from_config.hpp"
#include "fsm/scheduler/schedule.hpp"
#include "tools/session/records_json.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/batch_tables.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/schedule_gantt.hpp"

namespace platehand::tools {

namespace {
namespace sched = fsm::scheduler;

constexpr const char* kHelp =
    "usage: platehand eval schedule [--plates 1,4,8] [--lab FILE] [--localize on_change|every_visit]\n"
    "                               [--phase-times RUN_JSON] [--out DIR] [--json]\n"
    "  Runs batches of N copies of the lab's protocol through the scheduler on its timing model\n"
    "  (drives between the stations' waypoints at the base's speed; the executor's phase times for\n"
    "  docking, the marker look, the touch, pick and place), with the dispatching scheduler and\n"
    "  with sequential execution, and reports each batch's makespan, plates per hour, the lower\n"
    "  bound on any schedule's makespan and what binds it, the ratio to it, and the utilisation\n"
    "  of every instrument and the robot. These are the scheduler's own figures: the robot's are\n"
    "  measured by running the batch. --localize (default: the lab's `localize`): on_change reuses a\n"
    "  touch pose when a marker look agrees; every_visit touches at every visit, as the study does.\n"
    "  --phase-times RUN_JSON: the action times from a `platehand run --json` report of this lab\n"
    "  (each phase's mean over its successful visits, the built-in times counting as one; each\n"
    "  drive's excess over distance / speed as the drives' overhead, a drive where the base is as the\n"
    "  re-docking drive), instead of the built-in ones.\n"
    "  --out DIR: also writes DIR/report.md, DIR/results.json and a Gantt chart per batch and\n"
    "  policy (DIR/gantt_<N>_dispatch.png, DIR/gantt_<N>_sequential.png).\n";

nlohmann::json result_json(const sched::LabModel& lab, const sched::ScheduleResult& r) {
  nlohmann::json util = nlohmann::json::object();
  for (std::size_t s = 0; s < lab.sites.size(); ++s)
    if (lab.sites[s].kind == sched::SiteKind::kProcessor)
      util[lab.sites[s].name] = r.makespan_s > 0 ? r.site_busy_s[s] / r.makespan_s : 0.0;
  util["robot"] = r.makespan_s > 0 ? r.robot_busy_s / r.makespan_s : 0.0;
  double in_lab = 0;
  for (const double t : r.plate_in_lab_s) in_lab += t;
  return {{"stop", sched::to_string(r.stop)},
          {"makespan_s", r.makespan_s},
          {"plates_per_hour", r.plates_per_hour()},
          {"utilisation", util},
          {"mean_time_in_lab_s", r.plate_in_lab_s.empty() ? 0.0 : in_lab / static_cast<double>(r.plate_in_lab_s.size())}};
}
}  // namespace

int cmd_eval_schedule(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--plates", "--lab", "--localize", "--out", "--phase-times"});
  const std::string out = args.text("--out", "");
  if (!out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec || !std::filesystem::is_directory(out)) throw UsageError("--out: cannot make directory '" + out + "'");
  }
  const std::vector<int> counts = parse_count_list("--plates", args.text("--plates", "1,4,8"), 1000);
  const config::LabConfig lab = args.has("--lab") ? config::load_lab_config(args.text("--lab", "")) : config::default_lab_config();
  const std::string mode = args.text("--localize", config::to_string(lab.localize));
  const std::optional<config::LocalizeMode> parsed = config::parse_localize_mode(mode);
  if (!parsed) throw UsageError("--localize must be on_change or every_visit, not '" + mode + "'");
  const sched::LocalizeMode localize = *parsed;  // the scheduler's is the lab's enum
  sched::LabModel model;
  int measured_visits = 0;
  try {
    model = sched::lab_model(lab, sched::ActionTimes{}, localize);
    if (args.has("--phase-times")) {
      const std::string path = args.text("--phase-times", "");
      std::ifstream in(path);
      if (!in) throw UsageError("--phase-times: cannot read '" + path + "'");
      const nlohmann::json run = nlohmann::json::parse(in, nullptr, false);
      if (run.is_discarded() || !run.contains("runs") || !run["runs"].is_array())
        throw InputError(path + ": not a `platehand run --json` report (no \"runs\" list)");
      sched::ActionTimeEstimator estimator;
      for (const auto& r : run["runs"]) {
        std::vector<fsm::executor::StepRecord> steps;
        if (r.contains("steps") && r["steps"].is_array())
          for (const auto& s : r["steps"]) steps.push_back(app::step_from_json(s));
        estimator.observe_run(model, steps);
      }
      if (estimator.visits() == 0) throw InputError(path + ": no successful pick or place to take times from");
      measured_visits = estimator.visits();
      model = sched::lab_model(lab, estimator.estimate(), localize);
    }
  } catch (const std::invalid_argument& e) {
    throw InputError(lab.source + ": " + e.what());
  }
  const sched::ActionTimes& t = model.times;
  nlohmann::json report = {{"lab", lab.source},
                           {"localize", mode},
                           {"action_times_s",
                            {{"from", measured_visits > 0 ? args.text("--phase-times", "") : std::string("built-in")},
                             {"visits_measured", measured_visits},
                             {"dock", t.dock_s},
                             {"marker_look", t.marker_look_s},
                             {"touch", t.touch_s},
                             {"pick", t.pick_s},
                             {"place", t.place_s},
                             {"retract", t.retract_s},
                             {"drive_overhead", t.drive_overhead_s},
                             {"redock_drive", t.redock_drive_s}}},
                           {"batches", nlohmann::json::array()}};
  for (const int n : counts) {
    sched::Batch batch;
    sched::ScheduleResult dispatch, sequential;
    sched::LowerBound bound;
    try {
      batch = sched::protocol_batch(lab, model, n);
      dispatch = sched::run_schedule(model, batch, sched::Policy::kDispatch);
      sequential = sched::run_schedule(model, batch, sched::Policy::kSequential);
      bound = sched::lower_bound(model, batch);
    } catch (const std::invalid_argument& e) {
      throw InputError(lab.source + ", " + std::to_string(n) + " plates: " + e.what());
    }
    if (!out.empty()) {
      const std::string stem = out + "/gantt_" + std::to_string(n);
      char title[200];
      std::snprintf(title, sizeof title, "%d plates, dispatch: %.1f min (bound %.1f min, %s)", n, dispatch.makespan_s / 60,
                    bound.makespan_s / 60, bound.binding.c_str());
      write_gantt_png(stem + "_dispatch.png", model, batch, dispatch, title);
      std::snprintf(title, sizeof title, "%d plates, sequential: %.1f min", n, sequential.makespan_s / 60);
      write_gantt_png(stem + "_sequential.png", model, batch, sequential, title);
    }
    report["batches"].push_back(batch_comparison_json(n, result_json(model, dispatch), result_json(model, sequential), bound,
                                                      dispatch.makespan_s, sequential.makespan_s));
  }
  if (!out.empty()) {
    std::ofstream(out + "/results.json") << report.dump(2) << "\n";
    std::ofstream md(out + "/report.md");
    md << "# eval schedule\n\n" << lab.source << ", localize " << mode
       << ", on the scheduler's timing model (docs/scheduling.md).\n\n"
       << batch_table_markdown(report["batches"], false) << "\nGantt charts: " << gantt_links_markdown(report["batches"]);
    if (!md) throw std::runtime_error("cannot write " + out + "/report.md");
  }
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
    return kExitOk;
  }
  std::printf("eval schedule: %s, localize %s (the scheduler's timing model)\n", lab.source.c_str(), mode.c_str());
  std::printf("  action times (%s): dock %.1f, look %.1f, touch %.1f, pick %.1f, place %.1f, retract %.1f, drive +%.1f, "
              "re-dock drive %.1f s\n",
              measured_visits > 0 ? ("from " + std::to_string(measured_visits) + " measured visits").c_str() : "built-in", t.dock_s,
              t.marker_look_s, t.touch_s, t.pick_s, t.place_s, t.retract_s, t.drive_overhead_s, t.redock_drive_s);
  print_batch_table(report["batches"]);
  const auto& last = report["batches"].back();
  std::printf("  utilisation at %d plates:", last["plates"].get<int>());
  for (const auto& [name, u] : last["dispatch"]["utilisation"].items()) std::printf(" %s %.2f", name.c_str(), u.get<double>());
  std::printf("\n");
  return kExitOk;
}

}  // namespace platehand::tools
