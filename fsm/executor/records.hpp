#pragma once
// What a station visit and a protocol run leave behind: the `run --json` shape.
#include <string>
#include <vector>

namespace platehand::fsm::executor {

struct PhaseTime {
  std::string state;
  double seconds = 0.0;
};

struct StepRecord {
  int run = 0;
  std::string station, instrument, action, strategy;
  double start_s = 0.0, duration_s = 0.0;
  std::vector<PhaseTime> phases;
  std::vector<std::string> recoveries;
  bool ok = false;
  // Placements, when a referee judged them (simulation); -1 when nobody could.
  double score = -1.0;
  std::string outcome;  // success / minor_misalignment / failure / placed / picked / ran / safe_stop / refused (custody and R2's gripper disagree)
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
