// libFuzzer: EGM datagrams, both directions. Whatever decodes must hold only finite
// values and a proper rotation; a refusal must leave the output untouched.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "drivers/abb_egm/egm_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers::abb_egm;
  static EgmCodec codec;
  RobotFeedback f;
  f.seqno = 0xDEADBEEF;
  if (codec.decode_robot(data, size, f) == DecodeError::kOk) {
    if (!f.T_base_tcp.matrix().allFinite() || std::abs(f.T_base_tcp.linear().determinant() - 1.0) > 1e-6) __builtin_trap();
    if (f.joint_count > kMaxJoints || f.measured_force_count > 6) __builtin_trap();
    for (std::size_t i = 0; i < f.joint_count; ++i)
      if (!std::isfinite(f.joints_rad[i])) __builtin_trap();
  } else if (f.seqno != 0xDEADBEEF) {
    __builtin_trap();
  }
  SensorTarget t;
  if (codec.decode_sensor(data, size, t) == DecodeError::kOk) {
    if (!t.T_base_tcp.matrix().allFinite() || !t.speed_ref.allFinite()) __builtin_trap();
  }
  return 0;
}
