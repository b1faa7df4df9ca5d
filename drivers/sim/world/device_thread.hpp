#pragma once
// The simulated world's own thread. With a simulated peer on the real clock (a device
// side in this process answering a real driver over its wire), the world's work (the
// cell's integration, the device sides' protobuf, sockets and Modbus) runs here, never
// in the controller's RT read(): the RT thread then does with a simulated peer exactly
// what it does with a real one, its drivers' read() and write() only. The in-process sim
// drivers of such a composition step the cell here too (one thread owns the cell) and
// meet the RT thread through wait-free hand-offs.
//
// Non-RT throughout. Steps run every period, in the order they were added; a step may be
// added while the thread runs (it runs from the next tick).
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "rt/clock.hpp"

namespace platehand::drivers::sim {

class SimDeviceThread {
 public:
  using Step = std::function<void(std::int64_t now_ns)>;
  SimDeviceThread(const rt::Clock& clock, std::int64_t period_ns);
  ~SimDeviceThread();  // stops
  SimDeviceThread(const SimDeviceThread&) = delete;
  SimDeviceThread& operator=(const SimDeviceThread&) = delete;

  void add(Step step);
  // Ends the thread after its current tick; the steps' owners may go after this returns.
  void stop();
  std::uint64_t ticks() const noexcept { return ticks_.load(std::memory_order_relaxed); }
  // Ticks that began a whole period late (a loaded machine): the world fell behind.
  std::uint64_t late_ticks() const noexcept { return late_ticks_.load(std::memory_order_relaxed); }

 private:
  void run();
  const rt::Clock& clock_;
  std::int64_t period_ns_;
  std::mutex mutex_;  // the step list: the world's thread and the composition's
  std::vector<Step> steps_;
  std::atomic<bool> running_{true};
  std::atomic<std::uint64_t> ticks_{0}, late_ticks_{0};
  std::thread thread_;
};

}  // namespace platehand::drivers::sim
