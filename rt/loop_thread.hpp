#pragma once
// The RT thread: one fixed-rate loop over one participant, from activation to shutdown.
//
// Real clock: the thread applies the rt: settings (SCHED_FIFO, CPU, mlockall, stack
// prefault) and cycles at the period until stop(); nothing the non-RT side does makes
// it wait.
// Virtual clock: the thread advances virtual time in lockstep with the non-RT side.
// The non-RT side grants time (advance_virtual); the thread runs every cycle up to
// that time, or until a cycle raises an event the grant waits for, and parks. Virtual
// time does not move while it is parked, so the world never sees a pause, and the
// same inputs give the same cycles in the same order on any machine.
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <cstdint>
#include <string>
#include <thread>

#include "rt/clock.hpp"
#include "rt/cycle_stats.hpp"
#include "rt/handoff.hpp"
#include "rt/loop.hpp"
#include "rt/rt_setup.hpp"

namespace platehand::rt {

class LockstepParticipant : public CycleParticipant {
 public:
  // RT. Event bits the last cycle raised (a move finished, a touch ended, a fault).
  virtual std::uint32_t last_cycle_events() const noexcept = 0;
};

// Thrown by advance_virtual when the loop ran no cycle for the progress timeout: a
// participant's read()/update()/write() blocked, so virtual time stopped.
class LoopStalled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RtLoopThread {
 public:
  // Non-RT. Throws std::invalid_argument on a bad period.
  RtLoopThread(Clock& clock, std::int64_t period_ns, LockstepParticipant& participant, const RtSetupOptions& rt);
  ~RtLoopThread();
  RtLoopThread(const RtLoopThread&) = delete;
  RtLoopThread& operator=(const RtLoopThread&) = delete;

  // Non-RT. Starts the thread and returns once it runs; under the real clock, after it
  // applied the rt: settings. Throws std::runtime_error if policy enforce failed.
  void start();
  // Non-RT. Ends the loop after its current cycle and joins; true once the thread has
  // ended. Idempotent. After a stall (LoopStalled) it waits at most 1 s for the stuck
  // participant call and returns false if it is still inside it: the thread is never
  // detached, so everything it reaches (the participant, its drivers, the clock) must
  // outlive it. The destructor joins, waiting as long as the call blocks; an owner that
  // cannot wait keeps those objects alive instead (LabSession does).
  bool stop();
  bool abandoned() const noexcept { return thread_.joinable() && stalled_.load(std::memory_order_acquire); }
  bool running() const noexcept { return running_.load(std::memory_order_acquire); }
  bool is_virtual() const noexcept { return clock_.is_virtual(); }
  const RtSetupReport& setup_report() const noexcept { return setup_report_; }  // after start()

  // Non-RT, virtual clock only: run cycles up to `until_ns`, or until one raises any of
  // `stop_events`; returns when the loop has parked, with every event bit raised meanwhile.
  // Throws LoopStalled when no cycle ran for the progress timeout (wall time), naming the
  // virtual time it stopped at, instead of waiting forever.
  std::uint32_t advance_virtual(std::int64_t until_ns, std::uint32_t stop_events);
  // Non-RT. Wall time without a single cycle after which advance_virtual gives up (> 0).
  void set_progress_timeout(std::chrono::nanoseconds timeout) noexcept { progress_timeout_ = timeout; }

  // Non-RT: cycles run so far (the loop's heartbeat).
  std::uint64_t heartbeat() const noexcept { return heartbeat_.load(std::memory_order_acquire); }
  // Non-RT: cycles whose read/update/write returned an error (the participant then holds).
  std::uint64_t failed_cycles() const noexcept { return failed_cycles_.load(std::memory_order_acquire); }
  // Non-RT: the loop's statistics as last published (every kStatsEveryCycles and at stop).
  CycleStatsSummary stats_summary();
  // Non-RT: the statistics with their histograms, as last published (the same reader side
  // as stats_summary: call both from one thread).
  CycleStats stats_snapshot();
  std::int64_t period_ns() const noexcept { return loop_.period_ns(); }
  Clock& clock() noexcept { return clock_; }

  static constexpr std::uint64_t kStatsEveryCycles = 250;

 private:
  void thread_main() noexcept;
  void run_real() noexcept;
  void run_lockstep() noexcept;
  void cycle_once() noexcept;  // RT

  Clock& clock_;
  FixedRateLoop loop_;
  LockstepParticipant& participant_;
  RtSetupOptions rt_options_;
  RtSetupReport setup_report_;
  std::string setup_error_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_{false};
  std::atomic<int> started_{0};  // 0 starting, 1 running, -1 set-up failed
  std::atomic<std::uint64_t> heartbeat_{0};
  std::chrono::nanoseconds progress_timeout_{std::chrono::seconds(10)};
  std::atomic<bool> stalled_{false};
  std::atomic<std::uint64_t> failed_cycles_{0};
  // Lockstep grant: the non-RT side writes until/mask, then bumps grant_seq_; the RT side
  // parks by storing the same number into parked_seq_.
  std::atomic<std::int64_t> grant_until_ns_{0};
  std::atomic<std::uint32_t> grant_stop_events_{0};
  std::atomic<std::uint64_t> grant_seq_{0};
  std::atomic<std::uint64_t> parked_seq_{0};
  std::atomic<std::uint32_t> grant_events_{0};
  StateBuffer<CycleStats> stats_out_;
  CycleStats stats_seen_;  // non-RT copy
};

}  // namespace platehand::rt
