#pragma once
// The tables `eval schedule` and `experiment throughput` share: their reports' "batches"
// (each with plates, dispatch and sequential makespans and plates/h, the bound, what binds
// it and the ratios) as a markdown table, a terminal table and the Gantt charts' links.
// Non-RT (tools).
#include <cstdio>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "fsm/scheduler/schedule.hpp"

namespace platehand::tools {

// One batch size's entry: both policies' figures, the bound and the ratios.
inline nlohmann::json batch_comparison_json(int plates, nlohmann::json dispatch, nlohmann::json sequential,
                                            const fsm::scheduler::LowerBound& bound, double dispatch_s, double sequential_s) {
  return {{"plates", plates},
          {"dispatch", std::move(dispatch)},
          {"sequential", std::move(sequential)},
          {"lower_bound_s", bound.makespan_s},
          {"bound_binding", bound.binding},
          {"bound_parts", {{"robot_s", bound.robot_s}, {"critical_path_s", bound.critical_path_s}}},
          {"ratio_to_bound", dispatch_s / bound.makespan_s},
          {"speedup_over_sequential", sequential_s / dispatch_s},
          {"speedup_the_bound_allows", sequential_s / bound.makespan_s}};
}

// `with_placements`: a last column with the placements the referee scored below 1.
inline std::string batch_table_markdown(const nlohmann::json& batches, bool with_placements) {
  std::ostringstream md;
  md << "| plates | makespan (min) | plates/h | sequential (min) | speedup | the bound allows | bound (min) | binding | ratio |"
     << (with_placements ? " placements below 1 |" : "") << "\n|---|---|---|---|---|---|---|---|---|" << (with_placements ? "---|" : "")
     << "\n";
  for (const auto& b : batches) {
    char row[400];
    std::snprintf(row, sizeof row, "| %d | %.1f | %.2f | %.1f | %.2fx | %.2fx | %.1f | %s | %.3f |", b["plates"].get<int>(),
                  b["dispatch"]["makespan_s"].get<double>() / 60, b["dispatch"]["plates_per_hour"].get<double>(),
                  b["sequential"]["makespan_s"].get<double>() / 60, b["speedup_over_sequential"].get<double>(),
                  b["speedup_the_bound_allows"].get<double>(), b["lower_bound_s"].get<double>() / 60,
                  b["bound_binding"].get<std::string>().c_str(), b["ratio_to_bound"].get<double>());
    md << row;
    if (with_placements)
      md << " " << b["dispatch"]["placements_below_1"].size() + b["sequential"]["placements_below_1"].size() << " |";
    md << "\n";
  }
  return md.str();
}

inline std::string gantt_links_markdown(const nlohmann::json& batches) {
  std::ostringstream md;
  for (const auto& b : batches) md << "[" << b["plates"].get<int>() << " plates](gantt_" << b["plates"].get<int>() << "_dispatch.png) ";
  md << "(and `_sequential.png`).\n";
  return md.str();
}

inline void print_batch_table(const nlohmann::json& batches) {
  std::printf("  %6s %12s %10s %12s %10s %9s %-28s %8s\n", "plates", "makespan", "plates/h", "sequential", "speedup", "bound",
              "binding", "ratio");
  for (const auto& b : batches)
    std::printf("  %6d %10.1f m %10.2f %10.1f m %9.2fx %7.1f m %-28s %8.3f\n", b["plates"].get<int>(),
                b["dispatch"]["makespan_s"].get<double>() / 60, b["dispatch"]["plates_per_hour"].get<double>(),
                b["sequential"]["makespan_s"].get<double>() / 60, b["speedup_over_sequential"].get<double>(),
                b["lower_bound_s"].get<double>() / 60, b["bound_binding"].get<std::string>().c_str(), b["ratio_to_bound"].get<double>());
}

}  // namespace platehand::tools
