// libFuzzer: the MiR REST bodies the base driver reads. Each decoder either refuses
// with MirJsonError or returns finite values in their ranges.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "drivers/mir/mir_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers::mir;
  const std::string body(reinterpret_cast<const char*>(data), size);
  try {
    const MirStatus s = decode_status(body);
    if (!std::isfinite(s.x_m) || !std::isfinite(s.y_m) || std::abs(s.orientation_deg) > 720.0) __builtin_trap();
    if (s.battery_percentage < 0.0 || s.battery_percentage > 100.0) __builtin_trap();
  } catch (const MirJsonError&) {
  }
  try {
    (void)decode_missions(body);
  } catch (const MirJsonError&) {
  }
  try {
    if (decode_queued_id(body) < 0) __builtin_trap();
  } catch (const MirJsonError&) {
  }
  try {
    (void)decode_queue_entry(body);
  } catch (const MirJsonError&) {
  }
  return 0;
}
