#include "rt/rt_setup.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace platehand::rt {

const char* to_string(RtPolicy policy) noexcept {
  switch (policy) {
    case RtPolicy::kEnforce: return "enforce";
    case RtPolicy::kBestEffort: return "best_effort";
    case RtPolicy::kOff: return "off";
  }
  return "?";
}

RtPolicy parse_rt_policy(const std::string& text) {
  if (text == "enforce") return RtPolicy::kEnforce;
  if (text == "best_effort") return RtPolicy::kBestEffort;
  if (text == "off") return RtPolicy::kOff;
  throw std::invalid_argument("rt policy must be one of enforce, best_effort, off (got '" + text + "')");
}

namespace {
// Touch each page of a stack-allocated block so later growth does not page-fault.
__attribute__((noinline)) void prefault_stack(std::size_t bytes) {
  constexpr std::size_t kMax = 8 * 1024 * 1024;
  if (bytes > kMax) bytes = kMax;
  volatile unsigned char* block = static_cast<volatile unsigned char*>(__builtin_alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) block[i] = 0;
}
void append(std::string& s, const std::string& what) {
  if (!s.empty()) s += "; ";
  s += what;
}
}  // namespace

RtSetupReport configure_realtime_thread(const RtSetupOptions& options) {
  RtSetupReport report;
  if (options.policy == RtPolicy::kOff) return report;
  if (options.fifo_priority < 1 || options.fifo_priority > 99)
    throw std::invalid_argument("rt.priority must be in 1..99, got " + std::to_string(options.fifo_priority));

  if (options.cpu >= CPU_SETSIZE)
    throw std::invalid_argument("rt.cpu must be below " + std::to_string(CPU_SETSIZE) + ", got " + std::to_string(options.cpu));
  if (options.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      report.memory_locked = true;
    } else {
      append(report.failures, std::string("mlockall: ") + std::strerror(errno));
    }
  }
  sched_param param{};
  param.sched_priority = options.fifo_priority;
  if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param); rc != 0) {
    append(report.failures, std::string("SCHED_FIFO priority ") + std::to_string(options.fifo_priority) + ": " +
                                std::strerror(rc));
  } else {
    int policy = 0;
    sched_param readback{};
    pthread_getschedparam(pthread_self(), &policy, &readback);
    if (policy == SCHED_FIFO && readback.sched_priority == options.fifo_priority) {
      report.fifo_set = true;
      report.fifo_priority = readback.sched_priority;
    } else {
      append(report.failures, "scheduling policy read back as " + std::to_string(policy) + " priority " +
                                  std::to_string(readback.sched_priority));
    }
  }
  if (options.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(options.cpu, &set);
    if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); rc != 0) {
      append(report.failures, "affinity to CPU " + std::to_string(options.cpu) + ": " + std::strerror(rc));
    } else {
      report.affinity_set = true;
    }
  }
  prefault_stack(options.prefault_stack_bytes);
  if (options.policy == RtPolicy::kEnforce && !report.failures.empty())
    throw std::runtime_error("real-time set-up failed (rt.policy: enforce): " + report.failures);
  return report;
}

}  // namespace platehand::rt
