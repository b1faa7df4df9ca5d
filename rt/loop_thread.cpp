#include "rt/loop_thread.hpp"

#include <cstdio>

#include <chrono>
#include <stdexcept>

#include "rt/invariant.hpp"

namespace platehand::rt {

namespace {
// Waiting between grants or for a park: spin briefly, then yield, then sleep. Only the
// virtual-clock thread (not SCHED_FIFO) and the non-RT side ever wait like this.
class Backoff {
 public:
  void pause() noexcept {
    ++n_;
    if (n_ < 64) return;
    if (n_ < 256) {
      std::this_thread::yield();
      return;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }

 private:
  int n_ = 0;
};
}  // namespace

RtLoopThread::RtLoopThread(Clock& clock, std::int64_t period_ns, LockstepParticipant& participant,
                           const RtSetupOptions& rt)
    : clock_(clock), loop_(clock, period_ns), participant_(participant), rt_options_(rt) {}

RtLoopThread::~RtLoopThread() {
  if (!stop()) thread_.join();  // a stuck participant call: wait, never leave the thread running on freed memory
}

void RtLoopThread::start() {
  if (thread_.joinable()) return;
  stop_.store(false, std::memory_order_release);
  started_.store(0, std::memory_order_release);
  thread_ = std::thread([this] { thread_main(); });
  Backoff wait;
  while (started_.load(std::memory_order_acquire) == 0) wait.pause();
  if (started_.load(std::memory_order_acquire) < 0) {
    thread_.join();
    throw std::runtime_error("RT thread set-up failed: " + setup_error_);
  }
}

bool RtLoopThread::stop() {
  if (!thread_.joinable()) return true;
  stop_.store(true, std::memory_order_release);
  if (stalled_.load(std::memory_order_acquire)) {
    // A participant call blocked: give it a moment; if it is still inside, say so rather
    // than hang here on a join that may never return.
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (running() && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (running()) return false;
  }
  thread_.join();
  stats_seen_ = loop_.stats();  // the thread has ended: its stats are ours now
  return true;
}

void RtLoopThread::thread_main() noexcept {
  if (!clock_.is_virtual()) {
    try {
      setup_report_ = configure_realtime_thread(rt_options_);
    } catch (const std::exception& e) {
      setup_error_ = e.what();
      started_.store(-1, std::memory_order_release);
      return;
    }
  }
  running_.store(true, std::memory_order_release);
  started_.store(1, std::memory_order_release);
  if (clock_.is_virtual()) run_lockstep();
  else run_real();
  stats_out_.write_from_rt(loop_.stats());
  running_.store(false, std::memory_order_release);
}

void RtLoopThread::cycle_once() noexcept {
  if (loop_.run_one_cycle(participant_) != hal::ReturnType::kOk) failed_cycles_.fetch_add(1, std::memory_order_acq_rel);
  const std::uint64_t n = heartbeat_.fetch_add(1, std::memory_order_acq_rel) + 1;
  if (n % kStatsEveryCycles == 0) stats_out_.write_from_rt(loop_.stats());
}

void RtLoopThread::run_real() noexcept {
  while (!stop_.load(std::memory_order_acquire)) cycle_once();
}

void RtLoopThread::run_lockstep() noexcept {
  std::uint64_t parked = parked_seq_.load(std::memory_order_acquire);
  Backoff idle;
  while (!stop_.load(std::memory_order_acquire)) {
    const std::uint64_t seq = grant_seq_.load(std::memory_order_acquire);
    if (seq == parked) {
      idle.pause();
      continue;
    }
    idle = Backoff();
    const std::int64_t until = grant_until_ns_.load(std::memory_order_acquire);
    const std::uint32_t wanted = grant_stop_events_.load(std::memory_order_acquire);
    std::uint32_t raised = 0;
    while (!stop_.load(std::memory_order_relaxed) && loop_.next_deadline_ns() <= until) {
      cycle_once();
      const std::uint32_t e = participant_.last_cycle_events();
      raised |= e;
      if (e & wanted) break;
    }
    grant_events_.store(raised, std::memory_order_release);
    parked = seq;
    parked_seq_.store(seq, std::memory_order_release);
  }
}

std::uint32_t RtLoopThread::advance_virtual(std::int64_t until_ns, std::uint32_t stop_events) {
  PLATEHAND_DEMAND_WHY(clock_.is_virtual(), "advance_virtual needs the virtual clock");
  PLATEHAND_DEMAND_WHY(running(), "advance_virtual before the RT thread started");
  grant_until_ns_.store(until_ns, std::memory_order_release);
  grant_stop_events_.store(stop_events, std::memory_order_release);
  const std::uint64_t seq = grant_seq_.fetch_add(1, std::memory_order_acq_rel) + 1;
  Backoff wait;
  std::uint64_t last_heartbeat = heartbeat();
  auto last_progress = std::chrono::steady_clock::now();
  while (parked_seq_.load(std::memory_order_acquire) != seq) {
    if (!running()) return 0;
    wait.pause();
    const std::uint64_t beat = heartbeat();
    const auto now = std::chrono::steady_clock::now();
    if (beat != last_heartbeat) {
      last_heartbeat = beat;
      last_progress = now;
    } else if (now - last_progress > progress_timeout_) {
      char what[200];
      std::snprintf(what, sizeof what,
                    "the RT loop stopped advancing: no cycle for %.1f s of wall time at loop time %.3f s "
                    "(a driver's read() or write() blocked?)",
                    std::chrono::duration<double>(progress_timeout_).count(), static_cast<double>(clock_.now_ns()) * 1e-9);
      stalled_.store(true, std::memory_order_release);
      throw LoopStalled(what);
    }
  }
  return grant_events_.load(std::memory_order_acquire);
}

CycleStats RtLoopThread::stats_snapshot() {
  CycleStats latest;
  if (stats_out_.read_from_non_rt(latest)) stats_seen_ = latest;
  return stats_seen_;
}

CycleStatsSummary RtLoopThread::stats_summary() {
  CycleStats latest;
  if (stats_out_.read_from_non_rt(latest)) stats_seen_ = latest;
  return stats_seen_.summary();
}

}  // namespace platehand::rt
