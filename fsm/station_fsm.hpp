#pragma once
// The station state machine (study Figures 2 and 5): Navigate -> DockVL -> LocalizeMarker
// -> Touch -> SolvePose -> PlacePlate | PickPlate -> Retract -> Done, with the strategy
// deciding which perception steps run, and a recovery transition for each failure. At an
// instrument touched before, a marker look that agrees with it (pose_confirmed) goes from
// LocalizeMarker or MarkerSearch straight to SolvePose (lab.yaml `localize: on_change`).
// Pure step(memory, event) -> (memory, outputs) over a transition table; deterministic.
#include <array>
#include <cstdint>
#include <utility>

namespace platehand::fsm {

enum class Strategy : std::uint8_t { kVl, kCv, kCvTf };
const char* to_string(Strategy strategy) noexcept;
bool parse_strategy(const char* text, Strategy& out) noexcept;  // "VL", "CV", "CV+TF"

enum class StationAction : std::uint8_t { kPlace, kPick };

enum class StationState : std::uint8_t {
  kNavigate, kDockVl, kLocalizeMarker, kMarkerSearch, kTouch, kSolvePose, kPlacePlate, kPickPlate, kRetract, kDone,
  kSafeStop,
};
inline constexpr std::size_t kStationStateCount = 11;
// The table is sized by these counts: a new enumerator must change them too.
static_assert(static_cast<std::size_t>(StationState::kSafeStop) + 1 == kStationStateCount, "kStationStateCount is stale");

enum class StationEvent : std::uint8_t {
  kStepDone,          // the current state's job succeeded
  kMarkerNotFound,
  kSearchExhausted,
  kInstrumentMoved,   // marker far from the stored pose
  kTouchRetry,        // miss or outlier: touch that face again
  kResidualHigh,      // the touch fit does not hold together: localise again
  kStepFailed,        // the current job failed with no recovery of its own
  kAbort,
  kPoseConfirmed,     // the marker look agrees with the instrument's remembered touch pose: no touch
};
inline constexpr std::size_t kStationEventCount = 9;
static_assert(static_cast<std::size_t>(StationEvent::kPoseConfirmed) + 1 == kStationEventCount, "kStationEventCount is stale");

// The job the executor should run on entering the new state.
enum class StationJob : std::uint8_t {
  kNone, kNavigate, kDockVl, kLocalizeMarker, kMarkerSearch, kTouch, kSolvePose, kPlacePlate, kPickPlate, kRetract,
  kSafeStop,
};

enum class Recovery : std::uint8_t { kNone, kMarkerSearch, kRetouchFace, kLocalizeAgain, kFullRelocalization, kSafeState };

const char* to_string(StationState s) noexcept;
const char* to_string(StationEvent e) noexcept;
const char* to_string(StationJob j) noexcept;
const char* to_string(Recovery r) noexcept;

// Every retry bound of a station visit, in one place (docs/architecture.md lists them).
struct StationLimits {
  int max_retouches = 4;        // touch_retry recoveries (touch a face again) per visit
  int max_relocalizations = 2;  // residual_high / instrument_moved recoveries (localise again) per visit
  int max_searches = 1;         // marker-search rounds per visit
  int touch_attempts = 2;       // tries of one touch (miss, force limit, timeout) before it counts as failed
  int solve_face_retries = 1;   // a solve error blamed on a face re-touches it this often before localising again
};

struct StationMemory {
  StationState state = StationState::kNavigate;
  Strategy strategy = Strategy::kCvTf;
  StationAction action = StationAction::kPlace;
  StationLimits limits;
  // CV+TF docks at the VL marker before the camera step (the study from section 4.2 on);
  // the mockup test (section 4.1) navigated CV+TF by SLAM alone.
  bool cv_tf_docks = true;
  int retouches = 0;
  int relocalizations = 0;
  int searches = 0;
  StationEvent safe_stop_cause = StationEvent::kStepDone;
  StationState safe_stop_state = StationState::kNavigate;
};

struct StationOutputs {
  StationJob job = StationJob::kNone;
  Recovery recovery = Recovery::kNone;
  bool finished = false;    // entered Done or SafeStop
};

// Where a successful step leads, for this strategy and action.
StationState station_successor(StationState state, Strategy strategy, StationAction action,
                                bool cv_tf_docks = true) noexcept;

// The table: next state for (state, event), before limits are applied. Exposed for tests.
StationState station_transition(StationState state, StationEvent event, Strategy strategy, StationAction action,
                                 bool cv_tf_docks = true) noexcept;

// First state and its job for a new station visit.
std::pair<StationMemory, StationOutputs> station_start(Strategy strategy, StationAction action,
                                                       const StationLimits& limits = {}, bool cv_tf_docks = true) noexcept;
std::pair<StationMemory, StationOutputs> station_step(const StationMemory& memory, StationEvent event) noexcept;

StationJob job_for(StationState state) noexcept;

}  // namespace platehand::fsm
