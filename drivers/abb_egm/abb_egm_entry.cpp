#include "drivers/abb_egm/abb_egm_entry.hpp"

#include "drivers/abb_egm/egm_driver.hpp"
#include "drivers/abb_egm/egm_params.hpp"
#include "drivers/abb_egm/egm_protocol.hpp"

namespace platehand::drivers::abb_egm {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;

int default_port(DriverDevice device) { return device == DriverDevice::kR2 ? kDefaultPortRob2 : kDefaultPortRob1; }

nlohmann::json counters_json(const EgmArmDriver& d) {
  const auto& c = d.counters();
  std::uint64_t decode_errors = 0;
  for (const auto& e : c.decode_errors) decode_errors += e.load();
  return {{"type", "abb_egm"},
          {"received", c.received.load()},
          {"lost", c.lost.load()},
          {"decode_errors", decode_errors},
          {"replies_sent", c.replies_sent.load()},
          {"send_failures", c.send_failures.load()},
          {"not_running", c.not_running.load()},
          {"rejected_commands", c.rejected_commands},
          {"io_priority_refused", d.io_priority_refused()},
          {"reply_latency_us", latency_us(d.reply_latency())}};
}

void check(const DeviceDriverConfig& d, DriverDevice device, const config::RobotConfig& robot) {
  (void)parse_egm_params(d.params_reader(), default_port(device));
  if (d.peer == config::PeerKind::kSim && robot.loop.clock != config::ClockKind::kReal)
    throw config::ConfigError(d.file, d.path + ".peer",
                              "abb_egm with peer: sim talks UDP to the simulated controller in real time: it needs "
                              "loop.clock: real");
}

std::unique_ptr<hal::ArmInterface> make_arm(const DeviceDriverConfig& d, DriverDevice device, const BringUpContext& ctx) {
  const std::string name = config::to_string(device);
  EgmParams params = parse_egm_params(d.params_reader(), default_port(device));
  if (d.peer == config::PeerKind::kSim) {
    SimPeerFactory& peers = need_sim_peers(ctx, name + " (abb_egm, peer: sim)");
    // The simulated controller is ours: loopback, a free port, no clash with a real one.
    params.listen_address = "127.0.0.1";
    params.port = 0;
    // ABB's controller simulated here: its end is made once the driver has bound its
    // sensor port, and streams the world's arm to it over loopback UDP.
    auto out = std::make_unique<ArmWithSimPeer<EgmArmDriver>>(
        std::make_unique<EgmArmDriver>(params, ctx.clock),
        [&peers, device](EgmArmDriver& driver) { return peers.egm_controller(device, driver.bound_port()); }, ctx.clock);
    ArmWithSimPeer<EgmArmDriver>* raw = out.get();
    bring_up(*out, name + " (abb_egm, simulated controller)");
    if (ctx.report)
      ctx.report->add(name, [raw] {
        nlohmann::json j = counters_json(raw->driver());
        if (raw->peer()) j.update(raw->peer()->counters());  // what the controller side saw
        return j;
      });
    return out;
  }
  auto driver = std::make_unique<EgmArmDriver>(params, ctx.clock);
  EgmArmDriver* raw = driver.get();
  bring_up(*driver, name + " (abb_egm on UDP " + params.listen_address + ":" + std::to_string(params.port) + ")");
  if (ctx.report) ctx.report->add(name, [raw] { return counters_json(*raw); });
  return driver;
}

std::int64_t stale_after_ns(const DeviceDriverConfig& d, DriverDevice device) {
  return static_cast<std::int64_t>(parse_egm_params(d.params_reader(), default_port(device)).stale_after_ms * 1e6);
}

}  // namespace

const DriverEntry& abb_egm_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"abb_egm"};
    e.devices = {DriverDevice::kR1, DriverDevice::kR2};
    e.check = &check;
    e.make_arm = &make_arm;
    e.stale_after_ns = &stale_after_ns;
    return e;
  }();
  return entry;
}

}  // namespace platehand::drivers::abb_egm
