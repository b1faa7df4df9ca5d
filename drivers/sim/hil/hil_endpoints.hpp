#pragma once
// `platehand hil`'s endpoints: robot.yaml's `sim.hil:` block, where each simulated device
// end listens. Non-RT.
#include <string>

#include "config/robot_config.hpp"

namespace platehand::drivers::sim {

// robot.yaml `sim.hil:` (every key optional). TCP ports 0: the OS picks one (the written
// robot.yaml says which). EGM goes the other way: the robot controller sends to the
// PC's port, so the controller's EGM ports must be known here.
struct HilEndpoints {
  std::string bind_address = "127.0.0.1";      // every server listens here
  std::string controller_address = "127.0.0.1"; // where the controller's EGM drivers listen
  int egm_r1_port = 6510, egm_r2_port = 6511;    // ... and on which UDP ports
  std::string ft_bus = "udp:239.74.163.2:43113"; // R1's RFT: a CAN bus spec (udp: or socketcan:)
  int r1_gripper_port = 0, r2_gripper_port = 0;  // Modbus TCP of each Compute Box
  // R2's gripper: "onrobot" (an RG2 behind a Compute Box, Modbus TCP, as in the study) or
  // "canopen_402" (a CiA 402 drive on ft_bus, node 1, the canopen_402 driver's defaults).
  std::string r2_gripper = "onrobot";
  int camera_port = 0;
  double camera_fps = 15.0;
  int mir_port = 0;
  int instruments_port = 0;
  std::string mir_user = "platehand", mir_password = "platehand";
  // The stale limit the written robot.yaml gives the controller's streams (EGM, RFT).
  // Both processes share this machine's cores, and the world's thread has scheduling gaps
  // (up to 30 ms measured on a 2-core VM) that a robot controller's own computer does not.
  double controller_stale_after_ms = 50.0;
  // The world's truth against the lab file: each instrument stands off its lab-file pose by
  // a seeded draw, uniform within these bounds in x, y and yaw, as a real lab map is only
  // approximate (sim.hil.map_error_mm / map_error_deg; 0 makes the lab file the truth).
  double map_error_mm = 3.0;
  double map_error_deg = 1.0;
};
// Throws config::ConfigError naming the key.
HilEndpoints parse_hil_endpoints(const config::RobotConfig& robot);

}  // namespace platehand::drivers::sim
