#include "drivers/sim/world/sim_instrument.hpp"

namespace platehand::drivers::sim {

const char* to_string(InstrumentCommand c) noexcept {
  switch (c) {
    case InstrumentCommand::kPrepareForInput: return "PrepareForInput";
    case InstrumentCommand::kLabwareDelivered: return "LabwareDelivered";
    case InstrumentCommand::kStartRun: return "Run";
    case InstrumentCommand::kRunFinished: return "RunFinished";
    case InstrumentCommand::kPrepareForOutput: return "PrepareForOutput";
    case InstrumentCommand::kLabwareRemoved: return "LabwareRemoved";
    case InstrumentCommand::kReportFault: return "ReportFault";
    case InstrumentCommand::kReset: return "Reset";
  }
  return "?";
}

InstrumentStepResult instrument_step(InstrumentState s, InstrumentCommand c) noexcept {
  using S = InstrumentState;
  using C = InstrumentCommand;
  auto ok = [](S next) { return InstrumentStepResult{next, InstrumentError::kNone}; };
  auto reject = [&] { return InstrumentStepResult{s, InstrumentError::kWrongState}; };
  if (c == C::kReportFault) return ok(S::kFault);
  if (c == C::kReset) return s == S::kFault ? ok(S::kIdle) : reject();
  switch (s) {
    case S::kIdle:
      if (c == C::kPrepareForInput) return ok(S::kReadyForInput);
      return reject();
    case S::kReadyForInput:
      if (c == C::kLabwareDelivered) return ok(S::kLoaded);
      if (c == C::kPrepareForInput) return ok(S::kReadyForInput);  // again, after a hand-over the robot gave up
      return reject();
    case S::kLoaded:
      if (c == C::kStartRun) return ok(S::kRunning);
      if (c == C::kPrepareForOutput) return ok(S::kReadyForOutput);  // hand back without running
      return reject();
    case S::kRunning:
      if (c == C::kRunFinished) return ok(S::kLoaded);
      return reject();
    case S::kReadyForOutput:
      if (c == C::kLabwareRemoved) return ok(S::kIdle);
      if (c == C::kPrepareForOutput) return ok(S::kReadyForOutput);  // again, after a pick the robot gave up
      return reject();
    case S::kFault: return reject();
  }
  return reject();
}

InstrumentError SimInstrument::command(InstrumentCommand c, double now_s) noexcept {
  const InstrumentStepResult r = instrument_step(state_, c);
  if (r.error == InstrumentError::kNone) {
    state_ = r.state;
    if (c == InstrumentCommand::kStartRun) run_end_s_ = now_s + run_duration_s_;
  }
  return r.error;
}

void SimInstrument::tick(double now_s) noexcept {
  if (state_ == InstrumentState::kRunning && now_s >= run_end_s_) command(InstrumentCommand::kRunFinished, now_s);
}

}  // namespace platehand::drivers::sim
