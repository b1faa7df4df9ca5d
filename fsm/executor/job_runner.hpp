#pragma once
// Non-RT jobs (vision, pose solving, planning) on a worker thread, between non-RT
// threads only (the RT thread never touches it). The executor hands a job over and keeps
// the loop cycling until the result is ready (see ControllerLink::run_job).
#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <atomic>
#include <mutex>
#include <thread>

namespace platehand::fsm::executor {

class JobRunner {
 public:
  JobRunner();
  ~JobRunner();
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  template <typename F>
  auto submit(F&& f) -> std::future<decltype(f())> {
    using R = decltype(f());
    auto task = std::make_shared<std::packaged_task<R()>>(std::forward<F>(f));
    std::future<R> result = task->get_future();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queue_.emplace_back([task] { (*task)(); });
    }
    cv_.notify_one();
    return result;
  }
  template <typename T>
  static bool ready(const std::future<T>& f) {
    return f.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
  }
  std::uint64_t jobs_run() const noexcept { return jobs_run_.load(); }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;
  bool stopping_ = false;
  std::atomic<std::uint64_t> jobs_run_{0};
  std::thread worker_;
};

}  // namespace platehand::fsm::executor
