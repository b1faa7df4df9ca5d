#pragma once
// The next transfer for a one-plate robot in a lab of capacity-limited sites: a blocking
// job shop with the robot as the one mover (in the spirit of ARChemist's lazy scheduler:
// a plate moves only when its next site has room, decided as late as it can be).
//
// - Never deadlocks: a transfer is chosen only if, after it, every plate can still finish
//   (a search for a completion order over the sites' capacities; see is_completable).
//   A plate is picked only if its next site is free; the robot carries it straight there.
// - Dispatching: the safe transfers are ranked by when their pick can start (a plate
//   still running counts from when its run ends), then by when they end, then the plate
//   further along its route first, then the lower plate index. For batches of up to
//   kPilotMaxPlates, each of the best kPilotCandidates is followed by the rank rule to
//   the end and the one that finishes first is taken (a pilot method); larger batches
//   take the first. So the choice is deterministic for a given state.
// - kSequential is the study's way, the baseline: one plate at a time, start to end, each
//   visit after the step before it (the instrument's run included) has ended.
//
// Pure functions of their arguments; non-RT (called between jobs).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fsm/scheduler/lab_model.hpp"

namespace platehand::fsm::scheduler {

struct PlateState {
  int stage = 0;          // at route[stage]
  double ready_s = 0.0;   // its run there ends (it can be picked) at this time
};

struct LabState {
  double now_s = 0.0;                // the robot is free from this time
  SiteIndex robot_site = 0;          // the station the robot is at
  std::vector<PlateState> plates;    // per plate of the batch
  std::vector<int> occupancy;        // plates at each site
  std::vector<std::uint8_t> known;   // per site: the robot has localised it before
};

// All plates at route[0], ready at 0; the robot at the lab's start site, knowing nothing.
// Throws std::invalid_argument (validate).
LabState initial_state(const LabModel& lab, const Batch& batch);

bool plate_done(const Batch& batch, const LabState& state, PlateIndex p) noexcept;
bool all_done(const Batch& batch, const LabState& state) noexcept;

// One transfer as the timing model runs it: the robot drives to `from` (also when it is
// there: the executor drives to the waypoint at every visit), docks and looks, waits for
// the plate's run to end, touches if it must (never a running instrument), picks, drives
// to `to`, docks, localises and places.
struct Transfer {
  PlateIndex plate = -1;
  SiteIndex from = -1, to = -1;
  double start_s = 0.0;       // the robot leaves
  double arrive_s = 0.0;      // docked and looked at `from`
  double ready_s = 0.0;       // the plate's run there ends
  double pick_start_s = 0.0;  // after its arrival and the plate's run, whichever is later
  double pick_end_s = 0.0;
  double place_start_s = 0.0;
  double end_s = 0.0;         // place and retract done; the plate's run at `to` starts
};

enum class Policy { kDispatch, kSequential };
inline constexpr int kPilotMaxPlates = 16;
inline constexpr std::size_t kPilotCandidates = 4;
const char* to_string(Policy policy) noexcept;

// Times of moving plate p to its next site from `state` (the plate must not be done).
// kSequential starts the visit only when the plate's run has ended, as the executor runs a
// protocol today; kDispatch lets the robot drive, dock and look while it runs.
Transfer plan_transfer(const LabModel& lab, const Batch& batch, const LabState& state, PlateIndex p,
                       Policy policy = Policy::kDispatch) noexcept;
// The state after the transfer (the plate at its next site, running there).
void apply(const LabModel& lab, const Batch& batch, const Transfer& transfer, LabState& state) noexcept;

// Whether every plate can still reach the end of its route by some order of moves, each
// into a site with room (times aside). A search that tries the plates furthest along
// first; at most `max_nodes` states are visited, beyond which the answer is false (the
// caller then keeps to a move already known safe).
bool is_completable(const LabModel& lab, const Batch& batch, const LabState& state, int max_nodes = 20000);

enum class DecisionKind {
  kTransfer,  // do `transfer`
  kDone,      // every plate is at the end of its route
  kBlocked,   // no plate can move: only from a state that was not completable to begin with
};
const char* to_string(DecisionKind kind) noexcept;

struct Decision {
  DecisionKind kind = DecisionKind::kBlocked;
  Transfer transfer;
  int candidates = 0;  // transfers that were possible and safe
};

Decision next_transfer(const LabModel& lab, const Batch& batch, const LabState& state, Policy policy = Policy::kDispatch);

}  // namespace platehand::fsm::scheduler
