// libFuzzer: the HIL instrument interface's bodies the instrument driver reads (and the
// position the server reads). Each decoder either refuses (nullopt with a reason) or
// returns a value in its ranges.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "drivers/hil_instrument/hil_instrument_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers::hil_instrument;
  const std::string body(reinterpret_cast<const char*>(data), size);
  std::string why;
  if (const auto s = decode_status(body, why)) {
    if (!std::isfinite(s->busy_remaining_ms) || s->busy_remaining_ms < 0.0) __builtin_trap();
  } else if (why.empty()) {
    __builtin_trap();  // a refusal always says why
  }
  why.clear();
  if (!decode_call_answer(body, why) && why.empty()) __builtin_trap();
  why.clear();
  if (const auto p = decode_position(body, why)) {
    if (*p < 0 || *p >= platehand::hal::kMaxInstrumentSlots) __builtin_trap();
  } else if (why.empty()) {
    __builtin_trap();
  }
  return 0;
}
