#include "drivers/can/can_bus.hpp"

namespace platehand::drivers::can {

const char* to_string(BusState state) noexcept {
  switch (state) {
    case BusState::kActive: return "active";
    case BusState::kErrorWarning: return "error_warning";
    case BusState::kErrorPassive: return "error_passive";
    case BusState::kBusOff: return "bus_off";
  }
  return "?";
}

std::string udp_peer_hint(const std::string& spec) {
  if (spec.rfind("udp:", 0) != 0 || spec.find('@') != std::string::npos) return {};
  return "; this udp: bus is on lo, while a python-can peer joins on the default route's interface: name it with "
         "@IFACE, e.g. " + spec + "@eth0";
}

const char* to_string(SendStatus status) noexcept {
  switch (status) {
    case SendStatus::kOk: return "ok";
    case SendStatus::kQueueFull: return "queue_full";
    case SendStatus::kInvalidFrame: return "invalid_frame";
    case SendStatus::kBusOff: return "bus_off";
    case SendStatus::kError: return "error";
  }
  return "?";
}

}  // namespace platehand::drivers::can
