#pragma once
// The HIL instrument interface: JSON over HTTP, served by `platehand hil` for the
// instruments its simulated world owns. It is a test interface of ours, not a vendor
// protocol: it carries the SiLA 2 LabwareTransferSiteController calls of the instrument
// HAL (hal/instrument.hpp) one to one, until a later issue brings a real lab-device
// protocol. Every body is a JSON object; every answer is 200 with a JSON object, except
// an unknown instrument (404) and an unknown call (404).
//
//   GET  /hil/v1/instruments                 {"instruments": ["pipetting_station", ...]}
//   GET  /hil/v1/instruments/NAME/status     {"state": STATE, "busy": bool,
//                                              "busy_remaining_ms": number, "last_error": ERROR,
//                                              "slots_full": number}
//   POST /hil/v1/instruments/NAME/CALL       {"error": ERROR}
//
// The body of prepare_for_input and prepare_for_output is {"position": K} (the HAL's
// position, 0 .. 63; absent: 0); a malformed one is answered 400 {"error": "bad_request",
// "why": "..."}. slots_full is the HAL's bit mask of a store's full slots (absent: 0).
// CALL is one of kCalls. STATE and ERROR are hal::to_string's words (idle,
// ready_for_input, loaded, running, ready_for_output, fault; none, wrong_state,
// no_labware, communication, no_such_position). The busy time is relative (the two processes' clocks
// need not agree); 0 means unknown or not busy.
#include <array>
#include <string_view>

namespace platehand::drivers::hil_instrument {

inline constexpr std::string_view kApiPrefix = "/hil/v1";
inline constexpr int kDefaultPort = 8765;

inline constexpr std::array<std::string_view, 6> kCalls = {"prepare_for_input",  "labware_delivered", "start_run",
                                                           "prepare_for_output", "labware_removed",   "report_fault"};

}  // namespace platehand::drivers::hil_instrument
