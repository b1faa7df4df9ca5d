#pragma once
// HilWorld's device ends, shared by the world (hil_world.cpp) and the robot.yaml writer
// (hil_robot_yaml.cpp). Private to drivers/sim/hil.
#include <memory>

#include "drivers/sim/device_ends/cia402_drive.hpp"
#include "drivers/sim/device_ends/egm_robot.hpp"
#include "drivers/sim/device_ends/instrument_server.hpp"
#include "drivers/sim/device_ends/mir_device.hpp"
#include "drivers/sim/device_ends/mjpeg_server.hpp"
#include "drivers/sim/device_ends/onrobot_device.hpp"
#include "drivers/sim/device_ends/rft_device.hpp"
#include "drivers/sim/hil/hil_world.hpp"
#include "drivers/sim/in_process/sim_lab_drivers.hpp"

namespace platehand::drivers::sim {

struct HilWorld::Devices {
  std::unique_ptr<drivers::sim::SimEgmRobot> egm_r1, egm_r2;
  std::unique_ptr<drivers::sim::SimRftDevice> rft;
  std::unique_ptr<drivers::sim::SimOnRobotComputeBox> r1_box, r2_box;  // r2_box: sim.hil.r2_gripper onrobot
  std::unique_ptr<drivers::sim::SimCia402Drive> r2_drive;                 // ... or canopen_402
  std::unique_ptr<drivers::sim::SimMobileBase> base;
  std::unique_ptr<drivers::sim::SimMir> mir;
  std::unique_ptr<drivers::sim::SimInstrumentServer> instruments;
  std::unique_ptr<drivers::sim_camera::MjpegServer> camera;
};

}  // namespace platehand::drivers::sim
