#pragma once
// A lab instrument's labware-transfer site, in the manner of SiLA 2's
// LabwareTransferSiteController: PrepareForInput / LabwareDelivered (Receive Plate),
// Run, PrepareForOutput / LabwareRemoved (Give Plate). Non-RT and asynchronous: a call
// starts an operation and returns; status() says when it is done. A call in the wrong
// state is refused with a typed error and changes nothing.
//
// Positions (SiLA's PositionIndex, from 0 here): a processor has one site, position 0.
// A store (storage, discard) has `slots` positions behind one transfer nest, as a plate
// hotel or stacker does: PrepareForOutput(k) presents slot k's plate at the nest,
// LabwareDelivered after PrepareForInput(k) takes the nest's plate into slot k.
#include <cstdint>

#include "hal/lifecycle.hpp"
#include "hal/link_health.hpp"

namespace platehand::hal {

enum class InstrumentState : std::uint8_t { kIdle, kReadyForInput, kLoaded, kRunning, kReadyForOutput, kFault };
enum class InstrumentError : std::uint8_t {
  kNone,
  kWrongState,       // the call is not valid in the instrument's state
  kNoLabware,        // LabwareDelivered, but the instrument's sensor sees no seated plate
  kCommunication,    // the instrument did not answer
  kNoSuchPosition,   // the position is out of range, full (input) or empty (output)
};
// Positions a store reports in InstrumentStatus::slots_full.
inline constexpr int kMaxInstrumentSlots = 64;
const char* to_string(InstrumentState state) noexcept;
const char* to_string(InstrumentError error) noexcept;

struct InstrumentStatus {
  InstrumentState state = InstrumentState::kIdle;
  bool busy = false;                    // an operation (a run) is in progress
  std::int64_t busy_until_ns = 0;       // the instrument's own estimate of when it ends (0: unknown)
  InstrumentError last_error = InstrumentError::kNone;
  std::uint64_t slots_full = 0;         // bit k: position k holds a plate (a presented plate counts as its slot's)
};

class InstrumentInterface : public LifecycleComponent {
 public:
  // All non-RT.
  virtual InstrumentError prepare_for_input(int position) = 0;
  virtual InstrumentError labware_delivered() = 0;
  virtual InstrumentError start_run() = 0;
  virtual InstrumentError prepare_for_output(int position) = 0;
  virtual InstrumentError labware_removed() = 0;
  virtual InstrumentError report_fault() = 0;  // the robot saw something wrong at the site
  virtual InstrumentStatus status() = 0;
  // The link to the instrument (not its state: a faulted instrument that answers is a
  // healthy link). Between calls a driver over a network asks for its status when it has
  // been quiet for a while, so an idle instrument is watched too.
  virtual LinkHealth health() = 0;
};

}  // namespace platehand::hal
