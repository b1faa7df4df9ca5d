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

// A stateful instrument with a run timer (virtual or real seconds). A store (storage,
// discard) keeps plates in `slots` positions behind its one transfer nest: in kIdle a
// PrepareForOutput(k) of a full slot presents it (kReadyForOutput), and LabwareDelivered
// after PrepareForInput(k) stores the nest's plate in slot k (back to kIdle). A
// processor has position 0 only. A position out of range, full for input or empty for
// output is refused (kNoSuchPosition) and changes nothing.
class SimInstrument {
 public:
  explicit SimInstrument(double run_duration_s = 0.0, int slots = 1, bool store = false) noexcept
      : run_duration_s_(run_duration_s), slots_(slots), store_(store) {}
  InstrumentError command(InstrumentCommand c, double now_s, int position = 0) noexcept;
  void tick(double now_s) noexcept;  // finishes a run when its time is up
  InstrumentState state() const noexcept { return state_; }
  double run_ends_at_s() const noexcept { return run_end_s_; }
  double run_duration_s() const noexcept { return run_duration_s_; }
  void set_state(InstrumentState s) noexcept { state_ = s; }
  bool is_store() const noexcept { return store_; }
  int slots() const noexcept { return slots_; }
  std::uint64_t slots_full() const noexcept { return full_; }
  bool slot_full(int k) const noexcept { return k >= 0 && k < slots_ && ((full_ >> k) & 1u); }
  void set_slot_full(int k, bool full) noexcept;
  int position() const noexcept { return position_; }  // of the hand-over under way

 private:
  InstrumentState state_ = InstrumentState::kIdle;
  double run_duration_s_;
  double run_end_s_ = 0.0;
  int slots_ = 1;
  bool store_ = false;
  std::uint64_t full_ = 0;
  int position_ = 0;
};

}  // namespace platehand::drivers::sim
