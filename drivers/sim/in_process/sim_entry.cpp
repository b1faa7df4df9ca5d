#include "drivers/sim/in_process/sim_entry.hpp"

#include "drivers/sim/in_process/in_process_world.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "drivers/sim/in_process/sim_lab_drivers.hpp"

namespace platehand::drivers::sim {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;

std::string label_of(DriverDevice device) { return std::string(config::to_string(device)) + " (sim)"; }

void check(const DeviceDriverConfig& d, DriverDevice, const config::RobotConfig&) {
  if (d.params.size() > 0) d.params_reader().only_keys({});
  if (d.peer != config::PeerKind::kSim) throw config::ConfigError(d.file, d.path + ".peer", "a sim driver has no external peer");
}

// The simulated device, stepped by the world's thread when there is one, and brought up.
template <typename Driver>
std::unique_ptr<Driver> stepped_and_up(std::unique_ptr<Driver> d, InProcessWorld& w, const std::string& label) {
  if (w.thread()) d->step_on(*w.thread());
  bring_up(*d, label);
  return d;
}

std::unique_ptr<hal::ArmInterface> make_arm(const DeviceDriverConfig&, DriverDevice device, const BringUpContext& ctx) {
  InProcessWorld& w = need_world(ctx, label_of(device));
  return stepped_and_up(std::make_unique<SimArmDriver>(w.cell(), arm_of(device), ctx.clock), w, label_of(device));
}

std::unique_ptr<hal::ForceTorqueInterface> make_force_torque(const DeviceDriverConfig&, DriverDevice device, const BringUpContext& ctx) {
  InProcessWorld& w = need_world(ctx, label_of(device));
  return stepped_and_up(std::make_unique<SimForceTorqueDriver>(w.cell(), ArmId::kR1), w, label_of(device));
}

std::unique_ptr<hal::GripperInterface> make_gripper(const DeviceDriverConfig&, DriverDevice device, const BringUpContext& ctx) {
  InProcessWorld& w = need_world(ctx, label_of(device));
  if (device == DriverDevice::kR1Gripper) return stepped_and_up(std::make_unique<SimToolGripperDriver>(w.cell()), w, label_of(device));
  return stepped_and_up(std::make_unique<SimGripperDriver>(w.cell()), w, label_of(device));
}

std::unique_ptr<hal::MobileBaseInterface> make_base(const DeviceDriverConfig&, const BringUpContext& ctx) {
  auto base = std::make_unique<SimMobileBase>(need_world(ctx, "base (sim)").world("base (sim)"));
  bring_up(*base, "base (sim)");
  return base;
}

std::unique_ptr<hal::InstrumentInterface> make_instrument(const DeviceDriverConfig&, const config::InstrumentConfig& instrument,
                                                          const BringUpContext& ctx) {
  const std::string label = "instrument " + instrument.name + " (sim)";
  auto d = std::make_unique<SimInstrumentDriver>(need_world(ctx, label).world(label), instrument.name, instrument.kind);
  bring_up(*d, label);
  return d;
}

}  // namespace

InProcessWorld& need_world(const BringUpContext& ctx, const std::string& label) {
  if (ctx.world == nullptr)
    throw std::logic_error(label + ": a simulated device needs the world in this process, and it has none (drivers.instruments: hil)");
  return *ctx.world;
}

const DriverEntry& sim_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"sim"};
    e.devices = {DriverDevice::kR1,         DriverDevice::kR1Ft, DriverDevice::kR1Gripper,  DriverDevice::kR2,
                 DriverDevice::kR2Gripper,  DriverDevice::kBase, DriverDevice::kInstruments};
    e.check = &check;
    e.make_arm = &make_arm;
    e.make_force_torque = &make_force_torque;
    e.make_gripper = &make_gripper;
    e.make_base = &make_base;
    e.make_instrument = &make_instrument;
    return e;
  }();
  return entry;
}

// Defined here (the check is the same); its factory lives with the renderer.
void check_sim_device(const DeviceDriverConfig& d, DriverDevice device, const config::RobotConfig& robot) { check(d, device, robot); }

}  // namespace platehand::drivers::sim
