#pragma once
// JSON and text reports of protocol runs. Non-RT.
#include <cstdio>
#include <map>
#include <vector>

#include <nlohmann/json.hpp>

#include "fsm/station_fsm.hpp"
#include "tools/app/lab_session.hpp"

namespace platehand::tools {

inline nlohmann::json step_json(const app::StepRecord& s) {
  nlohmann::json phases = nlohmann::json::object();
  for (const auto& p : s.phases) phases[p.state] = phases.value(p.state, 0.0) + p.seconds;
  nlohmann::json j = {{"station", s.station}, {"instrument", s.instrument}, {"action", s.action}, {"ok", s.ok},
                      {"outcome", s.outcome}, {"start_s", s.start_s}, {"duration_s", s.duration_s},
                      {"phases_s", phases}, {"recoveries", s.recoveries}};
  if (s.score >= 0) {
    j["score"] = s.score;
    j["plate_offset"] = {{"dx_mm", s.dx_mm}, {"dy_mm", s.dy_mm}, {"dyaw_deg", s.dyaw_deg}};
  }
  if (!s.error.empty()) j["error"] = s.error;
  return j;
}

inline nlohmann::json run_report_json(const std::vector<app::RunRecord>& runs, long completed, double sim_s, double wall_s,
                                      fsm::Strategy strategy, std::uint64_t seed) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& r : runs) {
    nlohmann::json steps = nlohmann::json::array(), outcomes = nlohmann::json::array(), recoveries = nlohmann::json::array();
    for (const auto& s : r.steps) {
      steps.push_back(step_json(s));
      if (s.score >= 0) outcomes.push_back({{"station", s.station}, {"score", s.score}, {"outcome", s.outcome}});
      for (const auto& rec : s.recoveries) recoveries.push_back({{"station", s.station}, {"recovery", rec}});
    }
    nlohmann::json j = {{"index", r.index}, {"completed", r.completed}, {"sim_time_s", r.sim_time_s},
                        {"steps", steps}, {"outcomes", outcomes}, {"recoveries", recoveries}};
    if (!r.failure.empty()) j["failure"] = r.failure;
    list.push_back(j);
  }
  return {{"runs", list}, {"completed", completed}, {"sim_time_s", sim_s}, {"wall_time_s", wall_s},
          {"speedup", wall_s > 0 ? sim_s / wall_s : 0.0}, {"strategy", fsm::to_string(strategy)}, {"seed", seed}};
}

inline void print_run_summary(const std::vector<app::RunRecord>& runs, long completed, long requested, double sim_s,
                              double wall_s) {
  std::printf("\n%ld of %ld run(s) completed\n", completed, requested);
  for (const auto& r : runs) {
    std::printf("run %d: %s, %.1f min simulated\n", r.index + 1, r.completed ? "completed" : "FAILED", r.sim_time_s / 60);
    for (const auto& s : r.steps) {
      std::printf("  %-18s %-6s %7.1f s  %-18s", s.station.c_str(), s.action.c_str(), s.duration_s,
                  s.outcome.empty() ? (s.ok ? "ok" : "failed") : s.outcome.c_str());
      if (s.score >= 0) std::printf(" score %.1f (%+.2f, %+.2f mm, %+.2f deg)", s.score, s.dx_mm, s.dy_mm, s.dyaw_deg);
      if (!s.recoveries.empty()) {
        std::printf("  recoveries:");
        for (const auto& x : s.recoveries) std::printf(" %s", x.c_str());
      }
      if (!s.error.empty()) std::printf("  [%s]", s.error.c_str());
      std::printf("\n");
    }
  }
  std::printf("%.1f min simulated in %.1f s wall (%.0fx real time)\n", sim_s / 60, wall_s, wall_s > 0 ? sim_s / wall_s : 0.0);
}

}  // namespace platehand::tools
