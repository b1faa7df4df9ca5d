#pragma once
// The HIL instrument interface's entry in the device table (tools/bringup): the lab's
// instruments as `type: hil`, served by `platehand hil` in another process.
#include "drivers/driver_entry.hpp"

namespace platehand::drivers::hil_instrument {
const DriverEntry& hil_instrument_entry();
}
