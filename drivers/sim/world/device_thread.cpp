#include "drivers/sim/world/device_thread.hpp"

#include <chrono>
#include <stdexcept>

namespace platehand::drivers::sim {

SimDeviceThread::SimDeviceThread(const rt::Clock& clock, std::int64_t period_ns) : clock_(clock), period_ns_(period_ns) {
  if (period_ns_ <= 0) throw std::invalid_argument("simulated device thread: the period must be positive");
  thread_ = std::thread([this] { run(); });
}

SimDeviceThread::~SimDeviceThread() { stop(); }

void SimDeviceThread::add(Step step) {
  std::lock_guard<std::mutex> lock(mutex_);
  steps_.push_back(std::move(step));
}

void SimDeviceThread::stop() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

void SimDeviceThread::run() {
  using Steady = std::chrono::steady_clock;
  auto next = Steady::now();
  const auto period = std::chrono::nanoseconds(period_ns_);
  while (running_.load(std::memory_order_relaxed)) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const std::int64_t now = clock_.now_ns();
      for (const Step& s : steps_) s(now);
    }
    ticks_.fetch_add(1, std::memory_order_relaxed);
    next += period;
    const auto t = Steady::now();
    if (t > next + period) {
      late_ticks_.fetch_add(1, std::memory_order_relaxed);
      next = t;  // catch up once, never in a burst
    }
    std::this_thread::sleep_until(next);
  }
}

}  // namespace platehand::drivers::sim
