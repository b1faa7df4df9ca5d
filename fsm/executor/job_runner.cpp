#include "fsm/executor/job_runner.hpp"

#include <chrono>

namespace platehand::fsm::executor {

JobRunner::JobRunner() {
  // The worker holds its own reference to the state: it may outlive this object.
  worker_ = std::thread([state = state_] {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock<std::mutex> lock(state->mutex);
        state->cv.wait(lock, [&] { return state->stopping || !state->queue.empty(); });
        if (state->stopping) break;  // queued jobs nobody waits for any more are dropped
        job = std::move(state->queue.front());
        state->queue.pop_front();
      }
      job();
      ++state->jobs_run;
    }
    state->exited.store(true);
  });
}

JobRunner::~JobRunner() {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->stopping = true;
    state_->queue.clear();
  }
  state_->cv.notify_all();
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(kStuckJobWaitS);
  while (!state_->exited.load() && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  if (state_->exited.load()) {
    worker_.join();
  } else {
    left_stuck_ = true;
    worker_.detach();  // safe: it owns its state, and its job owns its inputs
  }
}

}  // namespace platehand::fsm::executor
