#include "drivers/onrobot/onrobot_entry.hpp"

#include "drivers/onrobot/onrobot_codec.hpp"
#include "drivers/onrobot/onrobot_driver.hpp"
#include "drivers/onrobot/onrobot_params.hpp"

namespace platehand::drivers::onrobot {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;

nlohmann::json counters_json(const OnRobotGripperDriver& d) {
  const auto& c = d.counters();
  return {{"type", "onrobot"},
          {"model", to_string(d.params().model)},
          {"status_reads", c.status_reads.load()},
          {"commands_written", c.commands_written.load()},
          {"timeouts", c.timeouts.load()},
          {"exceptions", c.exceptions.load()},
          {"disconnects", c.disconnects.load()},
          {"bad_status", c.bad_status.load()},
          {"rejected_commands", c.rejected_commands}};
}

void check(const DeviceDriverConfig& d, DriverDevice, const config::RobotConfig& robot) {
  (void)parse_onrobot_params(d.params_reader());
  if (d.peer == config::PeerKind::kSim && robot.loop.clock != config::ClockKind::kReal)
    throw config::ConfigError(d.file, d.path + ".peer",
                              "onrobot with peer: sim talks Modbus TCP to the simulated Compute Box in real time: it "
                              "needs loop.clock: real");
}

std::unique_ptr<hal::GripperInterface> make_gripper(const DeviceDriverConfig& d, DriverDevice device, const BringUpContext& ctx) {
  OnRobotParams params = parse_onrobot_params(d.params_reader());
  const std::string name = config::to_string(device);
  const std::string label = name + " (onrobot " + to_string(params.model) + ")";
  if (d.peer == config::PeerKind::kSim) {
    std::unique_ptr<SimPeer> box;
    try {
      box = need_sim_peers(ctx, label).onrobot_box(device, params);
    } catch (const std::runtime_error& e) {
      throw DeviceBringUpError(label + ": " + e.what());
    }
    params.host = "127.0.0.1";
    params.port = box->port();
    if (!box->polled_by_world()) box->poll(ctx.clock.now_ns());  // its registers before the first status read
    auto g = std::make_unique<GripperWithSimPeer<OnRobotGripperDriver>>(std::make_unique<OnRobotGripperDriver>(params, ctx.clock), std::move(box),
                                                 ctx.clock);
    GripperWithSimPeer<OnRobotGripperDriver>* raw = g.get();
    bring_up(*g, label);
    if (ctx.report) ctx.report->add(name, [raw] { return counters_json(raw->driver()); });
    return g;
  }
  auto g = std::make_unique<OnRobotGripperDriver>(params, ctx.clock);
  OnRobotGripperDriver* raw = g.get();
  bring_up(*g, label + " at " + params.host + ":" + std::to_string(params.port));
  if (ctx.report) ctx.report->add(name, [raw] { return counters_json(*raw); });
  return g;
}

}  // namespace

const DriverEntry& onrobot_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"onrobot"};
    e.devices = {DriverDevice::kR1Gripper, DriverDevice::kR2Gripper};
    e.check = &check;
    e.make_gripper = &make_gripper;
    return e;
  }();
  return entry;
}

}  // namespace platehand::drivers::onrobot
