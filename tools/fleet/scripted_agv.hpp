#pragma once
// A simulated VDA 5050 robot's actions for the fleet's load evaluation and wire tests: each
// pick, drop or run takes `step_s` seconds; a plate id starting "FAIL" fails its pick; a
// stop request ends the running step at once, unfinished. Custody follows the steps: a
// finished pick holds its plate, a finished drop holds none, a run changes nothing. Its
// steps end on a worker thread, through the endpoint it is attached to. Non-RT.
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "drivers/vda5050/agv_endpoint.hpp"

namespace platehand::tools::fleet {

class ScriptedActuator : public drivers::vda5050::AgvActuator {
 public:
  explicit ScriptedActuator(double step_s) : step_s_(step_s) {}
  ~ScriptedActuator() override { join(); }
  ScriptedActuator(const ScriptedActuator&) = delete;
  ScriptedActuator& operator=(const ScriptedActuator&) = delete;

  void attach(drivers::vda5050::AgvEndpoint* endpoint) { endpoint_ = endpoint; }  // before the first step
  void start(const drivers::vda5050::AgvStep& step) override;
  void stop_running() override;
  void join();  // the running step's end delivered

 private:
  double step_s_;
  drivers::vda5050::AgvEndpoint* endpoint_ = nullptr;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::optional<std::string> held_;
  std::thread worker_;
};

}  // namespace platehand::tools::fleet
