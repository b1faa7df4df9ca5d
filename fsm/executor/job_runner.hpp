#pragma once
// Non-RT jobs (vision, pose solving, planning) on a worker thread, between non-RT
// threads only (the RT thread never touches it). The executor hands a job over and keeps
// the loop cycling until the result is ready (see ControllerLink::run_job).
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <thread>

namespace platehand::fsm::executor {

class JobRunner {
 public:
  JobRunner();
  // Waits up to kStuckJobWaitS for the job under way. A job stuck beyond that (a hung
  // vision call) is left to its thread, which owns the queue's state and the job its
  // inputs (jobs capture by value), so nothing it touches is freed under it.
  ~JobRunner();
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;
  static constexpr double kStuckJobWaitS = 2.0;

  template <typename F>
  auto submit(F&& f) -> std::future<decltype(f())> {
    using R = decltype(f());
    auto task = std::make_shared<std::packaged_task<R()>>(std::forward<F>(f));
    std::future<R> result = task->get_future();
    {
      std::lock_guard<std::mutex> lock(state_->mutex);
      state_->queue.emplace_back([task] { (*task)(); });
    }
    state_->cv.notify_one();
    return result;
  }
  template <typename T>
  static bool ready(const std::future<T>& f) {
    return f.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
  }
  std::uint64_t jobs_run() const noexcept { return state_->jobs_run.load(); }
  // The runner's destructor left a stuck worker behind (false otherwise).
  bool left_a_stuck_job() const noexcept { return left_stuck_; }

 private:
  struct State {
    std::mutex mutex;
    std::condition_variable cv;
    std::deque<std::function<void()>> queue;
    bool stopping = false;
    std::atomic<std::uint64_t> jobs_run{0};
    std::atomic<bool> exited{false};
  };
  std::shared_ptr<State> state_ = std::make_shared<State>();
  std::thread worker_;
  bool left_stuck_ = false;
};

}  // namespace platehand::fsm::executor
