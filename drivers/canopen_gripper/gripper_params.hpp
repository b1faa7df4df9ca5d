#pragma once
// robot.yaml `drivers.<device>: {type: canopen_402, params: {...}}`. Non-RT.
#include <string>

#include "config/yaml_reader.hpp"
#include "drivers/canopen_gripper/canopen_codec.hpp"

namespace platehand::drivers::canopen {

struct GripperParams {
  std::string bus = "udp:239.74.163.2:43113";
  std::string record;
  std::uint8_t node = 1;                 // CANopen node id 1..127
  double counts_per_mm = 100.0;          // position units per mm of finger opening
  double rated_force_n = 140.0;          // grip force at 1000 per mille of rated torque
  double max_width_mm = 110.0;
  std::uint16_t heartbeat_ms = 50;       // written to the drive's 0x1017
  double heartbeat_timeout_ms = 150.0;   // consumer: a missed heartbeat is a fault after this
  double sync_period_ms = 0.0;           // > 0: we produce SYNC and TPDOs are synchronous
  std::uint16_t tpdo_event_ms = 5;       // without SYNC: the drive's TPDO event timer
  double rpdo_refresh_ms = 20.0;         // RPDO1 is re-sent at least this often
  double sdo_timeout_ms = 200.0;
  double state_timeout_ms = 500.0;       // each CiA 402 transition during activation
  double stale_after_ms = 50.0;
  double grip_tolerance_mm = 1.0;        // stopped this far short of the target = on an object
  double stall_speed_mm_s = 0.5;
  PdoMapping rpdo1, rpdo2, tpdo1, tpdo2;
};

// The object names accepted in the PDO lists.
const char* object_name(std::uint16_t index) noexcept;
GripperParams parse_gripper_params(const config::YamlReader& params);
GripperParams default_gripper_params();

}  // namespace platehand::drivers::canopen
