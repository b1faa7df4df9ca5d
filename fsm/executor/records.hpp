#pragma once
// What a station visit and a protocol run leave behind: the `run --json` shape.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "config/lab_config.hpp"
#include "fsm/station_fsm.hpp"

namespace platehand::fsm::executor {

// How a step ended. The first three are the referee's score of a placement; the rest the
// controller's own account. Text only at the JSON and CLI edges (to_string).
enum class StepOutcome : std::uint8_t {
  kNone,               // not ended yet, or ended with an error and nothing more to say
  kSuccess,            // judged: seated
  kMinorMisalignment,  // judged: would seat with a nudge
  kFailure,            // judged: not seated
  kPlaced,             // released at the instrument (not judged)
  kPicked,
  kRan,
  kSafeStop,           // a device faulted: the arms stopped where they were
  kRefused,            // custody and R2's gripper disagree: nothing was moved
};

inline const char* to_string(StepOutcome o) noexcept {
  switch (o) {
    case StepOutcome::kNone: return "";
    case StepOutcome::kSuccess: return "success";
    case StepOutcome::kMinorMisalignment: return "minor_misalignment";
    case StepOutcome::kFailure: return "failure";
    case StepOutcome::kPlaced: return "placed";
    case StepOutcome::kPicked: return "picked";
    case StepOutcome::kRan: return "ran";
    case StepOutcome::kSafeStop: return "safe_stop";
    case StepOutcome::kRefused: return "refused";
  }
  return "";
}

// The inverse of to_string; false for text that names no outcome.
inline bool parse_step_outcome(std::string_view text, StepOutcome& out) noexcept {
  for (const StepOutcome o : {StepOutcome::kNone, StepOutcome::kSuccess, StepOutcome::kMinorMisalignment, StepOutcome::kFailure,
                              StepOutcome::kPlaced, StepOutcome::kPicked, StepOutcome::kRan, StepOutcome::kSafeStop,
                              StepOutcome::kRefused})
    if (text == to_string(o)) {
      out = o;
      return true;
    }
  return false;
}

// The referee's label for a placement score (the study's 1 / 0.5 / 0).
inline StepOutcome placement_outcome(double score) noexcept {
  return score >= 1.0 ? StepOutcome::kSuccess : score > 0.0 ? StepOutcome::kMinorMisalignment : StepOutcome::kFailure;
}

struct PhaseTime {
  std::string state;
  double seconds = 0.0;
};

struct StepRecord {
  int run = 0;
  std::string station, instrument;
  config::StepAction action = config::StepAction::kPick;
  std::string plate;   // the plate picked or placed (its id; "" for a protocol run's one plate)
  int position = -1;   // the instrument's position it was picked from or placed at (-1: none)
  Strategy strategy = Strategy::kCvTf;
  double start_s = 0.0, duration_s = 0.0;
  std::vector<PhaseTime> phases;
  std::vector<std::string> recoveries;
  bool ok = false;
  // Placements, when a referee judged them (simulation); -1 when nobody could.
  double score = -1.0;
  StepOutcome outcome = StepOutcome::kNone;
  std::string error;    // the cause, when not ok
  double dx_mm = 0, dy_mm = 0, dyaw_deg = 0;  // plate vs nest (judged placements that released it)
  bool released = false;   // the referee saw the plate let go at this step (else dx, dy, dyaw mean nothing)
  std::string judgement;   // the referee's reason when a placement scored below 1
};

struct RunRecord {
  int index = 0;
  bool completed = false;
  std::vector<StepRecord> steps;
  double sim_time_s = 0.0;  // loop time the run took
  std::string failure;
};

}  // namespace platehand::fsm::executor
