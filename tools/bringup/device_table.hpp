#pragma once
// The composition root for devices, PX4 board-config style: one explicit table of the
// driver entries (drivers/<x>/<x>_entry.hpp) this binary carries. It maps
// `drivers.<device>.type` to an entry, runs each entry's own config check and the rules
// that span devices, and builds each device through its entry. Non-RT.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/driver_entry.hpp"

namespace platehand::bringup {

using drivers::BringUpContext;
using drivers::DeviceBringUpError;
using drivers::DriverReport;

// Every entry, in the order they are tried.
const std::vector<const drivers::DriverEntry*>& device_table();

// The entry driving `device` as robot.yaml chooses; a ConfigError naming
// drivers.<device>.type when no entry answers to that type for that device.
const drivers::DriverEntry& entry_for(const config::RobotConfig& config, config::DriverDevice device);

// Types accepted for a device, for messages and docs ("sim, abb_egm").
std::string driver_types_for(config::DriverDevice device);

// Parses every device's params without opening anything, and checks the rules between
// devices (a real arm carries real parts; a remote world leaves nothing simulated here);
// a ConfigError names the key.
void check_driver_config(const config::RobotConfig& config);

// Loads robot.yaml (or the built-in one for an empty path), checks its drivers and the
// sim: block, and resolves the calibration files it names.
config::RobotConfig load_robot_config_checked(const std::string& path);

// True when the world is another process's (`platehand hil`): drivers.instruments is hil.
bool world_is_remote(const config::RobotConfig& config);

// Whether the simulated devices run on the world's own thread (drivers::sim::SimDeviceThread):
// on the real clock with a simulated peer (`peer: sim`) for an arm, the F/T sensor or a
// gripper. Then no device side runs in the RT read().
bool needs_world_thread(const config::RobotConfig& config);

// How old an arm sample may be before the stream counts as stale: the largest of the
// arms' own limits (EGM's `stale_after_ms`) and the loop's.
std::int64_t arm_stale_after_ns(const config::RobotConfig& config);
// The same for R1's F/T sensor: a bus sensor's own `stale_after_ms`, else the loop's.
std::int64_t force_torque_stale_after_ns(const config::RobotConfig& config);

// Each device through its entry, configured and activated (DeviceBringUpError if not).
std::unique_ptr<hal::ArmInterface> make_arm(config::DriverDevice arm, const BringUpContext& context);
std::unique_ptr<hal::ForceTorqueInterface> make_r1_force_torque(const BringUpContext& context);
std::unique_ptr<hal::GripperInterface> make_gripper(config::DriverDevice gripper, const BringUpContext& context);
std::unique_ptr<hal::CameraInterface> make_camera(const BringUpContext& context);
std::unique_ptr<hal::MobileBaseInterface> make_base(const BringUpContext& context);
std::unique_ptr<hal::InstrumentInterface> make_instrument(const config::InstrumentConfig& instrument, const BringUpContext& context);

}  // namespace platehand::bringup
