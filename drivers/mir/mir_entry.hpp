#pragma once
// MiR's entry in the device table (tools/bringup): the mobile base as `type: mir`.
#include "drivers/driver_entry.hpp"

namespace platehand::drivers::mir {
const DriverEntry& mir_entry();
}
