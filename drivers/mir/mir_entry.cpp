#include "drivers/mir/mir_entry.hpp"

#include "drivers/mir/mir_driver.hpp"
#include "drivers/mir/mir_params.hpp"

namespace platehand::drivers::mir {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;

// The base with its MiR simulated in this process. Every call lets the simulated robot
// start and finish missions first, on the caller's thread (the executor's, which owns the
// simulated base), so it is deterministic even on the virtual clock.
class MirWithSimRobot final : public WithSimPeer<hal::MobileBaseInterface, MirBaseDriver> {
 public:
  using WithSimPeer::WithSimPeer;
  hal::BaseRequestStatus navigate_to(std::string_view w) override {
    const auto r = drv().navigate_to(w);
    poll_peer_now();
    return r;
  }
  hal::BaseRequestStatus dock_at(std::string_view m) override {
    const auto r = drv().dock_at(m);
    poll_peer_now();
    return r;
  }
  hal::BaseMotion motion() override {
    poll_peer_now();
    return drv().motion();
  }
  hal::BaseHealth health() override {
    poll_peer_now();
    return drv().health();
  }
  hal::BasePoseEstimate pose_estimate() override {
    poll_peer_now();
    return drv().pose_estimate();
  }
  hal::BaseBattery battery() override { return drv().battery(); }  // any thread: no peer poll
};

void check(const DeviceDriverConfig& d, DriverDevice, const config::RobotConfig&) {
  (void)parse_mir_params(d.params_reader(), config_dir(d));
}

std::unique_ptr<hal::MobileBaseInterface> make_base(const DeviceDriverConfig& d, const BringUpContext& ctx) {
  if (ctx.lab == nullptr) throw std::logic_error("base (mir): the driver needs the lab's stations, and none were given");
  MirParams params = parse_mir_params(d.params_reader(), config_dir(d));
  std::unique_ptr<hal::MobileBaseInterface> out;
  std::function<std::uint64_t()> failed;
  std::string label;
  if (d.peer == config::PeerKind::kSim) {
    std::unique_ptr<SimPeer> robot;
    try {
      robot = need_sim_peers(ctx, "base (mir, peer: sim)").mir_robot(params, ctx.lab->stations);
    } catch (const std::runtime_error& e) {
      throw DeviceBringUpError(std::string("base (mir, simulated robot): ") + e.what());
    }
    params.host = "127.0.0.1";
    params.port = robot->port();
    auto m = std::make_unique<MirWithSimRobot>(std::make_unique<MirBaseDriver>(params, ctx.lab->stations, ctx.clock),
                                               std::move(robot), ctx.clock);
    MirWithSimRobot* raw = m.get();
    failed = [raw] { return raw->driver().failed_requests(); };
    label = "base (mir, simulated robot)";
    out = std::move(m);
  } else {
    auto m = std::make_unique<MirBaseDriver>(params, ctx.lab->stations, ctx.clock);
    MirBaseDriver* raw = m.get();
    failed = [raw] { return raw->failed_requests(); };
    label = "base (mir at " + params.host + ":" + std::to_string(params.port) + ")";
    out = std::move(m);
  }
  if (ctx.report) ctx.report->add("base", [failed] { return nlohmann::json{{"type", "mir"}, {"failed_requests", failed()}}; });
  bring_up(*out, label);
  return out;
}

}  // namespace

const DriverEntry& mir_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"mir"};
    e.devices = {DriverDevice::kBase};
    e.check = &check;
    e.make_base = &make_base;
    return e;
  }();
  return entry;
}

}  // namespace platehand::drivers::mir
