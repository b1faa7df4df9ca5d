#pragma once
// OnRobot's entry in the device table (tools/bringup): R1's tool gripper and R2's plate
// gripper as `type: onrobot` (RG2 or 2FG7 behind a Compute Box, Modbus TCP).
#include "drivers/driver_entry.hpp"

namespace platehand::drivers::onrobot {
const DriverEntry& onrobot_entry();
}
