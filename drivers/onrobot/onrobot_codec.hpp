#pragma once
// Register values to and from the HAL's terms, for both ends: the driver and the
// simulated Compute Box. Pure functions, allocation-free. A status block whose values
// cannot be (a width beyond the model's stroke, min above max) is refused.
#include <array>
#include <cstdint>

#include "drivers/onrobot/onrobot_protocol.hpp"
#include "hal/gripper.hpp"

namespace platehand::drivers::onrobot {

enum class Model : std::uint8_t { kRg2, k2fg7 };
const char* to_string(Model model) noexcept;

inline constexpr int kMaxBlock = 9;  // the larger status block (RG2 267..275)
using RegisterBlock = std::array<std::uint16_t, kMaxBlock>;

int status_block_start(Model model) noexcept;
int status_block_count(Model model) noexcept;

// The command registers written with FC 16, from the first one (register 0), in order.
struct CommandRegisters {
  std::array<std::uint16_t, 4> values{};
  int count = 0;
};
// Clamped into the model's ranges (an RG2 cannot be asked for 60 N); `external` picks the
// 2FG7's external grip (fingers closing onto the part).
CommandRegisters encode_command(Model model, const hal::GripperCommand& command, double max_width_m) noexcept;
// The other way (the simulated Compute Box): false when the registers are not a command.
bool decode_command(Model model, const std::uint16_t* registers, int count, hal::GripperCommand& out) noexcept;

struct DeviceStatus {
  double width_m = 0.0;
  double force_n = 0.0;           // 2FG7 only
  bool busy = false;
  bool grip_detected = false;
  std::uint16_t safety_bits = 0;  // RG2 bits 2..6 as read
  double min_width_m = 0.0, max_width_m = 0.0;  // 2FG7 external stroke
};
enum class StatusError : std::uint8_t { kOk, kWidthOutOfRange, kBadStroke, kForceOutOfRange };
const char* to_string(StatusError error) noexcept;
StatusError decode_status(Model model, const RegisterBlock& block, DeviceStatus& out) noexcept;
RegisterBlock encode_status(Model model, const DeviceStatus& status) noexcept;

}  // namespace platehand::drivers::onrobot
