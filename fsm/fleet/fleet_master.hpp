#pragma once
// The master control's decisions for a fleet of robots sharing a lab's stations, apart
// from any wire: which robot takes which plate transfer, which stations are reserved to
// whom, and what happens to a transfer when its robot is lost. A pure step(state, event)
// -> (state, outputs); the glue (VDA 5050 over MQTT) turns outputs into orders and the
// robots' state messages into events. Non-RT.
//
// Rules:
//   - a transfer is one plate from one station to another: one order of a pick and a drop,
//     and a run at the destination when its instrument processes the plate there and the
//     robot's factsheet offers the run action (the robot waits for it; the transfer is done
//     when the run has ended well). A robot that offers no run only moves the plate, and
//     the decision says the run was not started; a robot is given transfers once its
//     factsheet is known, or offer_wait_s after its first report;
//   - reservations as Open-RMF's: a station is reserved to one robot from the assignment
//     until that robot has left it (its drop is running, which starts with the drive, or it
//     is reported at another station) or its transfer has ended: its base stands at the
//     dock after the pick. So two robots never contend for a station; a
//     destination also needs a free site (its plates plus those on their way below its
//     sites);
//   - transfers go out in the order requested, once the one they come `after` is done,
//     each to the free robot (online, no order, nothing held) that would finish it first
//     by the cost estimates (drive from where it is, pick visit, drive, drop visit); ties go
//     to the lower robot id. A transfer whose predecessor failed or is stranded fails too;
//   - a robot whose link is lost, or whose state is older than `stale_after_s`, is taken
//     out, and the queue goes to the others. A plate it holds stays reported as held by it
//     (stranded), never assumed elsewhere. A transfer it had not yet reported picked is in
//     doubt: VDA 5050 robots finish their base while disconnected (section 6.2), so the
//     plate may be at its source or in that robot, and the source stays reserved to it;
//   - a robot that comes back is taken from its own report: an order it still runs goes
//     on, a plate it holds is its; with no such order and nothing held, a transfer in
//     doubt goes back to the queue (its pick never happened). A failed pick or drop ends
//     its transfer as failed (the plate where the robot's report puts it); nothing is
//     retried by itself.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace platehand::fsm::fleet {

struct FleetStation {
  std::string name;
  int sites = 1;     // plates it can hold
  int occupied = 0;  // plates there at the start (custody)
};

struct FleetCosts {
  std::map<std::pair<std::string, std::string>, double> drive_s;  // (from, to); a missing pair costs default_drive_s
  double default_drive_s = 30.0;
  double pick_visit_s = 50.0;  // dock, look, touch, pick, retract
  double drop_visit_s = 55.0;
  std::map<std::string, double> run_s;  // by station: its instrument's run (the robot waits there)
  double drive(const std::string& from, const std::string& to) const;
};

struct FleetConfig {
  std::vector<FleetStation> stations;
  std::vector<std::string> robots;  // ids (serial numbers)
  FleetCosts costs;
  double stale_after_s = 65.0;  // VDA 5050 state comes at least every 30 s: two missed, and margin
  // A robot is given transfers once its factsheet says whether it offers the run action, or
  // this long after its first report without one (then as offering none).
  double offer_wait_s = 5.0;
};

struct TransferRequest {
  std::string id;
  std::string plate;
  std::string from;
  std::string to;
  std::string after;  // a transfer that must be done first (the plate's previous hop), or ""
  // The destination's instrument runs its process on the plate once dropped (a processor
  // in the plate's workflow); the transfer is done when that run has ended well.
  bool run_at_destination = false;
};

enum class TransferPhase : std::uint8_t { kQueued, kAssigned, kPicked, kDone, kFailed, kStranded, kInDoubt };
const char* to_string(TransferPhase phase) noexcept;

