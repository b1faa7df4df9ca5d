#pragma once
// The CiA 402 gripper's entry in the device table (tools/bringup): R2's plate gripper as
// `type: canopen_402` (CANopen).
#include "drivers/driver_entry.hpp"

namespace platehand::drivers::canopen {
const DriverEntry& canopen_gripper_entry();
}
