#pragma once
// `serve --vda5050`: the boot service as a VDA 5050 AGV. The endpoint (drivers/vda5050/
// agv_endpoint.hpp) hands each pick, drop or run to the service as a one-step job, so it runs
// through the station executor with the service's custody checks and journal, exactly as
// an API job does; the job's end, and the custody after it, come back as the step's end.
// cancelOrder aborts the job (the executor finishes the motion under way, parks R1 and
// keeps the plate in R2). A fault or a custody mismatch makes a failure fatal; once the
// operator has cleared it (fault ack, custody resolve) the fleet is told. Non-RT.
#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "drivers/vda5050/agv_endpoint.hpp"
#include "tools/service/lab_service.hpp"

namespace platehand::tools::fleet {

struct ServiceAgvOptions {
  drivers::vda5050::MqttLinkConfig link;
  drivers::vda5050::AgvIdentity identity;
  double state_interval_s = drivers::vda5050::kStateIntervalMaxS;
};

class ServiceAgv : public drivers::vda5050::AgvActuator {
 public:
  using LogFn = std::function<void(const std::string&)>;
  // Throws std::invalid_argument naming a bad link setting.
  ServiceAgv(app::LabService& service, const config::LabConfig& lab, ServiceAgvOptions options, LogFn log);
  ~ServiceAgv() override;  // stop()
  void start();
  void stop();  // OFFLINE, then the watcher joined

  void start(const drivers::vda5050::AgvStep& step) override;
  void stop_running() override;

  nlohmann::json status_json() const;  // for serve's status: the link and the order
  // The state message's own facts: the base's battery and pose as the service last read
  // them from its driver, in the lab file's map frame (kMapId).
  drivers::vda5050::AgvSnapshot snapshot() const;
  static constexpr const char* kMapId = "map";

 private:
  void watch_loop();
  void finish(const drivers::vda5050::AgvStep& step, const nlohmann::json& job);  // watcher thread

  std::string instrument_at(const std::string& station) const;  // "" for no station of the lab

  app::LabService& service_;
  LogFn log_;
  std::map<std::string, std::string> instrument_of_;  // station -> its instrument (custody names instruments)
  std::unique_ptr<drivers::vda5050::AgvEndpoint> endpoint_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::optional<drivers::vda5050::AgvStep> running_step_;
  std::string running_job_;
  std::optional<std::string> held_;  // the plate id R2 holds, by the last pick this link ran
  std::atomic<bool> running_{false};
  std::thread watcher_;
};

}  // namespace platehand::tools::fleet
