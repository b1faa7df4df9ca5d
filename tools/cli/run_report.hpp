#pragma once
// JSON and text reports of protocol runs. Non-RT.
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fsm/station_fsm.hpp"
#include "tools/session/lab_session.hpp"
#include "tools/session/records_json.hpp"

namespace platehand::tools {

using app::step_json;  // one shape for run --json and the service's API

// The RT thread's statistics over the whole session.
struct LoopReport {
  bool real_clock = false;
  double period_ms = 1.0;
  rt::CycleStatsSummary stats;
  std::uint64_t failed_cycles = 0;
  rt::RtSetupReport setup;
};

inline nlohmann::json loop_json(const LoopReport& l) {
  const auto& s = l.stats;
  const double scheduled = static_cast<double>(s.cycles + s.missed_cycles);
  nlohmann::json j = {{"clock", l.real_clock ? "real" : "virtual"},
                      {"period_ms", l.period_ms},
                      {"cycles", s.cycles},
                      {"wakeup_latency_us", {{"p50", s.wakeup_p50_us}, {"p99", s.wakeup_p99_us}, {"max", s.wakeup_max_us}}},
                      {"execution_us", {{"p50", s.exec_p50_us}, {"p99", s.exec_p99_us}, {"max", s.exec_max_us}}},
                      {"overruns", s.overruns},
                      {"missed_cycles", s.missed_cycles},
                      {"missed_fraction", scheduled > 0 ? static_cast<double>(s.missed_cycles) / scheduled : 0.0},
                      {"longest_gap_ms", s.longest_gap_us / 1e3},
                      {"failed_cycles", l.failed_cycles}};
  if (l.real_clock)
    j["rt_setup"] = {{"memory_locked", l.setup.memory_locked}, {"sched_fifo", l.setup.fifo_set},
                     {"priority", l.setup.fifo_priority}, {"cpu_pinned", l.setup.affinity_set},
                     {"failures", l.setup.failures}};
  return j;
}

inline void print_loop_summary(const LoopReport& l) {
  const auto& s = l.stats;
  std::printf("RT loop (%s clock, %.2f ms): %llu cycles, wake-up p50 %.0f / p99 %.0f / max %.0f us, %llu overruns, "
              "%llu missed, longest gap %.2f ms, %llu failed cycles\n",
              l.real_clock ? "real" : "virtual", l.period_ms, static_cast<unsigned long long>(s.cycles), s.wakeup_p50_us,
              s.wakeup_p99_us, s.wakeup_max_us, static_cast<unsigned long long>(s.overruns),
              static_cast<unsigned long long>(s.missed_cycles), s.longest_gap_us / 1e3,
              static_cast<unsigned long long>(l.failed_cycles));
}

// Over 1% of the periods missed: the figures of this run came from an overloaded machine.
// `longest_gap_ms` < 0: not known.
inline void warn_if_overloaded(const char* who, std::uint64_t cycles, std::uint64_t missed, double longest_gap_ms) {
  const std::uint64_t periods = cycles + missed;
  if (periods == 0 || static_cast<double>(missed) <= 0.01 * static_cast<double>(periods)) return;
  char gap[48] = "";
  if (longest_gap_ms >= 0) std::snprintf(gap, sizeof gap, ", longest gap %.2f ms", longest_gap_ms);
  std::fprintf(stderr,
               "%s: warning: the RT loop missed %llu of %llu periods (%.1f%%%s): this machine was overloaded, and "
               "timing-dependent results (contacts, streams) are not to be trusted\n",
               who, static_cast<unsigned long long>(missed), static_cast<unsigned long long>(periods),
               100.0 * static_cast<double>(missed) / static_cast<double>(periods), gap);
}

// The referee's verdict over a session: every placement it scored below 1, as
// "run R STATION place: score S (why)". Empty when all scored 1 (or nothing was scored).
inline std::vector<std::string> placements_below_one(const std::vector<app::RunRecord>& runs) {
  std::vector<std::string> out;
  for (const auto& r : runs)
    for (const auto& s : r.steps)
      if (s.score >= 0.0 && s.score < 1.0) {
        char score[16];
        std::snprintf(score, sizeof score, "%.1f", s.score);
        out.push_back("run " + std::to_string(r.index + 1) + " " + s.station + " " + config::to_string(s.action) + ": score " + score +
                      (s.judgement.empty() ? "" : " (" + s.judgement + ")"));
      }
  return out;
}

inline nlohmann::json run_report_json(const std::vector<app::RunRecord>& runs, long completed, double sim_s, double wall_s,
                                      fsm::Strategy strategy, std::uint64_t seed) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& r : runs) {
    nlohmann::json steps = nlohmann::json::array(), outcomes = nlohmann::json::array(), recoveries = nlohmann::json::array();
    for (const auto& s : r.steps) {
      steps.push_back(step_json(s));
      if (s.score >= 0) outcomes.push_back({{"station", s.station}, {"score", s.score}, {"outcome", fsm::executor::to_string(s.outcome)}});
      for (const auto& rec : s.recoveries) recoveries.push_back({{"station", s.station}, {"recovery", rec}});
    }
    nlohmann::json j = {{"index", r.index + 1}, {"completed", r.completed}, {"sim_time_s", r.sim_time_s},
                        {"steps", steps}, {"outcomes", outcomes}, {"recoveries", recoveries}};
    if (!r.failure.empty()) j["failure"] = r.failure;
    list.push_back(j);
  }
  long scored = 0;
  for (const auto& r : runs)
    for (const auto& s : r.steps) scored += s.score >= 0.0 ? 1 : 0;
  return {{"runs", list}, {"completed", completed}, {"sim_time_s", sim_s}, {"wall_time_s", wall_s},
          {"speedup", wall_s > 0 ? sim_s / wall_s : 0.0}, {"strategy", fsm::to_string(strategy)}, {"seed", seed},
          {"placements_scored", scored}, {"placements_below_1", placements_below_one(runs)}};
}

