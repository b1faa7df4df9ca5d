#pragma once
// CLI flags that set a quantity the config also sets take its bounds from the schema, so
// `probe --speed 150` and `touch.approach_speed_mm_s: 150` are refused alike. Non-RT.
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "config/schema.hpp"
#include "tools/cli/args.hpp"

namespace platehand::tools {

// `flag_per_key_unit`: how many flag units make one unit of the key (µs per ms: 1000).
inline double schema_number(const Args& args, const std::string& flag, double fallback, const char* document,
                            const char* key, double flag_per_key_unit = 1.0) {
  const config::SchemaEntry& e = config::schema_entry(document, key);
  const double inf = std::numeric_limits<double>::infinity();
  const double v = args.number(flag, fallback, -inf, inf);
  if (!e.within(v / flag_per_key_unit)) {
    char bounds[96];
    if (flag_per_key_unit == 1.0)
      std::snprintf(bounds, sizeof bounds, "%s", e.bounds_text().c_str());
    else
      std::snprintf(bounds, sizeof bounds, "%g..%g", e.lower_bound() * flag_per_key_unit, e.upper_bound() * flag_per_key_unit);
    throw UsageError(flag + " must be " + bounds + " (the bounds of " + key + "), got " + args.text(flag, ""));
  }
  return v;
}

inline long schema_integer(const Args& args, const std::string& flag, long fallback, const char* document,
                           const char* key) {
  const config::SchemaEntry& e = config::schema_entry(document, key);
  return args.integer(flag, fallback, static_cast<long>(std::ceil(e.lower_bound())), static_cast<long>(std::floor(e.upper_bound())));
}

}  // namespace platehand::tools
