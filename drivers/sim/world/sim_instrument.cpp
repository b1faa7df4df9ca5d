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

void SimInstrument::set_slot_full(int k, bool full) noexcept {
  if (k < 0 || k >= slots_ || k >= 64) return;
  const std::uint64_t bit = std::uint64_t{1} << k;
  full_ = full ? (full_ | bit) : (full_ & ~bit);
}

InstrumentError SimInstrument::command(InstrumentCommand c, double now_s, int position) noexcept {
  using C = InstrumentCommand;
  const bool hand_over = c == C::kPrepareForInput || c == C::kPrepareForOutput;
  if (hand_over && (position < 0 || position >= slots_ || position >= 64)) return InstrumentError::kNoSuchPosition;
  if (!store_) {
    const InstrumentStepResult r = instrument_step(state_, c);
    if (r.error == InstrumentError::kNone) {
      state_ = r.state;
      if (hand_over) position_ = position;
      if (c == C::kStartRun) run_end_s_ = now_s + run_duration_s_;
    }
    return r.error;
  }
  // A store: its kIdle with the asked slot full is kLoaded for that slot.
  if (c == C::kPrepareForInput && slot_full(position)) return InstrumentError::kNoSuchPosition;
  if (c == C::kPrepareForOutput && !slot_full(position)) return InstrumentError::kNoSuchPosition;
  if (c == C::kStartRun) return InstrumentError::kWrongState;  // a store does not run
  // Its presented plate is one slot's: another slot waits until that one is taken.
  if (c == C::kPrepareForOutput && state_ == InstrumentState::kReadyForOutput && position != position_)
    return InstrumentError::kWrongState;
  const InstrumentState as = c == C::kPrepareForOutput && state_ == InstrumentState::kIdle ? InstrumentState::kLoaded : state_;
  const InstrumentStepResult r = instrument_step(as, c);
  if (r.error != InstrumentError::kNone) return r.error;
  state_ = r.state;
  if (hand_over) position_ = position;
  if (c == C::kLabwareDelivered) {  // into its slot; the nest is free again
    set_slot_full(position_, true);
    state_ = InstrumentState::kIdle;
  } else if (c == C::kLabwareRemoved) {
    set_slot_full(position_, false);
  }
  return r.error;
}

void SimInstrument::tick(double now_s) noexcept {
  if (state_ == InstrumentState::kRunning && now_s >= run_end_s_) command(InstrumentCommand::kRunFinished, now_s);
}

}  // namespace platehand::drivers::sim
