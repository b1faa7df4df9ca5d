#pragma once
// A protocol step's record as JSON: the one shape `run --json` and the service's job API
// share. Non-RT.
#include <nlohmann/json.hpp>

#include "fsm/executor/records.hpp"

namespace platehand::app {

inline nlohmann::json step_json(const fsm::executor::StepRecord& s) {
  nlohmann::json phases = nlohmann::json::object();
  for (const auto& p : s.phases) phases[p.state] = phases.value(p.state, 0.0) + p.seconds;
  nlohmann::json j = {{"station", s.station}, {"instrument", s.instrument}, {"action", config::to_string(s.action)}, {"ok", s.ok},
                      {"outcome", fsm::executor::to_string(s.outcome)}, {"start_s", s.start_s}, {"duration_s", s.duration_s},
                      {"phases_s", phases}, {"recoveries", s.recoveries}};
  if (!s.plate.empty()) j["plate"] = s.plate;
  if (s.position >= 0) j["position"] = s.position;
  if (s.score >= 0) {
    j["score"] = s.score;
    j["released"] = s.released;
    if (s.released) j["plate_offset"] = {{"dx_mm", s.dx_mm}, {"dy_mm", s.dy_mm}, {"dyaw_deg", s.dyaw_deg}};
    if (!s.judgement.empty()) j["judgement"] = s.judgement;
  }
  if (!s.error.empty()) j["error"] = s.error;
  return j;
}

// The inverse of step_json, for a job history read back from the state dir. Fields it
// lacks keep their defaults.
inline fsm::executor::StepRecord step_from_json(const nlohmann::json& j) {
  fsm::executor::StepRecord s;
  if (!j.is_object()) return s;
  s.station = j.value("station", "");
  s.instrument = j.value("instrument", "");
  s.plate = j.value("plate", "");
  s.position = j.contains("position") && j["position"].is_number_integer() ? j["position"].get<int>() : -1;
  (void)config::parse_step_action(j.value("action", ""), s.action);  // unknown text keeps the default
  s.ok = j.value("ok", false);
  (void)fsm::executor::parse_step_outcome(j.value("outcome", ""), s.outcome);
  s.start_s = j.value("start_s", 0.0);
  s.duration_s = j.value("duration_s", 0.0);
  if (j.contains("phases_s") && j["phases_s"].is_object())
    for (const auto& [k, v] : j["phases_s"].items())
      if (v.is_number()) s.phases.push_back({k, v.get<double>()});
  if (j.contains("recoveries") && j["recoveries"].is_array())
    for (const auto& r : j["recoveries"])
      if (r.is_string()) s.recoveries.push_back(r.get<std::string>());
  s.score = j.value("score", -1.0);
  s.released = j.value("released", false);
  if (j.contains("plate_offset") && j["plate_offset"].is_object()) {
    s.dx_mm = j["plate_offset"].value("dx_mm", 0.0);
    s.dy_mm = j["plate_offset"].value("dy_mm", 0.0);
    s.dyaw_deg = j["plate_offset"].value("dyaw_deg", 0.0);
  }
  s.judgement = j.value("judgement", "");
  s.error = j.value("error", "");
  return s;
}

}  // namespace platehand::app
