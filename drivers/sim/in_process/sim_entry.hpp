#pragma once
// The simulated world's entries in the device table (tools/bringup): every device as
// `type: sim`, standing on the in-process world (drivers/sim/in_process/in_process_world).
// The camera's is apart: it renders with OpenCV (platehand_drivers_sim_camera).
#include "drivers/driver_entry.hpp"

namespace platehand::drivers::sim {
class InProcessWorld;
const DriverEntry& sim_entry();
const DriverEntry& sim_camera_entry();  // in platehand_drivers_sim_camera
// `type: sim`'s check: no params, no external peer.
// The world a `type: sim` device stands on; a std::logic_error naming `label` when this
// process has none.
InProcessWorld& need_world(const BringUpContext& context, const std::string& label);
void check_sim_device(const config::DeviceDriverConfig& d, config::DriverDevice device, const config::RobotConfig& robot);
}
