// A VDA 5050 AGV on a broker for the wire test (mqtt_peer_test.py): the real endpoint and
// order state machine, with a scripted actuator in place of the station executor. Each
// pick, drop or run takes STEP_S seconds; a plate id starting "FAIL" fails its pick; a stop
// request ends the running step at once, unfinished. Custody follows: a finished pick
// holds its plate, a finished drop holds none, a run changes nothing. SIGTERM or SIGINT: orderly OFFLINE.
//
// usage: agv_wire_peer BROKER_URI SERIAL_NUMBER [STEP_S] [KEEPALIVE_S] [STATION,STATION,...]
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "drivers/vda5050/agv_endpoint.hpp"

namespace v = platehand::drivers::vda5050;

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

class ScriptedActuator : public v::AgvActuator {
 public:
  explicit ScriptedActuator(double step_s) : step_s_(step_s) {}
  ~ScriptedActuator() override {
    if (worker_.joinable()) worker_.join();
  }
  void attach(v::AgvEndpoint* endpoint) { endpoint_ = endpoint; }
  void start(const v::AgvStep& step) override {
    if (worker_.joinable()) worker_.join();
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
        end.detail = "placement 1";
        if (step.kind == v::StepKind::kPick) held_ = step.load_id;
        if (step.kind == v::StepKind::kDrop) held_.reset();
        if (step.kind == v::StepKind::kRun) end.detail = "ran";
      }
      end.load_held = held_;
      lock.unlock();
      endpoint_->step_ended(end);
    });
  }
  void join() {
    if (worker_.joinable()) worker_.join();
  }
  void stop_running() override {
    std::lock_guard lock(mutex_);
    stop_ = true;
    cv_.notify_all();
  }

 private:
  double step_s_;
  v::AgvEndpoint* endpoint_ = nullptr;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::optional<std::string> held_;
  std::thread worker_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s BROKER_URI SERIAL_NUMBER [STEP_S] [KEEPALIVE_S] [STATION,STATION,...]\n", argv[0]);
    return 2;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  const double step_s = argc > 3 ? std::atof(argv[3]) : 0.3;
  v::MqttLinkConfig link;
  link.broker_uri = argv[1];
  link.keepalive_s = argc > 4 ? std::atof(argv[4]) : 2.0;
  link.reconnect_max_s = 2.0;
  v::AgvIdentity id{"uagv", "platehand", argv[2]};
  v::AgvCapabilities caps{{"pipetting", "sealer", "reader", "hotel"}, "R2"};
  if (argc > 5) {
    caps.stations.clear();
    std::string list = argv[5];
    for (std::size_t at = 0; at <= list.size();) {
      const std::size_t comma = std::min(list.find(',', at), list.size());
      caps.stations.push_back(list.substr(at, comma - at));
      at = comma + 1;
    }
  }
  ScriptedActuator actuator(step_s);
  try {
    v::AgvEndpoint endpoint(link, id, caps, v::FactsheetInfo{}, actuator, [] {
      v::AgvSnapshot s;
      s.position = v::AgvPosition{1.0, 0.5, 0.0, "lab", true, 0.9, 0.05};
      s.battery = {80.0, false, 48.0};
      return s;
    }, 5.0);
    actuator.attach(&endpoint);
    endpoint.start();
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    actuator.stop_running();  // its last step_ended reaches a live endpoint
    actuator.join();
    endpoint.shutdown();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "agv_wire_peer: %s\n", e.what());
    return 1;
  }
  return 0;
}
