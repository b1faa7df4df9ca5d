#include "drivers/hil_instrument/hil_instrument_entry.hpp"

#include "drivers/hil_instrument/hil_instrument_driver.hpp"
#include "drivers/hil_instrument/hil_instrument_params.hpp"

namespace platehand::drivers::hil_instrument {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;

void check(const DeviceDriverConfig& d, DriverDevice, const config::RobotConfig&) {
  (void)parse_hil_instrument_params(d.params_reader());
  if (d.peer != config::PeerKind::kExternal)
    throw config::ConfigError(d.file, d.path + ".peer", "hil instruments are platehand hil's (another process): the peer is external");
}

std::unique_ptr<hal::InstrumentInterface> make_instrument(const DeviceDriverConfig& d, const config::InstrumentConfig& instrument,
                                                          const BringUpContext& ctx) {
  const auto params = parse_hil_instrument_params(d.params_reader());
  auto h = std::make_unique<HilInstrumentDriver>(params, instrument.name, ctx.clock);
  HilInstrumentDriver* raw = h.get();
  bring_up(*h, "instrument " + instrument.name + " (hil at " + params.host + ":" + std::to_string(params.port) + ")");
  if (ctx.report)
    ctx.report->add("instrument " + instrument.name,
                    [raw] { return nlohmann::json{{"type", "hil"}, {"failed_requests", raw->failed_requests()}}; });
  return h;
}

}  // namespace

const DriverEntry& hil_instrument_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"hil"};
    e.devices = {DriverDevice::kInstruments};
    e.check = &check;
    e.make_instrument = &make_instrument;
    return e;
  }();
  return entry;
}

}  // namespace platehand::drivers::hil_instrument
