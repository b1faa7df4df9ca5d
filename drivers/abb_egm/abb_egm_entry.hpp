#pragma once
// ABB EGM's entry in the device table (tools/bringup): R1 and R2 as `type: abb_egm`.
#include "drivers/driver_entry.hpp"

namespace platehand::drivers::abb_egm {
const DriverEntry& abb_egm_entry();
}
