// The one place that maps a bus spec string to a transport.
#include "drivers/can/can_bus.hpp"
#include "drivers/can/other_buses.hpp"
#include "drivers/can/socketcan_bus.hpp"
#include "drivers/can/udp_multicast_bus.hpp"

namespace platehand::drivers::can {

std::unique_ptr<CanBus> open_can_bus(const BusOptions& options) {
  const std::string& spec = options.spec;
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? std::string() : spec.substr(colon + 1);
  std::unique_ptr<CanBus> bus;
  if (kind == "socketcan") {
    if (rest.empty()) throw BusError("'" + spec + "': socketcan needs an interface, e.g. socketcan:can0");
    bus = std::make_unique<SocketCanBus>(rest, options.receive_buffer_bytes);
  } else if (kind == "udp") {
    bus = std::make_unique<UdpMulticastBus>(parse_udp_bus_address(rest, spec), spec, options.receive_buffer_bytes);
  } else if (kind == "log") {
    std::string path = rest;
    bool fast = false;
    if (path.size() > 5 && path.compare(path.size() - 5, 5, ":fast") == 0) {
      fast = true;
      path.resize(path.size() - 5);
    }
    if (path.empty()) throw BusError("'" + spec + "': log needs a file, e.g. log:capture.log");
    bus = std::make_unique<LogReplayBus>(path, fast, spec);
  } else if (kind == "mem") {
    bus = open_memory_bus(rest, spec);
  } else {
    throw BusError("'" + spec + "' is not a bus spec; expected " + kBusSpecHelp);
  }
  if (!options.record_path.empty()) bus = std::make_unique<RecordingBus>(std::move(bus), options.record_path);
  return bus;
}

}  // namespace platehand::drivers::can
