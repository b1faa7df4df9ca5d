#include "fsm/station_fsm.hpp"

#include <cstring>

namespace platehand::fsm {

const char* to_string(Strategy s) noexcept {
  switch (s) {
    case Strategy::kVl: return "VL";
    case Strategy::kCv: return "CV";
    case Strategy::kCvTf: return "CV+TF";
  }
  return "?";
}

bool parse_strategy(const char* t, Strategy& out) noexcept {
  if (std::strcmp(t, "VL") == 0 || std::strcmp(t, "vl") == 0) out = Strategy::kVl;
  else if (std::strcmp(t, "CV") == 0 || std::strcmp(t, "cv") == 0) out = Strategy::kCv;
  else if (std::strcmp(t, "CV+TF") == 0 || std::strcmp(t, "cv+tf") == 0 || std::strcmp(t, "CVTF") == 0) out = Strategy::kCvTf;
  else return false;
  return true;
}

const char* to_string(StationState s) noexcept {
  switch (s) {
    case StationState::kNavigate: return "Navigate";
    case StationState::kDockVl: return "DockVL";
    case StationState::kLocalizeMarker: return "LocalizeMarker";
    case StationState::kMarkerSearch: return "MarkerSearch";
    case StationState::kTouch: return "Touch";
    case StationState::kSolvePose: return "SolvePose";
    case StationState::kPlacePlate: return "PlacePlate";
    case StationState::kPickPlate: return "PickPlate";
    case StationState::kRetract: return "Retract";
    case StationState::kDone: return "Done";
    case StationState::kSafeStop: return "SafeStop";
  }
  return "?";
}
const char* to_string(StationEvent e) noexcept {
  switch (e) {
    case StationEvent::kStepDone: return "step_done";
    case StationEvent::kMarkerNotFound: return "marker_not_found";
    case StationEvent::kSearchExhausted: return "search_exhausted";
    case StationEvent::kInstrumentMoved: return "instrument_moved";
    case StationEvent::kTouchRetry: return "touch_retry";
    case StationEvent::kResidualHigh: return "residual_high";
    case StationEvent::kStepFailed: return "step_failed";
    case StationEvent::kAbort: return "abort";
    case StationEvent::kPoseConfirmed: return "pose_confirmed";
  }
  return "?";
}
const char* to_string(StationJob j) noexcept {
  switch (j) {
    case StationJob::kNone: return "none";
    case StationJob::kNavigate: return "navigate";
    case StationJob::kDockVl: return "dock_vl";
    case StationJob::kLocalizeMarker: return "localize_marker";
    case StationJob::kMarkerSearch: return "marker_search";
    case StationJob::kTouch: return "touch";
    case StationJob::kSolvePose: return "solve_pose";
    case StationJob::kPlacePlate: return "place_plate";
    case StationJob::kPickPlate: return "pick_plate";
    case StationJob::kRetract: return "retract";
    case StationJob::kSafeStop: return "safe_stop";
  }
  return "?";
}
const char* to_string(Recovery r) noexcept {
  switch (r) {
    case Recovery::kNone: return "none";
    case Recovery::kMarkerSearch: return "marker_search";
    case Recovery::kRetouchFace: return "retouch_face";
    case Recovery::kLocalizeAgain: return "localize_again";
    case Recovery::kFullRelocalization: return "full_relocalization";
    case Recovery::kSafeState: return "safe_state";
  }
  return "?";
}

namespace {
using S = StationState;
using E = StationEvent;
// Marker for "the strategy's successor" in the table.
constexpr S kNext = S::kDone;
constexpr S kSelf = S::kNavigate;  // placeholder resolved to the current state
struct Cell {
  S next;
  bool successor;  // use station_successor()
  bool self;       // stay (retry in place)
};
constexpr Cell next() { return {kNext, true, false}; }
constexpr Cell self() { return {kSelf, false, true}; }
constexpr Cell to(S s) { return {s, false, false}; }

// Rows: state. Columns: step_done, marker_not_found, search_exhausted, instrument_moved,
// touch_retry, residual_high, step_failed, abort, pose_confirmed.
constexpr Cell kStop = to(S::kSafeStop);
constexpr std::array<std::array<Cell, kStationEventCount>, kStationStateCount> kTable = {{
    /* Navigate */ {next(), kStop, kStop, kStop, kStop, kStop, kStop, kStop, kStop},
    /* DockVL   */ {next(), kStop, kStop, kStop, kStop, kStop, kStop, kStop, kStop},
    /* Marker   */ {next(), to(S::kMarkerSearch), kStop, to(S::kLocalizeMarker), kStop, kStop, kStop, kStop, to(S::kSolvePose)},
    /* Search   */ {next(), kStop, kStop, to(S::kLocalizeMarker), kStop, kStop, kStop, kStop, to(S::kSolvePose)},
    /* Touch    */ {next(), kStop, kStop, to(S::kLocalizeMarker), self(), to(S::kLocalizeMarker), kStop, kStop, kStop},
    /* Solve    */ {next(), kStop, kStop, kStop, kStop, to(S::kLocalizeMarker), kStop, kStop, kStop},
    /* Place    */ {next(), kStop, kStop, kStop, kStop, kStop, kStop, kStop, kStop},
    /* Pick     */ {next(), kStop, kStop, kStop, kStop, kStop, kStop, kStop, kStop},
    /* Retract  */ {next(), kStop, kStop, kStop, kStop, kStop, kStop, kStop, kStop},
    /* Done     */ {self(), self(), self(), self(), self(), self(), self(), self(), self()},
    /* SafeStop */ {self(), self(), self(), self(), self(), self(), self(), self(), self()},
}};

Recovery recovery_for(S from, E e, S to) noexcept {
  if (to == S::kSafeStop && from != S::kSafeStop) return Recovery::kSafeState;
  if (e == E::kMarkerNotFound && to == S::kMarkerSearch) return Recovery::kMarkerSearch;
  if (e == E::kTouchRetry && to == S::kTouch) return Recovery::kRetouchFace;
  if (e == E::kResidualHigh && to == S::kLocalizeMarker) return Recovery::kLocalizeAgain;
  if (e == E::kInstrumentMoved && to == S::kLocalizeMarker) return Recovery::kFullRelocalization;
  return Recovery::kNone;
}
}  // namespace

StationState station_successor(S s, Strategy strategy, StationAction action, bool cv_tf_docks) noexcept {
  const S handle = action == StationAction::kPlace ? S::kPlacePlate : S::kPickPlate;
  const bool docks = strategy == Strategy::kVl || (strategy == Strategy::kCvTf && cv_tf_docks);
  switch (s) {
    case S::kNavigate: return docks ? S::kDockVl : S::kLocalizeMarker;
    case S::kDockVl: return strategy == Strategy::kVl ? S::kSolvePose : S::kLocalizeMarker;
    case S::kLocalizeMarker:
    case S::kMarkerSearch: return strategy == Strategy::kCvTf ? S::kTouch : S::kSolvePose;
    case S::kTouch: return S::kSolvePose;
    case S::kSolvePose: return handle;
    case S::kPlacePlate:
    case S::kPickPlate: return S::kRetract;
    case S::kRetract: return S::kDone;
    case S::kDone: return S::kDone;
    case S::kSafeStop: return S::kSafeStop;
  }
  return S::kSafeStop;
}

StationState station_transition(S s, E e, Strategy strategy, StationAction action, bool cv_tf_docks) noexcept {
  const Cell c = kTable[static_cast<std::size_t>(s)][static_cast<std::size_t>(e)];
  if (c.self) return s;
  if (c.successor) return station_successor(s, strategy, action, cv_tf_docks);
  return c.next;
}

StationJob job_for(S s) noexcept {
  switch (s) {
    case S::kNavigate: return StationJob::kNavigate;
    case S::kDockVl: return StationJob::kDockVl;
    case S::kLocalizeMarker: return StationJob::kLocalizeMarker;
    case S::kMarkerSearch: return StationJob::kMarkerSearch;
    case S::kTouch: return StationJob::kTouch;
    case S::kSolvePose: return StationJob::kSolvePose;
    case S::kPlacePlate: return StationJob::kPlacePlate;
    case S::kPickPlate: return StationJob::kPickPlate;
    case S::kRetract: return StationJob::kRetract;
    case S::kDone: return StationJob::kNone;
    case S::kSafeStop: return StationJob::kSafeStop;
  }
  return StationJob::kNone;
}

std::pair<StationMemory, StationOutputs> station_start(Strategy strategy, StationAction action,
                                                       const StationLimits& limits, bool cv_tf_docks) noexcept {
  StationMemory m;
  m.strategy = strategy;
  m.cv_tf_docks = cv_tf_docks;
  m.action = action;
  m.limits = limits;
  m.state = S::kNavigate;
  StationOutputs o;
  o.job = StationJob::kNavigate;
  return {m, o};
}

std::pair<StationMemory, StationOutputs> station_step(const StationMemory& memory, E e) noexcept {
  StationMemory m = memory;
  StationOutputs o;
  const S from = m.state;
  S to = station_transition(from, e, m.strategy, m.action, m.cv_tf_docks);
  // Bounded recoveries: past its limit a recovery becomes the safe state.
  if (e == E::kTouchRetry && to == S::kTouch && ++m.retouches > m.limits.max_retouches) to = S::kSafeStop;
  if ((e == E::kResidualHigh || e == E::kInstrumentMoved) && to == S::kLocalizeMarker &&
      ++m.relocalizations > m.limits.max_relocalizations)
    to = S::kSafeStop;
  if (e == E::kMarkerNotFound && to == S::kMarkerSearch && ++m.searches > m.limits.max_searches) to = S::kSafeStop;
  o.recovery = (from == S::kDone || from == S::kSafeStop) ? Recovery::kNone : recovery_for(from, e, to);
  if (to == S::kSafeStop && from != S::kSafeStop) {
    m.safe_stop_cause = e;
    m.safe_stop_state = from;
  }
  m.state = to;
  o.job = (from == to && (to == S::kDone || to == S::kSafeStop)) ? StationJob::kNone : job_for(to);
  o.finished = (to == S::kDone || to == S::kSafeStop) && from != to;
  return {m, o};
}

}  // namespace platehand::fsm
