#pragma once
// `platehand hil --faults FILE`: the wire faults it scripts by time or by instrument call,
// parsed through one table of fault kinds. Non-RT.
#include <cstdint>
#include <string>
#include <vector>

#include "config/lab_config.hpp"

namespace platehand::drivers::sim {

// One scripted fault. Triggers: `at_s` seconds after R1's EGM session began (the
// controller's first answer), or `on: INSTRUMENT.CALL` (the nth such call, from 1).
struct HilFault {
  enum class Kind : std::uint8_t { kEgmDrop, kFtStop, kCanBusOff, kGripperTimeout, kCameraFreeze, kInstrumentMoved, kMirAbort };
  Kind kind = Kind::kEgmDrop;
  double at_s = -1.0;
  std::string on_instrument, on_call;  // on_call "docked": the MiR's dock at the instrument's station ended Done
  int nth = 1;
  double after_s = 0.0;                 // with `on`: fire this long after the call
  std::int64_t due_ns = -1;             // the trigger came; fire at this CLOCK_MONOTONIC time
  std::string arm = "r1";      // egm_drop; gripper_timeout: r1 or r2
  double ms = 0.0;             // egm_drop, ft_stop (0: for good), can_bus_off, gripper_timeout, camera_freeze
  std::string instrument;      // instrument_moved
  double dx_mm = 0, dy_mm = 0, dyaw_deg = 0;
  std::string label;           // as written, for the report
  bool fired = false;
};
// A YAML file `faults: [{at_s: 20, egm_drop: {arm: r1, ms: 100}}, ...]`; throws
// config::ConfigError naming the entry and key.
std::vector<HilFault> load_hil_faults(const std::string& path, const config::LabConfig& lab);

}  // namespace platehand::drivers::sim