// A run's label: completed, FAILED, or interrupted (SIGINT) when a signal stopped it.
inline std::string run_label(const app::RunRecord& r) {
  if (r.completed) return "completed";
  if (r.failure.rfind("interrupted (", 0) == 0) return r.failure.substr(0, r.failure.find(')') + 1);
  return "FAILED";
}

inline void print_run_summary(const std::vector<app::RunRecord>& runs, long completed, long requested, double sim_s,
                              double wall_s) {
  std::printf("%ld of %ld run(s) completed\n", completed, requested);
  for (const auto& r : runs) {
    std::printf("run %d: %s, %.1f min simulated\n", r.index + 1, run_label(r).c_str(), r.sim_time_s / 60);
    for (const auto& s : r.steps) {
      // Columns padded only where something follows, so no line ends in spaces.
      std::string line = "  ";
      char col[96];
      std::snprintf(col, sizeof col, "%-18s %-6s %7.1f s  ", s.station.c_str(), config::to_string(s.action), s.duration_s);
      line += col;
      const std::string outcome =
          s.outcome == fsm::executor::StepOutcome::kNone ? (s.ok ? "ok" : "failed") : fsm::executor::to_string(s.outcome);
      std::snprintf(col, sizeof col, "%-18s", outcome.c_str());
      line += col;
      if (s.score >= 0) {
        std::snprintf(col, sizeof col, " score %.1f (%+.2f, %+.2f mm, %+.2f deg)", s.score, s.dx_mm, s.dy_mm, s.dyaw_deg);
        line += col;
      }
      if (!s.recoveries.empty()) {
        line += "  recoveries:";
        for (const auto& x : s.recoveries) line += " " + x;
      }
      if (!s.error.empty()) line += "  [" + s.error + "]";
      if (!s.judgement.empty()) line += "  referee: " + s.judgement;
      while (!line.empty() && line.back() == ' ') line.pop_back();
      std::printf("%s\n", line.c_str());
    }
  }
  const std::vector<std::string> below = placements_below_one(runs);
  if (!below.empty()) {
    std::printf("referee: %zu placement(s) scored below 1\n", below.size());
    for (const auto& b : below) std::printf("  %s\n", b.c_str());
  }
  std::printf("%.1f min simulated in %.1f s wall (%.0fx real time)\n", sim_s / 60, wall_s, wall_s > 0 ? sim_s / wall_s : 0.0);
}

}  // namespace platehand::tools
