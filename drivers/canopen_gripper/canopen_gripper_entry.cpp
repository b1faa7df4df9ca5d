#include "drivers/canopen_gripper/canopen_gripper_entry.hpp"

#include "drivers/canopen_gripper/gripper_driver.hpp"
#include "drivers/canopen_gripper/gripper_params.hpp"

namespace platehand::drivers::canopen {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;

nlohmann::json counters_json(const GripperDriver& d) {
  const auto& c = d.counters();
  return {{"type", "canopen_402"},
          {"tpdos", c.tpdos},
          {"bad_pdos", c.bad_pdos},
          {"heartbeats", c.heartbeats},
          {"heartbeat_timeouts", c.heartbeat_timeouts},
          {"heartbeats_resumed", c.heartbeats_resumed},
          {"emcy", c.emcy},
          {"set_points", c.set_points},
          {"send_failures", c.send_failures},
          {"rejected_commands", c.rejected_commands},
          {"drains_cut_short", c.drains_cut_short}};
}

void check(const DeviceDriverConfig& d, DriverDevice, const config::RobotConfig&) { (void)parse_gripper_params(d.params_reader()); }

std::unique_ptr<hal::GripperInterface> make_gripper(const DeviceDriverConfig& d, DriverDevice device, const BringUpContext& ctx) {
  const GripperParams params = parse_gripper_params(d.params_reader());
  auto driver = std::make_unique<GripperDriver>(params, ctx.clock);
  GripperDriver* raw = driver.get();
  std::unique_ptr<hal::GripperInterface> out;
  if (d.peer == config::PeerKind::kSim) {
    std::unique_ptr<SimPeer> drive;
    try {
      drive = need_sim_peers(ctx, "r2_gripper (canopen_402, peer: sim)").cia402_gripper(params);
    } catch (const std::runtime_error& e) {
      throw DeviceBringUpError(d.path + ": the simulated peer could not open its bus: " + e.what());
    }
    out = std::make_unique<GripperWithSimPeer<GripperDriver>>(std::move(driver), std::move(drive), ctx.clock);
  } else {
    out = std::move(driver);
  }
  bring_up(*out, std::string(config::to_string(device)) + " (canopen_402 on " + params.bus + ")");
  if (ctx.report) ctx.report->add(config::to_string(device), [raw] { return counters_json(*raw); });
  return out;
}

}  // namespace

const DriverEntry& canopen_gripper_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"canopen_402"};
    e.devices = {DriverDevice::kR2Gripper};
    e.check = &check;
    e.make_gripper = &make_gripper;
    return e;
  }();
  return entry;
}

}  // namespace platehand::drivers::canopen
