#pragma once
// libfranka-style guard: every command passes finiteness and rate-limit checks
// before a driver sends it to hardware. RT, allocation-free.
#include <cstdint>

#include "hal/arm.hpp"

namespace platehand::hal {

enum class CommandCheck : std::uint8_t {
  kOk,
  kNonFinite,
  kNotOrthonormal,
  kNegativeGain,
  kLinearRateExceeded,   // target jumped farther than max speed * dt allows
  kAngularRateExceeded,
  kBadLimit,
};
const char* to_string(CommandCheck check) noexcept;

struct CommandLimits {
  double max_target_speed_mps = 0.5;       // how fast a target may move between cycles
  double max_target_angular_speed_radps = 2.0;
  double max_force_limit_n = 60.0;
};

// RT. `previous` is the last accepted command (or nullptr for the first one).
CommandCheck check_arm_command(const ArmCommand& command, const ArmCommand* previous, double dt_s,
                               const CommandLimits& limits) noexcept;

}  // namespace platehand::hal
