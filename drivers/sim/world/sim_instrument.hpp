#pragma once
// A simulated lab instrument behind a SiLA 2-style labware-transfer-site interface:
// PrepareForInput / LabwareDelivered (Receive Plate), Run, PrepareForOutput /
// LabwareRemoved (Give Plate). A pure step(state, command) -> (state, result); commands
// in the wrong state are rejected with a typed error and change nothing.
#include <cstdint>
#include <utility>

#include "hal/instrument.hpp"

namespace platehand::drivers::sim {

using InstrumentState = hal::InstrumentState;  // the HAL's states, so the driver maps nothing
inline constexpr int kInstrumentStateCount = 6;
enum class InstrumentCommand : std::uint8_t {
  kPrepareForInput, kLabwareDelivered, kStartRun, kRunFinished, kPrepareForOutput, kLabwareRemoved, kReportFault, kReset
};
inline constexpr int kInstrumentCommandCount = 8;
using InstrumentError = hal::InstrumentError;

const char* to_string(InstrumentCommand command) noexcept;

struct InstrumentStepResult {
  InstrumentState state;
  InstrumentError error;
};

InstrumentStepResult instrument_step(InstrumentState state, InstrumentCommand command) noexcept;

// A stateful instrument with a run timer (virtual or real seconds).
class SimInstrument {
 public:
  explicit SimInstrument(double run_duration_s = 0.0) noexcept : run_duration_s_(run_duration_s) {}
  InstrumentError command(InstrumentCommand c, double now_s) noexcept;
  void tick(double now_s) noexcept;  // finishes a run when its time is up
  InstrumentState state() const noexcept { return state_; }
  double run_ends_at_s() const noexcept { return run_end_s_; }
  double run_duration_s() const noexcept { return run_duration_s_; }
  void set_state(InstrumentState s) noexcept { state_ = s; }

 private:
  InstrumentState state_ = InstrumentState::kIdle;
  double run_duration_s_;
  double run_end_s_ = 0.0;
};

}  // namespace platehand::drivers::sim
