#pragma once
// The robot as a VDA 5050 AGV on an MQTT broker (Eclipse Paho C++): subscribes to its order
// and instantActions topics, runs each message through the order state machine
// (agv_order_fsm.hpp) on one worker thread, hands the picks and drops it asks for to an
// actuator (the station executor, in serve), and publishes state on every change and at
// least every `state_interval_s`. Connection is ONLINE (retained, QoS 1) once connected,
// CONNECTIONBROKEN as the broker's last will, OFFLINE on an orderly shutdown. Non-RT.
//
// Links (mqtt_client.hpp): on every (re)connect the subscriptions are made again and
// ONLINE, the factsheet and the state are resent.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/vda5050/agv_order_fsm.hpp"
#include "drivers/vda5050/mqtt_client.hpp"

namespace platehand::drivers::vda5050 {

struct AgvIdentity {
  std::string interface_name = "uagv";
  std::string manufacturer;
  std::string serial_number;
};

// What runs the picks and drops. Both calls return at once; the step's end comes back
// through AgvEndpoint::step_ended (any thread).
class AgvActuator {
 public:
  virtual ~AgvActuator() = default;
  virtual void start(const AgvStep& step) = 0;
  virtual void stop_running() = 0;  // stop the running step safely (cancelOrder)
};

// The robot's own facts for the state message, read on each publish.
struct AgvSnapshot {
  std::optional<AgvPosition> position;
  std::optional<Velocity> velocity;
  BatteryState battery;
  bool driving = false;
  SafetyState safety;
  OperatingMode operating_mode = OperatingMode::kAutomatic;
};
using SnapshotFn = std::function<AgvSnapshot()>;

struct AgvLinkHealth {
  MqttHealth link;
  std::uint64_t malformed = 0;  // orders and instant actions that did not decode, or were not ours
};

class AgvEndpoint {
 public:
  // Throws std::invalid_argument naming the field (broker_uri's scheme, a topic level, a
  // TLS file that does not exist). `link.client_id` "" is "<manufacturer>-<serialNumber>".
  AgvEndpoint(MqttLinkConfig link, AgvIdentity identity, AgvCapabilities capabilities, FactsheetInfo factsheet,
              AgvActuator& actuator, SnapshotFn snapshot, double state_interval_s = kStateIntervalMaxS);
  ~AgvEndpoint();  // shutdown()
  AgvEndpoint(const AgvEndpoint&) = delete;
  AgvEndpoint& operator=(const AgvEndpoint&) = delete;

  void start();
  // Orderly end: OFFLINE (retained), disconnect, threads joined. Idempotent.
  void shutdown();

  void step_ended(StepEnded result);
  void fault_cleared();
  void publish_state_now();  // the robot's own facts changed (position, driving, e-stop)

  AgvLinkHealth health() const;
  AgvOrderState order_state() const;
  std::string topic(Topic t) const;

 private:
  using Work = std::function<void()>;
  void post(Work work);
  void worker_loop();
  void on_connected();  // worker thread
  void on_message(const std::string& topic, const std::string& payload);  // worker thread
  void apply(const AgvEvent& event);  // worker thread
  void publish(Topic t, const nlohmann::json& body);
  void publish_state();      // worker thread
  void publish_factsheet();  // worker thread
  Header next_header(Topic t);

  AgvIdentity identity_;
  AgvCapabilities capabilities_;
  FactsheetInfo factsheet_;
  AgvActuator& actuator_;
  SnapshotFn snapshot_;
  double state_interval_s_;
  std::unique_ptr<MqttClient> client_;

  mutable std::mutex mutex_;  // order_state_, malformed_, header ids, the work queue
  std::condition_variable wake_;
  std::deque<Work> work_;
  AgvOrderState order_state_;
  std::uint64_t malformed_ = 0;
  std::map<Topic, std::uint32_t> header_ids_;
  std::chrono::steady_clock::time_point last_state_attempt_ = std::chrono::steady_clock::now();
  std::atomic<bool> running_{false};
  std::thread worker_;
};

}  // namespace platehand::drivers::vda5050
