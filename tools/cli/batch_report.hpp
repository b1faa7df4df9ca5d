#pragma once
// `platehand run --batch / --plates`: the batch's summary and its JSON. Non-RT.
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "config/batch_config.hpp"
#include "fsm/batch/batch_runner.hpp"
#include "tools/cli/args.hpp"
#include "tools/session/records_json.hpp"

namespace platehand::tools {

// The batch `--plates N` or `--batch FILE` names (run and hil take the same), or none.
inline std::optional<config::BatchConfig> batch_from_args(const Args& args, const config::LabConfig& lab) {
  if (args.has("--plates") && args.has("--batch")) throw UsageError("--plates and --batch: give one of them");
  if (args.has("--plates")) return config::protocol_batch_config(lab, static_cast<int>(args.integer("--plates", 1, 1, 64)));
  if (args.has("--batch")) return config::load_batch_config(args.text("--batch", ""), lab);
  return std::nullopt;
}

// Every placement the referee scored below 1, as "plate P STATION place: score S (why)".
inline std::vector<std::string> batch_placements_below_one(const fsm::batch::BatchRecord& b) {
  std::vector<std::string> out;
  for (const auto& s : b.steps)
    if (s.score >= 0.0 && s.score < 1.0) {
      char score[16];
      std::snprintf(score, sizeof score, "%.1f", s.score);
      out.push_back("plate " + s.plate + " " + s.station + " place: score " + score + (s.judgement.empty() ? "" : " (" + s.judgement + ")"));
    }
  return out;
}

inline nlohmann::json batch_report_json(const fsm::batch::BatchRecord& b) {
  nlohmann::json steps = nlohmann::json::array(), plates = nlohmann::json::array(), transfers = nlohmann::json::array();
  long scored = 0;
  for (const auto& s : b.steps) {
    steps.push_back(app::step_json(s));
    scored += s.score >= 0.0 ? 1 : 0;
  }
  int done = 0;
  for (const auto& p : b.plates) {
    nlohmann::json j = {{"id", p.id}, {"done", p.done}, {"at", p.at}};
    if (p.first_pick_s >= 0 && p.last_place_s >= 0) j["time_in_lab_s"] = p.last_place_s - p.first_pick_s;
    plates.push_back(j);
    done += p.done ? 1 : 0;
  }
  for (const auto& t : b.transfers)
    transfers.push_back({{"plate", b.plates[static_cast<std::size_t>(t.plate)].id}, {"from", t.from}, {"to", t.to},
                         {"start_s", t.start_s - b.start_s}, {"pick_end_s", t.pick_end_s - b.start_s}, {"end_s", t.end_s - b.start_s},
                         {"run_end_s", t.run_end_s - b.start_s}, {"planned_end_s", t.planned.end_s - b.start_s}});
  nlohmann::json j = {{"completed", b.completed}, {"schedule", fsm::scheduler::to_string(b.policy)},
                      {"plates_done", done}, {"makespan_s", b.makespan_s()}, {"plates_per_hour", b.plates_per_hour()},
                      {"plates", plates}, {"transfers", transfers}, {"steps", steps},
                      {"placements_scored", scored}, {"placements_below_1", batch_placements_below_one(b)}};
  if (!b.failure.empty()) j["failure"] = b.failure;
  return j;
}

inline void print_batch_summary(const fsm::batch::BatchRecord& b) {
  int done = 0;
  for (const auto& p : b.plates) done += p.done ? 1 : 0;
  std::printf("batch (%s): %d of %zu plates through their workflow, %s; makespan %.1f min, %.2f plates/h\n",
              fsm::scheduler::to_string(b.policy), done, b.plates.size(), b.completed ? "completed" : "FAILED", b.makespan_s() / 60,
              b.plates_per_hour());
  for (const auto& t : b.transfers) {
    const std::string& id = b.plates[static_cast<std::size_t>(t.plate)].id;
    std::printf("  %7.1f min  %-6s %-18s -> %-18s (%.1f min)\n", (t.start_s - b.start_s) / 60, id.c_str(), t.from.c_str(),
                t.to.c_str(), (t.end_s - t.start_s) / 60);
  }
  for (const auto& p : b.plates) {
    std::string line = "  plate " + p.id + ": " + (p.done ? "done" : "not done") + (p.at.empty() ? "" : ", at " + p.at);
    if (p.first_pick_s >= 0 && p.last_place_s >= 0) {
      char t[48];
      std::snprintf(t, sizeof t, ", %.1f min in the lab", (p.last_place_s - p.first_pick_s) / 60);
      line += t;
    }
    std::printf("%s\n", line.c_str());
  }
  const std::vector<std::string> below = batch_placements_below_one(b);
  long scored = 0;
  for (const auto& s : b.steps) scored += s.score >= 0.0 ? 1 : 0;
  if (below.empty()) std::printf("referee: %ld placement(s) scored, none below 1\n", scored);
  else {
    std::printf("referee: %zu of %ld placement(s) scored below 1\n", below.size(), scored);
    for (const auto& x : below) std::printf("  %s\n", x.c_str());
  }
  if (!b.failure.empty()) std::printf("stopped: %s\n", b.failure.c_str());
}

}  // namespace platehand::tools
