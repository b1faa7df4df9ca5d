#include "drivers/robotous_rft/robotous_rft_entry.hpp"

#include "drivers/robotous_rft/rft_driver.hpp"
#include "drivers/robotous_rft/rft_params.hpp"

namespace platehand::drivers::robotous_rft {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;

void check(const DeviceDriverConfig& d, DriverDevice, const config::RobotConfig&) { (void)parse_rft_params(d.params_reader()); }

std::unique_ptr<hal::ForceTorqueInterface> make_force_torque(const DeviceDriverConfig& d, DriverDevice, const BringUpContext& ctx) {
  const RftParams params = parse_rft_params(d.params_reader());
  auto driver = std::make_unique<RftDriver>(params, ctx.clock);
  std::unique_ptr<hal::ForceTorqueInterface> out;
  if (d.peer == config::PeerKind::kSim) {
    std::unique_ptr<SimPeer> sensor;
    try {
      sensor = need_sim_peers(ctx, "r1_ft (robotous_rft, peer: sim)").rft_sensor(params);
    } catch (const std::runtime_error& e) {
      throw DeviceBringUpError(d.path + ": the simulated peer could not open its bus: " + e.what());
    }
    out = std::make_unique<ForceTorqueWithSimPeer<RftDriver>>(std::move(driver), std::move(sensor), ctx.clock);
  } else {
    out = std::move(driver);
  }
  bring_up(*out, "r1_ft (robotous_rft on " + params.bus + ")");
  return out;
}

std::int64_t stale_after_ns(const DeviceDriverConfig& d, DriverDevice) {
  return static_cast<std::int64_t>(parse_rft_params(d.params_reader()).stale_after_ms * 1e6);
}

}  // namespace

const DriverEntry& robotous_rft_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"robotous_rft"};
    e.devices = {DriverDevice::kR1Ft};
    e.check = &check;
    e.make_force_torque = &make_force_torque;
    e.stale_after_ns = &stale_after_ns;
    return e;
  }();
  return entry;
}

}  // namespace platehand::drivers::robotous_rft
