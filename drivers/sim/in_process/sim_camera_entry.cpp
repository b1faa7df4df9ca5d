#include "drivers/sim/in_process/in_process_world.hpp"
#include "drivers/sim/in_process/sim_camera_driver.hpp"
#include "drivers/sim/in_process/sim_entry.hpp"

namespace platehand::drivers::sim {

namespace {

std::unique_ptr<hal::CameraInterface> make_camera(const config::DeviceDriverConfig&, const BringUpContext& ctx) {
  auto camera = std::make_unique<sim_camera::SimCameraDriver>(need_world(ctx, "camera (sim)").world("camera (sim)"),
                                                               ctx.robot.vision.dictionary, ctx.seed);
  bring_up(*camera, "camera (sim)");
  return camera;
}

}  // namespace

const DriverEntry& sim_camera_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"sim"};
    e.devices = {config::DriverDevice::kCamera};
    e.check = &check_sim_device;
    e.make_camera = &make_camera;
    return e;
  }();
  return entry;
}

}  // namespace platehand::drivers::sim
