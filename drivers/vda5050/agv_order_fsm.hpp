#pragma once
// The AGV side of VDA 5050 2.0.0 (sections 6.6-6.11): which orders and instant actions this
// robot takes, in what order it runs their pick and drop actions, and what its state
// message says meanwhile. A pure step(state, event) -> (state, outputs): no clock, no I/O;
// the fleet link (non-RT) feeds it the decoded messages and the executor's results, runs
// the pick or drop it asks for on the station executor, and publishes what it reports.
//
// This robot's terms, inside the protocol:
//   - a node is a lab station (its nodeId the station's name); the base drives between
//     stations as part of each pick or drop, so a node without actions is passed on the way;
//   - pick and drop are node actions with a loadId (the plate's id in the custody journal);
//     stationName, if given, must be the node's, loadType "microplate", lhd "R2";
//   - run (this AGV's own action, in its factsheet) has the instrument at the node run its
//     process on the plate loadId there; it moves no plate, so the load stays as it was;
//   - one plate at a time: a pick while one is held, or a drop of a plate not held, is an
//     orderError, checked against the load the accepted actions leave;
//   - edges carry no actions and none of the optional driving fields; zones are not used;
//   - a running pick or drop is never interrupted mid-motion: cancelOrder asks the executor
//     to stop safely (R1 parked, the plate kept in R2) and finishes when it has;
//   - what the robot holds comes from the executor's custody after every action, never
//     from what the order expected.
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "drivers/vda5050/vda5050_messages.hpp"

namespace platehand::drivers::vda5050 {

enum class StepKind : std::uint8_t { kPick, kDrop, kRun };
const char* to_string(StepKind kind) noexcept;

// One pick, drop or run of an accepted order, in the order it runs.
struct AgvStep {
  std::string action_id;
  StepKind kind = StepKind::kPick;
  std::string node_id;  // = the station
  std::uint32_t node_sequence_id = 0;
  std::string load_id;  // the plate
};

enum class OrderPhase : std::uint8_t {
  kIdle,        // no order, or the last one ended (finished, failed or cancelled)
  kActive,      // an order with released nodes or a horizon left; a step may be running
  kCancelling,  // cancelOrder came while a step ran: waiting for it to stop safely
};
const char* to_string(OrderPhase phase) noexcept;

struct AgvCapabilities {
  std::vector<std::string> stations;  // the node ids this robot serves
  std::string load_position = "R2";
};

struct AgvOrderState {
  OrderPhase phase = OrderPhase::kIdle;
  // The state message's order part: orderId, orderUpdateId, lastNodeId, lastNodeSequenceId,
  // nodeStates, edgeStates, actionStates, loads, paused, errors. The fleet link fills in
  // the header, position, battery and safety before publishing.
  State report;
  std::vector<AgvStep> steps;      // every pick and drop of the order, in sequence
  std::size_t next_step = 0;       // the first not yet started
  std::optional<std::size_t> running;  // the step the executor runs
  std::string cancel_action_id;    // the cancelOrder being served (kCancelling)
  bool cancelled = false;          // the order was cancelled (a second cancel fails)
  std::uint64_t ignored_events = 0;  // step results naming no running step, duplicate orders
};

// Events.
struct OrderReceived {
  Order order;
};
struct MessageMalformed {  // an order or instantActions that did not decode
  std::string topic;       // "order" or "instantActions"
  std::string error;
  std::optional<std::uint32_t> header_id;
};
struct InstantActionsReceived {
  InstantActions actions;
};
struct StepEnded {
  std::string action_id;
  bool ok = false;
  std::optional<std::string> load_held;  // custody after the step: the plate R2 holds, if any
  std::string detail;                    // the executor's outcome, for resultDescription
  bool fatal = false;                    // custody is uncertain: a person must look
};
struct FaultCleared {};  // the operator has told custody again (serve's API)
using AgvEvent = std::variant<OrderReceived, MessageMalformed, InstantActionsReceived, StepEnded, FaultCleared>;

struct AgvOutputs {
  std::optional<AgvStep> start;  // run this pick or drop now
  bool stop_running = false;     // stop the running step safely (cancelOrder)
  bool publish_state = false;
  bool publish_factsheet = false;
};

struct AgvStepResult {
  AgvOrderState state;
  AgvOutputs outputs;
};

AgvStepResult step(const AgvOrderState& state, const AgvEvent& event, const AgvCapabilities& capabilities);

// The load the robot will hold once every accepted step has run as planned.
std::optional<std::string> planned_load(const AgvOrderState& state);

}  // namespace platehand::drivers::vda5050
