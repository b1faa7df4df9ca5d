#pragma once
// A protocol step's record as JSON: the one shape `run --json` and the service's job API
// share. Non-RT.
#include <nlohmann/json.hpp>

#include "fsm/executor/records.hpp"

namespace platehand::app {

inline nlohmann::json step_json(const fsm::executor::StepRecord& s) {
  nlohmann::json phases = nlohmann::json::object();
  for (const auto& p : s.phases) phases[p.state] = phases.value(p.state, 0.0) + p.seconds;
  nlohmann::json j = {{"station", s.station}, {"instrument", s.instrument}, {"action", s.action}, {"ok", s.ok},
                      {"outcome", s.outcome}, {"start_s", s.start_s}, {"duration_s", s.duration_s},
                      {"phases_s", phases}, {"recoveries", s.recoveries}};
  if (s.score >= 0) {
    j["score"] = s.score;
    j["released"] = s.released;
    if (s.released) j["plate_offset"] = {{"dx_mm", s.dx_mm}, {"dy_mm", s.dy_mm}, {"dyaw_deg", s.dyaw_deg}};
    if (!s.judgement.empty()) j["judgement"] = s.judgement;
  }
  if (!s.error.empty()) j["error"] = s.error;
  return j;
}

}  // namespace platehand::app
