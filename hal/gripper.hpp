#pragma once
#include <cstdint>

#include "hal/lifecycle.hpp"
#include "hal/types.hpp"

namespace platehand::hal {

struct GripperCommand {
  StreamHeader header;
  double width_m = 0.0;
  double force_n = 20.0;
  double speed_mps = 0.05;
  // No set-point: the gripper keeps doing what it does (the fields are ignored). The
  // controller starts with this, so a restart never opens a gripper that holds a plate.
  bool keep_current = false;
};

// Why a gripper reports a fault; kNone while it is healthy.
enum class GripperFault : std::uint8_t {
  kNone,
  kDeviceFault,         // the device is in its fault state (device_error_code says which)
  kHeartbeatLost,       // no heartbeat within the consumer timeout
  kUnexpectedNmtState,  // the device left operational by itself (reset, stop)
  kBusOff,              // the bus under it is off
  kSafety,              // a safety input or limit tripped
  kConnectionLost,      // the link to the device is down (TCP closed or refused)
  kTimeout,             // the device stopped answering within its response timeout
  kDeviceException,     // the device refused a request (a Modbus exception; device_error_code says which)
};
const char* to_string(GripperFault fault) noexcept;

struct GripperState {
  StreamHeader header;
  double width_m = 0.0;
  double force_n = 0.0;            // measured grip force where the device reports it
  bool grip_detected = false;
  bool busy = false;
  bool fault = false;
  GripperFault fault_cause = GripperFault::kNone;
  std::uint16_t device_error_code = 0;  // e.g. the CiA 301 EMCY / 0x603F code, a Modbus exception code, safety bits
};

class GripperInterface : public LifecycleComponent {
 public:
  [[nodiscard]] virtual ReturnType read(const CycleInfo& cycle, GripperState& state) noexcept = 0;          // RT
  [[nodiscard]] virtual ReturnType write(const CycleInfo& cycle, const GripperCommand& command) noexcept = 0;  // RT
};

}  // namespace platehand::hal
