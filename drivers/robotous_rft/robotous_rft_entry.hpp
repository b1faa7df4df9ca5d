#pragma once
// Robotous RFT's entry in the device table (tools/bringup): R1's wrist force/torque
// sensor as `type: robotous_rft` (CAN).
#include "drivers/driver_entry.hpp"

namespace platehand::drivers::robotous_rft {
const DriverEntry& robotous_rft_entry();
}
