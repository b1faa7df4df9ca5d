#include <linux/can/error.h>

#include "drivers/can/can_bus.hpp"

namespace platehand::drivers::can {

void account_error_frame(const CanFrame& f, BusState& state, BusCounters& counters) noexcept {
  ++counters.error_frames;
  if (f.id & CAN_ERR_BUSOFF) {
    ++counters.bus_off;
    state = BusState::kBusOff;
  }
  if (f.id & CAN_ERR_RESTARTED) {
    ++counters.restarted;
    state = BusState::kActive;
  }
  if (f.id & CAN_ERR_PROT) ++counters.protocol_errors;
  if (f.id & CAN_ERR_CRTL) {
    ++counters.controller_errors;
    const std::uint8_t c = f.data[1];
    if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
      if (state != BusState::kBusOff) state = BusState::kErrorPassive;
    } else if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
      if (state == BusState::kActive) state = BusState::kErrorWarning;
    } else if (c & CAN_ERR_CRTL_ACTIVE) {
      if (state != BusState::kBusOff) state = BusState::kActive;
    }
  }
}

}  // namespace platehand::drivers::can
