#include "tools/fleet/scripted_agv.hpp"

#include <chrono>

namespace platehand::tools::fleet {

namespace v = drivers::vda5050;

void ScriptedActuator::start(const v::AgvStep& step) {
  join();
  {
    std::lock_guard lock(mutex_);
    stop_ = false;
  }
  worker_ = std::thread([this, step] {
    std::unique_lock lock(mutex_);
    const bool stopped = cv_.wait_for(lock, std::chrono::duration<double>(step_s_), [this] { return stop_; });
    v::StepEnded end;
    end.action_id = step.action_id;
    if (stopped) {
      end.ok = false;
      end.detail = "stopped by request";
    } else if (step.kind == v::StepKind::kPick && step.load_id.rfind("FAIL", 0) == 0) {
      end.ok = false;
      end.detail = "no plate found at " + step.node_id;
    } else {
      end.ok = true;
      end.detail = step.kind == v::StepKind::kRun ? "ran" : "placement 1";
      if (step.kind == v::StepKind::kPick) held_ = step.load_id;
      if (step.kind == v::StepKind::kDrop) held_.reset();
    }
    end.load_held = held_;
    lock.unlock();
    if (endpoint_) endpoint_->step_ended(end);
  });
}

void ScriptedActuator::stop_running() {
  std::lock_guard lock(mutex_);
  stop_ = true;
  cv_.notify_all();
}

void ScriptedActuator::join() {
  if (worker_.joinable()) worker_.join();
}

}  // namespace platehand::tools::fleet