struct TransferRecord {
  TransferRequest request;
  TransferPhase phase = TransferPhase::kQueued;
  std::string robot;     // assigned to, or holding the plate when stranded
  std::string order_id;  // the order now carrying it ("" queued)
  int attempts = 0;      // orders sent for it
  std::string detail;    // why it failed or is stranded
  double assigned_s = 0.0;
  double picked_s = 0.0;   // its robot first reported the pick done (0: not yet)
  double dropped_s = 0.0;  // ... and the drop, before a run at the destination (0: not yet)
  double ended_s = 0.0;
  bool run_ordered = false;  // its order carries the destination's run (its robot offers run)
};

enum class RobotLink : std::uint8_t { kUnknown, kOnline, kLost };
const char* to_string(RobotLink link) noexcept;

struct RobotRecord {
  std::string id;
  RobotLink link = RobotLink::kUnknown;
  std::string station;                // where its last report put it ("" unknown)
  std::optional<std::string> load;    // the plate it holds by its last report
  std::string order_id;               // the transfer order it runs ("" none)
  double last_report_s = 0.0;
  std::string lost_because;
  std::optional<bool> offers_run;  // by its factsheet; unknown until it has sent one (or offer_wait_s passed)
  double online_since_s = 0.0;
};

struct Reservation {
  std::string station;
  std::string robot;
  std::string transfer;
};

struct FleetState {
  std::vector<RobotRecord> robots;
  std::vector<TransferRecord> transfers;  // in request order
  std::vector<Reservation> reservations;
  std::map<std::string, int> occupied;    // plates at each station, by the robots' reports
  std::uint64_t orders_sent = 0;
};

// What a robot's state says of the fleet's order (the glue reads it from its actions).
// kRunning for the drop means the robot has left the pick's station: the drive is the
// drop's first part.
enum class StepProgress : std::uint8_t { kNotDone, kRunning, kFinished, kFailed };
struct RobotReport {
  std::string robot;
  double now_s = 0.0;
  std::string order_id;    // the robot's current or last order
  StepProgress pick = StepProgress::kNotDone;
  StepProgress drop = StepProgress::kNotDone;
  std::optional<std::string> load;
  std::string station;     // its last node
  std::string detail;      // the failed action's result or error, if any
  StepProgress run = StepProgress::kNotDone;  // the destination's run, when the transfer has one
};
struct RobotConnection {
  std::string robot;
  double now_s = 0.0;
  bool online = false;
};
struct TransfersRequested {
  std::vector<TransferRequest> transfers;
  double now_s = 0.0;
};
struct Tick {
  double now_s = 0.0;
};
// What a robot's factsheet offers (protocolFeatures.agvActions): whether it runs instruments.
struct RobotOffer {
  std::string robot;
  double now_s = 0.0;
  bool offers_run = false;
};
using FleetEvent = std::variant<TransfersRequested, RobotReport, RobotConnection, Tick, RobotOffer>;

struct OrderToSend {
  std::string robot;
  std::string order_id;
  std::string transfer;
  std::string plate;
  std::string from;
  std::string to;
  bool run = false;  // a run action after the drop
};

struct FleetOutputs {
  std::vector<OrderToSend> orders;
  std::vector<std::string> notes;  // one line per decision, for the log and the status page
};

struct FleetStepResult {
  FleetState state;
  FleetOutputs outputs;
};

// The start: every robot unknown (not assigned until its first report), the stations'
// occupancy from the config. Throws std::invalid_argument naming a duplicate or empty id.
FleetState initial_fleet_state(const FleetConfig& config);

// Throws std::invalid_argument naming the transfer whose stations or plate are unknown,
// or whose id repeats.
FleetStepResult step(const FleetState& state, const FleetEvent& event, const FleetConfig& config);

// Estimated seconds for `robot` to carry out `t` from where it is.
double estimate_s(const FleetConfig& config, const RobotRecord& robot, const TransferRequest& t);

bool all_transfers_ended(const FleetState& state);  // done, failed or stranded (in doubt is not ended)

}  // namespace platehand::fsm::fleet
