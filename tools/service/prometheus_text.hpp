#pragma once
// Prometheus text exposition helpers for the service's /metrics. Non-RT.
#include <cstdint>
#include <iomanip>
#include <sstream>
#include <string>

#include "rt/cycle_stats.hpp"

namespace platehand::app {

// Counters are integers: printed as doubles (6 significant digits by default) a count past
// 10^6 would lose its low digits and rate() would go wrong.
inline void counter(std::ostringstream& out, const std::string& name, const std::string& help, std::uint64_t value,
             const std::string& labels = {}) {
  out << "# HELP " << name << " " << help << "\n# TYPE " << name << " counter\n"
      << name << (labels.empty() ? "" : "{" + labels + "}") << " " << value << "\n";
}

inline void histogram_from(std::ostringstream& out, const std::string& name, const std::string& help,
                    const rt::LatencyHistogram& h) {
  out << "# HELP " << name << " " << help << "\n# TYPE " << name << " histogram\n";
  for (const double edge_us : {10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0, 50000.0}) {
    out << name << "_bucket{le=\"" << edge_us * 1e-6 << "\"} "
        << h.count_at_or_below(static_cast<std::int64_t>(edge_us * 1000.0)) << "\n";
  }
  out << name << "_bucket{le=\"+Inf\"} " << h.count() << "\n";
  out << name << "_sum " << std::fixed << std::setprecision(9) << static_cast<double>(h.sum_ns()) * 1e-9
      << std::defaultfloat << std::setprecision(6) << "\n";
  out << name << "_count " << h.count() << "\n";
}


}  // namespace platehand::app
