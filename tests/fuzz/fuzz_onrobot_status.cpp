// libFuzzer: the registers an OnRobot Compute Box answers with, and the command
// registers it is written (the simulated box decodes those). Whatever decodes must be
// in the gripper's range; a refusal leaves the output untouched.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "drivers/onrobot/onrobot_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers::onrobot;
  if (size < 1) return 0;
  const Model model = (data[0] & 1) != 0 ? Model::kRg2 : Model::k2fg7;
  RegisterBlock block{};
  const std::size_t bytes = std::min(size - 1, sizeof block);
  std::memcpy(block.data(), data + 1, bytes);
  DeviceStatus s;
  s.width_m = -1.0;
  if (decode_status(model, block, s) == StatusError::kOk) {
    if (!(s.width_m >= 0.0) || s.width_m > s.max_width_m + 0.005 || !(s.force_n >= 0.0) || s.force_n > 280.0) __builtin_trap();
  } else if (s.width_m != -1.0) {
    __builtin_trap();
  }
  platehand::hal::GripperCommand c;
  if (decode_command(model, block.data(), 4, c)) {
    if (!std::isfinite(c.width_m) || c.width_m < 0.0 || c.width_m > 0.2 || c.force_n < 0.0 || c.force_n > 140.0) __builtin_trap();
    const CommandRegisters back = encode_command(model, c, 0.2);
    if (back.count < 3) __builtin_trap();
  }
  return 0;
}
