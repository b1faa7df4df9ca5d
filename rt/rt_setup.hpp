#pragma once
// Real-time thread set-up: mlockall, SCHED_FIFO priority, CPU affinity, stack prefault,
// then the policy is read back to verify it. Non-RT (call once before the loop starts).
#include <cstdint>
#include <string>

namespace platehand::rt {

enum class RtPolicy : std::uint8_t { kEnforce, kBestEffort, kOff };

struct RtSetupOptions {
  RtPolicy policy = RtPolicy::kBestEffort;
  int fifo_priority = 80;      // 1..99
  int cpu = -1;                // -1: leave affinity alone
  std::size_t prefault_stack_bytes = 256 * 1024;
  bool lock_memory = true;
};

struct RtSetupReport {
  bool memory_locked = false;
  bool fifo_set = false;       // verified by reading the policy back
  int fifo_priority = 0;
  bool affinity_set = false;
  std::string failures;        // empty on full success; human-readable otherwise
};

// Applies the options to the calling thread. kEnforce: throws std::runtime_error on any
// failure. kBestEffort: returns the report; the caller prints one warning line if
// report.failures is non-empty. kOff: does nothing.
RtSetupReport configure_realtime_thread(const RtSetupOptions& options);

RtPolicy parse_rt_policy(const std::string& text);  // throws std::invalid_argument
const char* to_string(RtPolicy policy) noexcept;

}  // namespace platehand::rt
