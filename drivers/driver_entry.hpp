#pragma once
// What a driver folder offers the composition root (tools/bringup/device_table): one
// DriverEntry per folder, with the devices it serves, its config check, its factories,
// its `peer: sim` wiring and its counters as JSON. The table in tools/bringup lists the
// entries explicitly (no static self-registration: a static library drops registrars
// nothing references). Everything here is non-RT: it runs at bring-up and reporting.
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim_peer.hpp"
#include "hal/arm.hpp"
#include "hal/camera.hpp"
#include "hal/force_torque.hpp"
#include "hal/gripper.hpp"
#include "hal/instrument.hpp"
#include "hal/mobile_base.hpp"
#include "rt/clock.hpp"
#include "rt/cycle_stats.hpp"

namespace platehand::drivers {

namespace sim {
class InProcessWorld;  // drivers/sim/in_process: only the simulated world's own entries use it
}

// What the network drivers counted (packets, losses, faults, latencies), for the run's
// report. Read it after the drivers are deactivated: their I/O threads write it.
class DriverReport {
 public:
  void add(const std::string& device, std::function<nlohmann::json()> snapshot) {
    entries_.emplace_back(device, std::move(snapshot));
  }
  nlohmann::json snapshot() const {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [device, f] : entries_) j[device] = f();
    return j;
  }
  bool empty() const noexcept { return entries_.empty(); }

 private:
  std::vector<std::pair<std::string, std::function<nlohmann::json()>>> entries_;
};

// A latency histogram as JSON, in microseconds: count, p50, p99, max.
nlohmann::json latency_us(const rt::LatencyHistogram& histogram);

// Thrown when a driver cannot be brought up (bus missing, device silent): the message
// names the device and the cause. The CLI maps it to exit code 3.
class DeviceBringUpError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Configure and activate; a failed step throws DeviceBringUpError naming `label` and the
// component's own reason (LifecycleComponent::last_error()).
void bring_up(hal::LifecycleComponent& component, const std::string& label);

// Everything a factory may draw on. `world` and `sim_peers` are null when this process
// has no simulated world (drivers.instruments: hil): a simulated device then is refused.
struct BringUpContext {
  const config::RobotConfig& robot;
  const config::LabConfig* lab = nullptr;  // the stations (MiR) and instruments; null for a lab-less tool
  const rt::Clock& clock;
  DriverReport* report = nullptr;          // where counters go; null: not reported
  SimPeerFactory* sim_peers = nullptr;     // the simulated ends of real drivers' wires (peer: sim)
  sim::InProcessWorld* world = nullptr;    // the simulated world itself (type: sim)
  std::uint64_t seed = 0;                  // for simulated devices that draw noise of their own
};

// The config file's folder, for params naming files relative to it ("" for the built-in one).
std::string config_dir(const config::DeviceDriverConfig& d);

// A simulated peer is asked for, and this process has none to give.
SimPeerFactory& need_sim_peers(const BringUpContext& context, const std::string& label);

struct DriverEntry {
  std::vector<std::string> types;              // `drivers.<device>.type` values it answers to
  std::vector<config::DriverDevice> devices;   // the devices it can drive
  // Parses the params and this driver's rules about the rest of the config without
  // opening anything; a ConfigError names the key.
  void (*check)(const config::DeviceDriverConfig& d, config::DriverDevice device, const config::RobotConfig& robot) = nullptr;
  // The factories, one per HAL interface it serves (null where it serves none); each
  // returns the device configured and activated, or throws DeviceBringUpError.
  std::unique_ptr<hal::ArmInterface> (*make_arm)(const config::DeviceDriverConfig&, config::DriverDevice,
                                                 const BringUpContext&) = nullptr;
  std::unique_ptr<hal::ForceTorqueInterface> (*make_force_torque)(const config::DeviceDriverConfig&, config::DriverDevice,
                                                                  const BringUpContext&) = nullptr;
  std::unique_ptr<hal::GripperInterface> (*make_gripper)(const config::DeviceDriverConfig&, config::DriverDevice,
                                                         const BringUpContext&) = nullptr;
  std::unique_ptr<hal::CameraInterface> (*make_camera)(const config::DeviceDriverConfig&, const BringUpContext&) = nullptr;
  std::unique_ptr<hal::MobileBaseInterface> (*make_base)(const config::DeviceDriverConfig&, const BringUpContext&) = nullptr;
  std::unique_ptr<hal::InstrumentInterface> (*make_instrument)(const config::DeviceDriverConfig&, const config::InstrumentConfig&,
                                                               const BringUpContext&) = nullptr;
  // How old a sample may be before the stream counts as stale, when the driver has its
  // own limit (null: the loop's).
  std::int64_t (*stale_after_ns)(const config::DeviceDriverConfig&, config::DriverDevice) = nullptr;
  // Whether a frame source with no peer (a camera): the peer rules do not apply to it.
  bool frame_source = false;

  bool serves(config::DriverDevice device) const noexcept;
  bool answers_to(const std::string& type) const noexcept;
};

}  // namespace platehand::drivers
