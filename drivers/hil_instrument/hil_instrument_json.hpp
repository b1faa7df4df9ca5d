#pragma once
// The HIL instrument interface's JSON (hil_instrument_protocol.hpp), shared by the driver
// and the server in `platehand hil`. Decoding refuses anything else with a message naming
// the field. Non-RT.
#include <cstdint>
#include <optional>
#include <string>

#include "hal/instrument.hpp"

namespace platehand::drivers::hil_instrument {

struct WireStatus {
  hal::InstrumentStatus status;
  double busy_remaining_ms = 0.0;
};

std::string encode_status(const hal::InstrumentStatus& status, double busy_remaining_ms);
std::string encode_call_answer(hal::InstrumentError error);
std::string encode_position(int position);
// A prepare call's body: its position (0 when the body names none); nullopt and `why` on
// a malformed body or a position outside 0 .. kMaxInstrumentSlots - 1.
std::optional<int> decode_position(const std::string& body, std::string& why);

// Each returns nullopt and sets `why` (naming the field) on a malformed body.
std::optional<WireStatus> decode_status(const std::string& body, std::string& why);
std::optional<hal::InstrumentError> decode_call_answer(const std::string& body, std::string& why);

std::optional<hal::InstrumentState> state_from_string(const std::string& text) noexcept;
std::optional<hal::InstrumentError> error_from_string(const std::string& text) noexcept;

}  // namespace platehand::drivers::hil_instrument
