#include "hal/instrument.hpp"

#include "hal/mobile_base.hpp"

namespace platehand::hal {

const char* to_string(InstrumentState s) noexcept {
  switch (s) {
    case InstrumentState::kIdle: return "idle";
    case InstrumentState::kReadyForInput: return "ready_for_input";
    case InstrumentState::kLoaded: return "loaded";
    case InstrumentState::kRunning: return "running";
    case InstrumentState::kReadyForOutput: return "ready_for_output";
    case InstrumentState::kFault: return "fault";
  }
  return "?";
}
const char* to_string(InstrumentError e) noexcept {
  switch (e) {
    case InstrumentError::kNone: return "none";
    case InstrumentError::kWrongState: return "wrong_state";
    case InstrumentError::kNoLabware: return "no_labware";
    case InstrumentError::kCommunication: return "communication";
    case InstrumentError::kNoSuchPosition: return "no_such_position";
  }
  return "?";
}

const char* to_string(BaseMotionState s) noexcept {
  switch (s) {
    case BaseMotionState::kIdle: return "idle";
    case BaseMotionState::kMoving: return "moving";
    case BaseMotionState::kArrived: return "arrived";
    case BaseMotionState::kFailed: return "failed";
  }
  return "?";
}

const char* to_string(BaseRequestStatus s) noexcept {
  switch (s) {
    case BaseRequestStatus::kAccepted: return "accepted";
    case BaseRequestStatus::kUnknownWaypoint: return "unknown_waypoint";
    case BaseRequestStatus::kUnknownMarker: return "unknown_marker";
    case BaseRequestStatus::kBusy: return "busy";
    case BaseRequestStatus::kFailed: return "failed";
  }
  return "?";
}

}  // namespace platehand::hal
