#pragma once
// MiR 250 (Mobile Industrial Robots) REST API v2.0.0: the part the base driver uses.
// Source: MiR's published "REST API reference" for software 2.x (the robot serves it at
// http://ROBOT/help/api-documentation), as used by the open MiR clients (mir_robot,
// mir-rest clients).
//
//   base URL        http://HOST/api/v2.0.0
//   auth            Authorization: Basic base64(user ":" sha256hex(password))
//   GET  /status    {state_id, state_text, position: {x, y, orientation}, battery_percentage,
//                    mission_queue_id, errors: [{code, description, module}]}
//                   position in metres and orientation in degrees, in the robot's map
//   PUT  /status    {"state_id": 3} Ready, {"state_id": 4} Pause, {"clear_error": true}
//   GET  /missions  [{guid, name, url}]
//   POST /mission_queue {"mission_id": guid, "parameters": [{"input_name", "value"}]}
//                   answers 201 with {"id", ...}
//   GET  /mission_queue/{id}  {"id", "state": Pending | Executing | Done | Aborted, ...}; some
//                   robot software versions report "Abort" for an aborted mission: both are read
//   DELETE /mission_queue     clears the queue (aborts what runs)
#include <cstdint>

namespace platehand::drivers::mir {

inline constexpr const char* kApiPrefix = "/api/v2.0.0";

// /status state_id values.
enum class StateId : int {
  kStarting = 1, kShuttingDown = 2, kReady = 3, kPause = 4, kExecuting = 5, kAborted = 6, kCompleted = 7,
  kDocked = 8, kDocking = 9, kEmergencyStop = 10, kManualControl = 11, kError = 12,
};

}  // namespace platehand::drivers::mir
