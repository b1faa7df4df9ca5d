#pragma once
// The composition root for devices: the only code that knows every driver type. It maps
// `drivers.<device>.type` to a driver, has that driver parse its own params, and, for a
// bus driver whose `peer` is `sim`, attaches the simulated world's device side to the
// same bus so the world answers over the real protocol. Non-RT.
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <string>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim/world/sim_cell.hpp"
#include "hal/arm.hpp"
#include "hal/force_torque.hpp"
#include "hal/gripper.hpp"
#include "hal/mobile_base.hpp"
#include "rt/clock.hpp"
#include "rt/cycle_stats.hpp"

namespace platehand::drivers::sim {
class SimDeviceThread;
}

namespace platehand::app {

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

  // For a device whose simulated side runs in this process (peer: sim), the hooks the
  // referee scripts its faults through; empty where there is none.
  struct SimPeerFaults {
    std::function<void()> abort_next_base_mission;                // MiR: the next mission is aborted
    std::function<void(std::int64_t until_ns)> drop_r1_egm_until;  // EGM: R1's controller sends nothing until then
    std::function<void(int ms)> stall_r2_gripper_ms;               // Modbus: R2's Compute Box answers nothing for ms
  };
  SimPeerFaults sim_faults;

 private:
  std::vector<std::pair<std::string, std::function<nlohmann::json()>>> entries_;
};

// A latency histogram as JSON, in microseconds: count, p50, p99, max.
nlohmann::json latency_us(const rt::LatencyHistogram& histogram);

// Types accepted per device, for messages and docs.
std::string driver_types_for(const std::string& device);

// Parses every device's params without opening anything; a ConfigError names the key.
void check_driver_config(const config::RobotConfig& config);

// Loads robot.yaml (or the built-in one for an empty path) and checks its drivers.
config::RobotConfig load_robot_config_checked(const std::string& path);

// Thrown when a driver cannot be brought up (bus missing, device silent): the message
// names the device and the cause. The CLI maps it to exit code 3.
class DeviceBringUpError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// How old an F/T sample may be before the stream counts as stale: a bus sensor's own
// `stale_after_ms`, else the loop's.
std::int64_t force_torque_stale_after_ns(const config::RobotConfig& config);

// How old an arm sample may be before the stream counts as stale: the older of the two
// arm drivers' limits (EGM's `stale_after_ms`, 3 of its 4 ms cycles), else the loop's.
std::int64_t arm_stale_after_ns(const config::RobotConfig& config);

// The make_* functions take the simulated cell (and base) the sim drivers and in-process
// device sides (peer: sim) stand on; nullptr when this process has no world
// (drivers.instruments: hil, where every device is external): asking for a simulated
// device then is a std::logic_error (check_driver_config refuses such a config first).

// True when the world is another process's (`platehand hil`): drivers.instruments is hil.
bool world_is_remote(const config::RobotConfig& config);

// Whether this composition's simulated devices run on the world's own thread
// (drivers::sim::SimDeviceThread): on the real clock with a simulated peer (`peer: sim`)
// for an arm, the F/T sensor or a gripper. Then no device side runs in the RT read().
// The factories below take that thread as `world` (nullptr: each read() steps the world,
// in lockstep, as on the virtual clock).
bool needs_world_thread(const config::RobotConfig& config);

// An arm (R1 or R2), configured and activated. With `type: abb_egm, peer: sim` the
// simulated controller (drivers/sim/egm_robot) answers over loopback UDP from this process.
std::unique_ptr<hal::ArmInterface> make_arm(const config::RobotConfig& config, drivers::sim::SimCell* cell,
                                            drivers::sim::ArmId arm, const rt::Clock& clock, DriverReport* report = nullptr,
                                            drivers::sim::SimDeviceThread* world = nullptr);

// The mobile base when it is not `sim` (nullptr for sim: the caller's simulated base is
// the driver). With `type: mir, peer: sim` the simulated MiR serves the REST API over
// loopback and drives `simulated_base`.
std::unique_ptr<hal::MobileBaseInterface> make_base(const config::RobotConfig& config, const config::LabConfig& lab,
                                                    hal::MobileBaseInterface* simulated_base, const rt::Clock& clock,
                                                    DriverReport* report = nullptr);

// R1's wrist force/torque sensor, configured and activated.
std::unique_ptr<hal::ForceTorqueInterface> make_r1_force_torque(const config::RobotConfig& config,
                                                                drivers::sim::SimCell* cell, const rt::Clock& clock,
                                                                drivers::sim::SimDeviceThread* world = nullptr);
// R1's gripper holding the probe tool, configured and activated.
std::unique_ptr<hal::GripperInterface> make_r1_gripper(const config::RobotConfig& config, drivers::sim::SimCell* cell,
                                                       const rt::Clock& clock, DriverReport* report = nullptr,
                                                       drivers::sim::SimDeviceThread* world = nullptr);
// R2's plate gripper, configured and activated.
std::unique_ptr<hal::GripperInterface> make_r2_gripper(const config::RobotConfig& config, drivers::sim::SimCell* cell,
                                                       const rt::Clock& clock, DriverReport* report = nullptr,
                                                       drivers::sim::SimDeviceThread* world = nullptr);

}  // namespace platehand::app
