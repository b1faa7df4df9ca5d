#include "fsm/fleet/fleet_master.hpp"

#include <algorithm>
#include <limits>
#include <set>
#include <stdexcept>

namespace platehand::fsm::fleet {

namespace {

// The robot's report says the transfer's last action ended well: the drop, or the run after it.
bool finished(const TransferRecord& t, const RobotReport& e) {
  return e.drop == StepProgress::kFinished && (!t.run_ordered || e.run == StepProgress::kFinished);
}

RobotRecord* robot_of(FleetState& s, const std::string& id) {
  for (auto& r : s.robots)
    if (r.id == id) return &r;
  return nullptr;
}

TransferRecord* transfer_of(FleetState& s, const std::string& id) {
  for (auto& t : s.transfers)
    if (t.request.id == id) return &t;
  return nullptr;
}

TransferRecord* transfer_on_order(FleetState& s, const std::string& order_id) {
  if (order_id.empty()) return nullptr;
  for (auto& t : s.transfers)
    if (t.order_id == order_id) return &t;
  return nullptr;
}

const FleetStation* station_of(const FleetConfig& c, const std::string& name) {
  for (const auto& st : c.stations)
    if (st.name == name) return &st;
  return nullptr;
}

bool reserved_to_other(const FleetState& s, const std::string& station, const std::string& robot) {
  return std::any_of(s.reservations.begin(), s.reservations.end(),
                     [&](const Reservation& r) { return r.station == station && r.robot != robot; });
}

void release(FleetState& s, const std::string& station, const std::string& transfer) {
  std::erase_if(s.reservations, [&](const Reservation& r) { return r.station == station && r.transfer == transfer; });
}

void release_all(FleetState& s, const std::string& transfer) {
  std::erase_if(s.reservations, [&](const Reservation& r) { return r.transfer == transfer; });
}

// Plates at `station` plus those on their way there.
int committed(const FleetState& s, const std::string& station) {
  int n = 0;
  if (const auto it = s.occupied.find(station); it != s.occupied.end()) n = it->second;
  for (const auto& t : s.transfers)
    if (t.request.to == station && (t.phase == TransferPhase::kAssigned || t.phase == TransferPhase::kPicked)) ++n;
  return n;
}

bool available(const RobotRecord& r) {
  return r.link == RobotLink::kOnline && r.order_id.empty() && !r.load && r.offers_run.has_value();
}

void take_out(FleetState& s, RobotRecord& r, const std::string& why, double now_s, FleetOutputs& out) {
  if (r.link == RobotLink::kLost) return;
  r.link = RobotLink::kLost;
  r.lost_because = why;
  out.notes.push_back("robot " + r.id + " taken out: " + why);
  TransferRecord* t = transfer_on_order(s, r.order_id);
  if (!t || (t->phase != TransferPhase::kAssigned && t->phase != TransferPhase::kPicked)) return;
  if (r.load && *r.load == t->request.plate) {
    // The plate is in that robot's gripper: it stays there, in every report, until the
    // robot says otherwise.
    t->phase = TransferPhase::kStranded;
    t->detail = "held by lost robot " + r.id + " (" + why + ")";
    t->ended_s = now_s;
    release_all(s, t->request.id);
    out.notes.push_back("transfer " + t->request.id + ": plate " + t->request.plate + " is held by " + r.id);
  } else if (t->phase == TransferPhase::kAssigned) {
    // Not reported picked: the robot may pick it yet. Its source stays reserved to it, its
    // destination is freed.
    t->phase = TransferPhase::kInDoubt;
    t->detail = "robot " + r.id + " lost before its pick was reported: " + t->request.plate + " is at " + t->request.from +
                " or in " + r.id;
    release(s, t->request.to, t->request.id);
    out.notes.push_back("transfer " + t->request.id + " in doubt: " + t->detail);
  } else {
    // Picked by its report, yet not held: the plate is where nobody knows.
    t->phase = TransferPhase::kStranded;
    t->detail = "robot " + r.id + " lost after its pick, holding nothing by its last report";
    t->ended_s = now_s;
    release_all(s, t->request.id);
    out.notes.push_back("transfer " + t->request.id + ": " + t->detail);
  }
}

void assign(FleetState& s, const FleetConfig& c, double now_s, FleetOutputs& out) {
  for (auto& t : s.transfers) {
    if (t.phase != TransferPhase::kQueued) continue;
    if (!t.request.after.empty()) {
      const TransferRecord* before = transfer_of(s, t.request.after);
      if (before->phase == TransferPhase::kFailed || before->phase == TransferPhase::kStranded) {
        t.phase = TransferPhase::kFailed;
        t.ended_s = now_s;
        t.detail = "not sent: " + t.request.after + " before it is " + to_string(before->phase);
        out.notes.push_back("transfer " + t.request.id + " " + t.detail);
        continue;
      }
      if (before->phase != TransferPhase::kDone) continue;
    }
    const FleetStation* to = station_of(c, t.request.to);
    if (committed(s, t.request.to) >= to->sites) continue;  // no free site there yet
    RobotRecord* best = nullptr;
    double best_s = std::numeric_limits<double>::infinity();
    for (auto& r : s.robots) {
      if (!available(r) || reserved_to_other(s, t.request.from, r.id) || reserved_to_other(s, t.request.to, r.id)) continue;
      const double e = estimate_s(c, r, t.request);
      if (e < best_s) {  // robots are in id order: a tie keeps the lower id
        best_s = e;
        best = &r;
      }
    }
    if (!best) continue;
    ++t.attempts;
    t.phase = TransferPhase::kAssigned;
    t.robot = best->id;
    t.order_id = t.request.id + "." + std::to_string(t.attempts);
    t.assigned_s = now_s;
    best->order_id = t.order_id;
    t.run_ordered = t.request.run_at_destination && best->offers_run.value_or(false);
    s.reservations.push_back({t.request.from, best->id, t.request.id});
    s.reservations.push_back({t.request.to, best->id, t.request.id});
    ++s.orders_sent;
    out.orders.push_back({best->id, t.order_id, t.request.id, t.request.plate, t.request.from, t.request.to, t.run_ordered});
    out.notes.push_back("transfer " + t.request.id + " (" + t.request.plate + " " + t.request.from + " -> " + t.request.to +
                        ") to robot " + best->id +
                        (t.request.run_at_destination && !t.run_ordered ? "; it offers no run action: " + t.request.to + "'s run is not started" : ""));
  }
}

void on_report(FleetState& s, const RobotReport& e, double now_s, FleetOutputs& out) {
  RobotRecord* r = robot_of(s, e.robot);
  if (!r) {
    out.notes.push_back("report from unknown robot " + e.robot + " ignored");
    return;
  }
  r->last_report_s = e.now_s;
  r->station = e.station;
  r->load = e.load;
  if (r->link != RobotLink::kOnline) {
    out.notes.push_back("robot " + r->id + (r->link == RobotLink::kLost ? " is back" : " is online") +
                        (e.load ? ", holding " + *e.load : ""));
    r->link = RobotLink::kOnline;
    r->lost_because.clear();
    r->online_since_s = now_s;
  }
  // A transfer in doubt on this robot: its report decides.
  for (auto& d : s.transfers) {
    if (d.phase != TransferPhase::kInDoubt || d.robot != r->id) continue;
    if (e.order_id == d.order_id) {
      // Its order went on while it was away: taken up again, and its progress below.
      d.phase = TransferPhase::kAssigned;
      d.detail.clear();
      s.reservations.push_back({d.request.to, r->id, d.request.id});
      out.notes.push_back("transfer " + d.request.id + " goes on with " + r->id);
    } else if (!e.load) {
      d.phase = TransferPhase::kQueued;  // its pick never happened: the plate is at its source
      d.robot.clear();
      d.order_id.clear();
      d.detail.clear();
      release_all(s, d.request.id);
      r->order_id.clear();
      out.notes.push_back("transfer " + d.request.id + " back in the queue: " + r->id + " came back without it");
    }
  }
  TransferRecord* t = transfer_on_order(s, e.order_id);
  if (!t) {
    // Not one of ours in flight (idle, or an order of before a restart): what it holds counts.
    if (r->order_id == e.order_id) r->order_id.clear();
    return;
  }
  if (t->phase == TransferPhase::kStranded && t->robot == r->id) {
    // Back with the order: the plate is where its report says.
    if (finished(*t, e)) {
      t->phase = TransferPhase::kDone;
      t->ended_s = now_s;
      ++s.occupied[t->request.to];
      r->order_id.clear();
      out.notes.push_back("transfer " + t->request.id + " done by " + r->id + " after it came back");
      return;
    }
    if ((e.drop == StepProgress::kNotDone || e.drop == StepProgress::kRunning) && e.pick != StepProgress::kFailed &&
        e.load == t->request.plate) {
      t->phase = TransferPhase::kPicked;
      t->detail.clear();
      r->order_id = t->order_id;
      s.reservations.push_back({t->request.to, r->id, t->request.id});
      out.notes.push_back("transfer " + t->request.id + " resumed by " + r->id);
    }
  }
  if (t->robot != r->id) return;
  if (t->phase == TransferPhase::kAssigned && e.pick == StepProgress::kFinished) {
    t->phase = TransferPhase::kPicked;
    t->picked_s = now_s;
    if (auto it = s.occupied.find(t->request.from); it != s.occupied.end() && it->second > 0) --it->second;
    out.notes.push_back("transfer " + t->request.id + ": " + t->request.plate + " picked at " + t->request.from);
  }
  if (t->phase == TransferPhase::kPicked && e.drop == StepProgress::kFinished && t->dropped_s == 0.0) t->dropped_s = now_s;
  // The source stays reserved until the robot has left it: its base stands at the
  // source's dock after the pick, until the drop's drive begins.
  if (t->phase == TransferPhase::kPicked &&
      (e.drop != StepProgress::kNotDone || (!e.station.empty() && e.station != t->request.from)))
    release(s, t->request.from, t->request.id);
  const bool run_failed = t->run_ordered && e.drop == StepProgress::kFinished && e.run == StepProgress::kFailed;
  if ((t->phase == TransferPhase::kAssigned || t->phase == TransferPhase::kPicked) &&
      (e.pick == StepProgress::kFailed || e.drop == StepProgress::kFailed || run_failed)) {
    t->phase = TransferPhase::kFailed;
    t->ended_s = now_s;
    t->detail = std::string(e.pick == StepProgress::kFailed ? "pick failed" : e.drop == StepProgress::kFailed ? "drop failed" : "run failed") +
                (e.detail.empty() ? "" : ": " + e.detail) + (e.load ? "; " + *e.load + " is held by " + r->id : "") +
                (run_failed ? "; " + t->request.plate + " is at " + t->request.to : "");
    if (run_failed) ++s.occupied[t->request.to];  // dropped there before the run failed
    release_all(s, t->request.id);
    r->order_id.clear();
    out.notes.push_back("transfer " + t->request.id + " failed: " + t->detail);
    return;
  }
  if (t->phase == TransferPhase::kPicked && finished(*t, e)) {
    t->phase = TransferPhase::kDone;
    t->ended_s = now_s;
    release_all(s, t->request.id);
    ++s.occupied[t->request.to];
    r->order_id.clear();
    out.notes.push_back("transfer " + t->request.id + " done by " + r->id);
  }
}

}  // namespace

double FleetCosts::drive(const std::string& from, const std::string& to) const {
  if (from == to) return 0.0;
  if (const auto it = drive_s.find({from, to}); it != drive_s.end()) return it->second;
  return default_drive_s;
}

const char* to_string(TransferPhase p) noexcept {
  switch (p) {
    case TransferPhase::kQueued: return "queued";
    case TransferPhase::kAssigned: return "assigned";
    case TransferPhase::kPicked: return "picked";
    case TransferPhase::kDone: return "done";
    case TransferPhase::kFailed: return "failed";
    case TransferPhase::kStranded: return "stranded";
    case TransferPhase::kInDoubt: return "in doubt";
  }
  return "?";
}

const char* to_string(RobotLink l) noexcept {
  switch (l) {
    case RobotLink::kUnknown: return "unknown";
    case RobotLink::kOnline: return "online";
    case RobotLink::kLost: return "lost";
  }
  return "?";
}

double estimate_s(const FleetConfig& c, const RobotRecord& r, const TransferRequest& t) {
  const double to_source = r.station.empty() ? c.costs.default_drive_s : c.costs.drive(r.station, t.from);
  double run = 0.0;
  if (t.run_at_destination)
    if (const auto it = c.costs.run_s.find(t.to); it != c.costs.run_s.end()) run = it->second;
  return to_source + c.costs.pick_visit_s + c.costs.drive(t.from, t.to) + c.costs.drop_visit_s + run;
}

FleetState initial_fleet_state(const FleetConfig& c) {
  FleetState s;
  std::set<std::string> seen;
  for (const auto& id : c.robots) {
    if (id.empty()) throw std::invalid_argument("fleet robots: an empty robot id");
    if (!seen.insert(id).second) throw std::invalid_argument("fleet robots: '" + id + "' appears twice");
    RobotRecord r;
    r.id = id;
    s.robots.push_back(r);
  }
  std::sort(s.robots.begin(), s.robots.end(), [](const RobotRecord& a, const RobotRecord& b) { return a.id < b.id; });
  seen.clear();
  for (const auto& st : c.stations) {
    if (st.name.empty() || !seen.insert(st.name).second)
      throw std::invalid_argument("fleet stations: '" + st.name + "' is empty or appears twice");
    if (st.sites < 1 || st.occupied < 0 || st.occupied > st.sites)
      throw std::invalid_argument("fleet station " + st.name + ": sites must be >= 1 and occupied in [0, sites]");
    s.occupied[st.name] = st.occupied;
  }
  return s;
}

FleetStepResult step(const FleetState& state, const FleetEvent& event, const FleetConfig& config) {
  FleetStepResult r{state, {}};
  FleetState& s = r.state;
  FleetOutputs& out = r.outputs;
  double now_s = 0.0;
  std::visit(
      [&](const auto& e) {
        using E = std::decay_t<decltype(e)>;
        now_s = e.now_s;
        if constexpr (std::is_same_v<E, TransfersRequested>) {
          for (const auto& t : e.transfers) {
            const std::string at = "transfer '" + t.id + "'";
            if (t.id.empty()) throw std::invalid_argument("a transfer without an id");
            if (transfer_of(s, t.id)) throw std::invalid_argument(at + ": the id is used already");
            if (t.plate.empty()) throw std::invalid_argument(at + ": plate is empty");
            if (!station_of(config, t.from)) throw std::invalid_argument(at + ": from '" + t.from + "' is no station");
            if (!station_of(config, t.to)) throw std::invalid_argument(at + ": to '" + t.to + "' is no station");
            if (t.from == t.to) throw std::invalid_argument(at + ": from and to are the same station");
            if (!t.after.empty()) {
              const TransferRecord* before = transfer_of(s, t.after);
              if (!before) throw std::invalid_argument(at + ": after '" + t.after + "' is no transfer requested before it");
              if (before->request.plate != t.plate || before->request.to != t.from)
                throw std::invalid_argument(at + ": after '" + t.after + "', which does not bring " + t.plate + " to " + t.from);
            }
            s.transfers.push_back({t, TransferPhase::kQueued, "", "", 0, "", 0.0, 0.0});
          }
        } else if constexpr (std::is_same_v<E, RobotReport>) {
          on_report(s, e, e.now_s, out);
        } else if constexpr (std::is_same_v<E, RobotConnection>) {
          RobotRecord* rr = robot_of(s, e.robot);
          if (!rr) return;
          if (!e.online) take_out(s, *rr, "its connection broke", e.now_s, out);
          // Online again counts from its next state report, which says what it holds.
        } else if constexpr (std::is_same_v<E, RobotOffer>) {
          RobotRecord* rr = robot_of(s, e.robot);
          if (!rr) return;
          if (rr->offers_run != e.offers_run)
            out.notes.push_back("robot " + rr->id + "'s factsheet " + (e.offers_run ? "offers" : "offers no") + " run action");
          rr->offers_run = e.offers_run;
        }
      },
      event);
  for (auto& rr : s.robots) {
    if (rr.link == RobotLink::kOnline && now_s - rr.last_report_s > config.stale_after_s)
      take_out(s, rr, "no state for " + std::to_string(static_cast<int>(now_s - rr.last_report_s)) + " s", now_s, out);
    if (rr.link == RobotLink::kOnline && !rr.offers_run && now_s - rr.online_since_s >= config.offer_wait_s) {
      rr.offers_run = false;
      out.notes.push_back("robot " + rr.id + " sent no factsheet in " + std::to_string(static_cast<int>(config.offer_wait_s)) +
                          " s: it is given transfers without run actions");
    }
  }
  assign(s, config, now_s, out);
  return r;
}

bool all_transfers_ended(const FleetState& s) {
  return std::all_of(s.transfers.begin(), s.transfers.end(), [](const TransferRecord& t) {
    return t.phase == TransferPhase::kDone || t.phase == TransferPhase::kFailed || t.phase == TransferPhase::kStranded;
  });
}

}  // namespace platehand::fsm::fleet
