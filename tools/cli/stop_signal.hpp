#pragma once
// SIGINT and SIGTERM for the long jobs (run, experiment): the handler only records the
// signal; the executor finishes the motion under way, reaches a safe state and stops,
// and the command reports what it did and exits 128 + the signal (130, 143).
#include <atomic>
#include <csignal>

namespace platehand::tools {

inline std::atomic<int> g_stop_signal{0};

extern "C" inline void platehand_record_stop_signal(int signal_number) {
  g_stop_signal.store(signal_number, std::memory_order_relaxed);  // async-signal-safe: lock-free atomic
}

// Installs the handlers for this scope and restores the previous ones after it.
class StopSignalScope {
 public:
  StopSignalScope() {
    static_assert(std::atomic<int>::is_always_lock_free);
    struct sigaction sa {};
    sa.sa_handler = platehand_record_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignalScope() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignalScope(const StopSignalScope&) = delete;
  StopSignalScope& operator=(const StopSignalScope&) = delete;
  static int received() noexcept { return g_stop_signal.load(std::memory_order_relaxed); }
  static int exit_code() noexcept { return 128 + received(); }

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

}  // namespace platehand::tools
