#pragma once
// The robot configuration: loop, RT set-up, driver choice, simulated cell, touch.
// Loading is non-RT and throws ConfigError naming file, key and reason.
#include <cstdint>
#include <string>

#include "config/yaml_reader.hpp"
#include "drivers/sim/sim_params.hpp"
#include "fsm/touch_routine.hpp"
#include "rt/rt_setup.hpp"

namespace platehand::config {

enum class ClockKind : std::uint8_t { kVirtual, kReal };

struct LoopConfig {
  std::int64_t period_ns = 1'000'000;
  ClockKind clock = ClockKind::kVirtual;
  std::int64_t stale_after_ns = 3'000'000;
};

struct DriverConfig {
  std::string arm = "sim";
  std::string gripper = "sim";
};

struct TouchConfig {
  fsm::TouchParams params;
  double approach_speed_mps = 0.010;
  double max_travel_m = 0.020;
  double standoff_m = 0.008;
  double retract_m = 0.015;
};

struct RobotConfig {
  std::string source;  // file name or "<built-in>"
  LoopConfig loop;
  rt::RtSetupOptions rt;
  DriverConfig drivers;
  drivers::sim::SimCellParams sim;
  TouchConfig touch;
};

RobotConfig load_robot_config(const std::string& path);
RobotConfig load_robot_config_text(const std::string& text, const std::string& label);
RobotConfig default_robot_config();
const std::string& default_robot_yaml();  // the built-in file's text

// Shared pose syntax: {xyz_mm: [x, y, z], rpy_deg: [roll, pitch, yaw]} -> metres/radians.
Eigen::Isometry3d read_pose(const YamlReader& node, const std::string& key);

}  // namespace platehand::config
