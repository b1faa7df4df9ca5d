#include "drivers/vda5050/agv_order_fsm.hpp"

#include <algorithm>
#include <set>

namespace platehand::drivers::vda5050 {

namespace {

constexpr std::size_t kMaxErrors = 32;              // oldest warnings go first
constexpr std::size_t kMaxEndedInstantActions = 32;  // a master polling stateRequest never grows the state

struct Refusal {
  const char* error_type;
  std::string description;
  std::vector<ErrorReference> references;
};

void add_error(State& report, Error error) {
  report.errors.push_back(std::move(error));
  while (report.errors.size() > kMaxErrors) {
    const auto warning = std::find_if(report.errors.begin(), report.errors.end(),
                                      [](const Error& e) { return e.error_level == ErrorLevel::kWarning; });
    if (warning == report.errors.end()) break;
    report.errors.erase(warning);
  }
}

void add_refusal(State& report, const Refusal& r, const Order& order) {
  Error e;
  e.error_type = r.error_type;
  e.error_level = ErrorLevel::kWarning;
  e.error_description = r.description;
  e.error_references = {{"headerId", std::to_string(order.header.header_id)}, {"orderId", order.order_id},
                        {"orderUpdateId", std::to_string(order.order_update_id)}};
  e.error_references.insert(e.error_references.end(), r.references.begin(), r.references.end());
  add_error(report, std::move(e));
}

// A new order clears the warnings of earlier rejections (section 6.6.4); fatal errors stay.
void clear_warnings(State& report) {
  std::erase_if(report.errors, [](const Error& e) { return e.error_level == ErrorLevel::kWarning; });
}

const Error* first_fatal(const State& report) {
  for (const auto& e : report.errors)
    if (e.error_level == ErrorLevel::kFatal) return &e;
  return nullptr;
}

ActionState* action_state(State& report, const std::string& action_id) {
  for (auto& a : report.action_states)
    if (a.action_id == action_id) return &a;
  return nullptr;
}

bool is_station(const AgvCapabilities& caps, const std::string& node_id) {
  return std::find(caps.stations.begin(), caps.stations.end(), node_id) != caps.stations.end();
}

// The graph rules of section 6.6.1: "" or the first broken rule (a validationError).
// `update`: the order has the current orderId (its first node stitches onto the base).
std::string structure_problem(const Order& o, const AgvOrderState& s, bool update) {
  if (o.order_id.empty()) return "order.orderId is empty";
  if (o.nodes.empty()) return "order.nodes: an order needs at least one node";
  if (o.edges.size() != o.nodes.size() - 1)
    return "order.edges: " + std::to_string(o.nodes.size()) + " nodes need " + std::to_string(o.nodes.size() - 1) +
           " edges, got " + std::to_string(o.edges.size());
  if (!o.nodes.front().released) return "order.nodes[0] is not released: an order starts with a base";
  const std::uint32_t first = o.nodes.front().sequence_id;
  bool horizon = false;
  for (std::size_t i = 0; i < o.nodes.size(); ++i) {
    const Node& n = o.nodes[i];
    const std::string at = "order.nodes[" + std::to_string(i) + "]";
    if (n.node_id.empty()) return at + ".nodeId is empty";
    if (n.sequence_id != first + 2 * i)
      return at + ".sequenceId " + std::to_string(n.sequence_id) + ": expected " + std::to_string(first + 2 * i) +
             " (nodes and edges count up by one, alternately)";
    if (n.released && horizon) return at + " is released after an unreleased node or edge";
    if (!n.released) horizon = true;
    if (i + 1 < o.nodes.size()) {
      const Edge& e = o.edges[i];
      const std::string eat = "order.edges[" + std::to_string(i) + "]";
      if (e.sequence_id != first + 2 * i + 1)
        return eat + ".sequenceId " + std::to_string(e.sequence_id) + ": expected " + std::to_string(first + 2 * i + 1);
      if (e.start_node_id != n.node_id || e.end_node_id != o.nodes[i + 1].node_id)
        return eat + " runs " + e.start_node_id + " -> " + e.end_node_id + ", not " + n.node_id + " -> " + o.nodes[i + 1].node_id;
      if (e.released && (!n.released || !o.nodes[i + 1].released)) return eat + " is released but one of its nodes is not";
      if (e.released && horizon) return eat + " is released after an unreleased node";
      if (!e.released) horizon = true;
    }
  }
  std::set<std::string> ids;  // an update's actions must differ from the order's own
  if (update)
    for (const auto& a : s.report.action_states) ids.insert(a.action_id);
  const auto unique = [&](const Action& a, const std::string& at) -> std::string {
    if (a.action_id.empty()) return at + ".actionId is empty";
    if (!ids.insert(a.action_id).second) return at + ".actionId '" + a.action_id + "' is used twice";
    return {};
  };
  // The stitching node of an update repeats actions already known: it is not re-checked.
  for (std::size_t i = update ? 1 : 0; i < o.nodes.size(); ++i)
    for (std::size_t k = 0; k < o.nodes[i].actions.size(); ++k)
      if (auto p = unique(o.nodes[i].actions[k], "order.nodes[" + std::to_string(i) + "].actions[" + std::to_string(k) + "]");
          !p.empty())
        return p;
  for (std::size_t i = 0; i < o.edges.size(); ++i)
    for (std::size_t k = 0; k < o.edges[i].actions.size(); ++k)
      if (auto p = unique(o.edges[i].actions[k], "order.edges[" + std::to_string(i) + "].actions[" + std::to_string(k) + "]");
          !p.empty())
        return p;
  return {};
}

// What this robot cannot do (an orderError naming the fields), from node `first_node` on.
std::optional<Refusal> capability_problem(const Order& o, std::size_t first_node, std::optional<std::string> load,
                                          const AgvCapabilities& caps) {
  if (o.zone_set_id) return Refusal{error_type::kOrder, "this AGV uses no zones", {{"zoneSetId", *o.zone_set_id}}};
  for (const auto& e : o.edges) {
    if (!e.unsupported_fields.empty()) {
      Refusal r{error_type::kOrder, "edge " + e.edge_id + " carries driving fields this AGV does not use", {{"edgeId", e.edge_id}}};
      for (const auto& f : e.unsupported_fields) r.references.push_back({"field", f});
      return r;
    }
    if (!e.actions.empty())
      return Refusal{error_type::kOrder, "edge " + e.edge_id + ": this AGV offers no edge actions",
                     {{"edgeId", e.edge_id}, {"actionId", e.actions.front().action_id}}};
  }
  for (std::size_t i = first_node; i < o.nodes.size(); ++i) {
    const Node& n = o.nodes[i];
    if (!is_station(caps, n.node_id))
      return Refusal{error_type::kOrder, "node " + n.node_id + " is no station of this lab", {{"nodeId", n.node_id}}};
    for (const auto& a : n.actions) {
      const std::vector<ErrorReference> refs = {{"nodeId", n.node_id}, {"actionId", a.action_id}};
      if (a.action_type != action_type::kPick && a.action_type != action_type::kDrop && a.action_type != action_type::kRun)
        return Refusal{error_type::kOrder, "actionType '" + a.action_type + "' is not offered at nodes (pick, drop, run)", refs};
      bool wrong = false;
      const std::string* load_id = a.string_parameter(parameter_key::kLoadId, wrong);
      if (!load_id || load_id->empty() || wrong)
        return Refusal{error_type::kOrder, a.action_type + " needs a loadId string (the plate's id)", refs};
      const std::string* station = a.string_parameter(parameter_key::kStationName, wrong);
      const std::string* load_type = a.string_parameter(parameter_key::kLoadType, wrong);
      const std::string* lhd = a.string_parameter(parameter_key::kLhd, wrong);
      if (wrong) return Refusal{error_type::kOrder, a.action_type + ": stationName, loadType and lhd must be strings", refs};
      if (station && *station != n.node_id)
        return Refusal{error_type::kOrder, "stationName '" + *station + "' is not the node's station " + n.node_id, refs};
      if (load_type && *load_type != kLoadTypeMicroplate)
        return Refusal{error_type::kOrder, "loadType '" + *load_type + "': this AGV carries microplates", refs};
      if (lhd && *lhd != caps.load_position)
        return Refusal{error_type::kOrder, "lhd '" + *lhd + "': this AGV's load handling device is " + caps.load_position, refs};
      if (!n.released) continue;  // horizon actions run only once released, and are checked again then
      if (a.action_type == action_type::kRun) {
        if (load && *load == *load_id) return Refusal{error_type::kOrder, "run of " + *load_id + " while R2 holds it", refs};
      } else if (a.action_type == action_type::kPick) {
        if (load) return Refusal{error_type::kOrder, "pick of " + *load_id + " while " + *load + " is held", refs};
        load = *load_id;
      } else {
        if (!load) return Refusal{error_type::kOrder, "drop of " + *load_id + " with no load", refs};
        if (*load != *load_id) return Refusal{error_type::kOrder, "drop of " + *load_id + " while " + *load + " is held", refs};
        load.reset();
      }
    }
  }
  return std::nullopt;
}

// Appends the order's nodes (from `first_node`) and edges to the state, and the released
// nodes' actions as steps.
void take_nodes(AgvOrderState& s, const Order& o, std::size_t first_node) {
  for (std::size_t i = first_node; i < o.nodes.size(); ++i) {
    const Node& n = o.nodes[i];
    s.report.node_states.push_back({n.node_id, n.sequence_id, n.node_description, n.released});
    if (!n.released) continue;
    for (const auto& a : n.actions) {
      bool wrong = false;
      AgvStep st;
      st.action_id = a.action_id;
      st.kind = a.action_type == action_type::kPick  ? StepKind::kPick
                : a.action_type == action_type::kDrop ? StepKind::kDrop
                                                      : StepKind::kRun;
      st.node_id = n.node_id;
      st.node_sequence_id = n.sequence_id;
      st.load_id = *a.string_parameter(parameter_key::kLoadId, wrong);
      s.steps.push_back(st);
      s.report.action_states.push_back({a.action_id, a.action_type, a.action_description, ActionStatus::kWaiting, {}});
    }
  }
  for (const auto& e : o.edges) s.report.edge_states.push_back({e.edge_id, e.sequence_id, e.edge_description, e.released});
}

// Nodes up to `sequence_id` are behind the robot: the last of them is lastNode.
void traverse_through(State& report, std::uint32_t sequence_id) {
  while (!report.node_states.empty() && report.node_states.front().released && report.node_states.front().sequence_id <= sequence_id) {
    report.last_node_id = report.node_states.front().node_id;
    report.last_node_sequence_id = report.node_states.front().sequence_id;
    report.node_states.erase(report.node_states.begin());
  }
  std::erase_if(report.edge_states, [&](const EdgeState& e) { return e.released && e.sequence_id < sequence_id; });
}

void trim_instant_actions(AgvOrderState& s) {
  // Ended instant actions beyond the cap go first, oldest first; order actions stay.
  std::set<std::string> steps;
  for (const auto& st : s.steps) steps.insert(st.action_id);
  const auto ended_instant = [&](const ActionState& a) {
    return (a.action_status == ActionStatus::kFinished || a.action_status == ActionStatus::kFailed) && !steps.count(a.action_id);
  };
  auto& states = s.report.action_states;
  auto excess = static_cast<std::size_t>(std::count_if(states.begin(), states.end(), ended_instant));
  for (auto it = states.begin(); excess > kMaxEndedInstantActions && it != states.end();) {
    if (ended_instant(*it)) {
      it = states.erase(it);
      --excess;
    } else {
      ++it;
    }
  }
}

// Starts the next step if nothing runs and the robot is not paused; ends the order when its
// base is done and no horizon waits for an update.
void advance(AgvOrderState& s, AgvOutputs& out) {
  if (s.phase != OrderPhase::kActive || s.running) return;
  if (s.next_step < s.steps.size()) {
    if (s.report.paused) return;
    const AgvStep& st = s.steps[s.next_step];
    // Nodes before this one were passed on the way (they had no actions left).
    if (st.node_sequence_id > 0) traverse_through(s.report, st.node_sequence_id - 1);
    s.running = s.next_step++;
    if (ActionState* a = action_state(s.report, st.action_id)) a->action_status = ActionStatus::kRunning;
    out.start = st;
    out.publish_state = true;
    return;
  }
  // The base's remaining action-less nodes are passed; a horizon keeps the order open.
  traverse_through(s.report, UINT32_MAX);
  if (s.report.node_states.empty()) {
    s.report.edge_states.clear();
    s.phase = OrderPhase::kIdle;
  }
}

void fail_waiting_steps(AgvOrderState& s, const std::string& why) {
  for (std::size_t i = s.next_step; i < s.steps.size(); ++i)
    if (ActionState* a = action_state(s.report, s.steps[i].action_id)) {
      a->action_status = ActionStatus::kFailed;
      a->result_description = why;
    }
  s.next_step = s.steps.size();
  s.report.node_states.clear();
  s.report.edge_states.clear();
}

void on_order(AgvOrderState& s, const Order& o, const AgvCapabilities& caps, AgvOutputs& out) {
  out.publish_state = true;  // also for a duplicate: the master control resends when our state was late
  const bool same_order = !s.report.order_id.empty() && o.order_id == s.report.order_id;
  if (same_order && o.order_update_id == s.report.order_update_id) {
    ++s.ignored_events;
    return;
  }
  if (same_order && o.order_update_id < s.report.order_update_id) {
    add_refusal(s.report,
                {error_type::kOrderUpdate, "orderUpdateId " + std::to_string(o.order_update_id) + " is below the current " +
                                               std::to_string(s.report.order_update_id), {}},
                o);
    return;
  }
  if (const std::string p = structure_problem(o, s, same_order); !p.empty()) {
    add_refusal(s.report, {error_type::kValidation, p, {}}, o);
    return;
  }
  if (const Error* fatal = first_fatal(s.report)) {
    add_refusal(s.report, {error_type::kOrder, "a fatal " + fatal->error_type + " stands until the operator clears it", {}}, o);
    return;
  }
  if (same_order) {
    if (s.cancelled) {
      add_refusal(s.report, {error_type::kOrderUpdate, "order " + o.order_id + " was cancelled", {}}, o);
      return;
    }
    // Stitching (section 6.6.2): the update starts at the last node of the current base.
    std::string base_id = s.report.last_node_id;
    std::uint32_t base_seq = s.report.last_node_sequence_id;
    for (const auto& n : s.report.node_states)
      if (n.released) {
        base_id = n.node_id;
        base_seq = n.sequence_id;
      }
    const Node& stitch = o.nodes.front();
    if (stitch.node_id != base_id || stitch.sequence_id != base_seq) {
      add_refusal(s.report,
                  {error_type::kOrderUpdate,
                   "the update starts at " + stitch.node_id + " (" + std::to_string(stitch.sequence_id) +
                       "), not at the base's last node " + base_id + " (" + std::to_string(base_seq) + ")",
                   {{"nodeId", stitch.node_id}}},
                  o);
      return;
    }
    if (auto r = capability_problem(o, 1, planned_load(s), caps)) {
      add_refusal(s.report, *r, o);
      return;
    }
    std::erase_if(s.report.node_states, [](const NodeState& n) { return !n.released; });
    std::erase_if(s.report.edge_states, [](const EdgeState& e) { return !e.released; });
    take_nodes(s, o, 1);
    s.report.order_update_id = o.order_update_id;
    clear_warnings(s.report);
    s.phase = OrderPhase::kActive;
    advance(s, out);
    return;
  }
  if (s.phase != OrderPhase::kIdle) {
    add_refusal(s.report, {error_type::kOrder, "order " + s.report.order_id + " is still running: cancel it first", {}}, o);
    return;
  }
  std::optional<std::string> load;
  if (!s.report.loads.empty()) load = s.report.loads.front().load_id;
  if (auto r = capability_problem(o, 0, load, caps)) {
    add_refusal(s.report, *r, o);
    return;
  }
  s.report.order_id = o.order_id;
  s.report.order_update_id = o.order_update_id;
  s.report.node_states.clear();
  s.report.edge_states.clear();
  s.report.action_states.clear();  // kept until a new order is received (section 6.10.6)
  s.steps.clear();
  s.next_step = 0;
  s.running.reset();
  s.cancelled = false;
  take_nodes(s, o, 0);
  clear_warnings(s.report);
  s.phase = OrderPhase::kActive;
  advance(s, out);
}

void on_instant(AgvOrderState& s, const Action& a, AgvOutputs& out) {
  out.publish_state = true;
  ActionState st{a.action_id, a.action_type, a.action_description, ActionStatus::kFinished, {}};
  const auto warn = [&](const char* type, const std::string& description) {
    st.action_status = ActionStatus::kFailed;
    st.result_description = description;
    add_error(s.report, {type, {{"actionId", a.action_id}}, description, ErrorLevel::kWarning});
  };
  if (a.action_type == action_type::kCancelOrder) {
    if (s.phase == OrderPhase::kIdle || s.cancelled) {
      warn(error_type::kNoOrderToCancel, s.cancelled ? "the order was cancelled already" : "no order to cancel");
    } else {
      fail_waiting_steps(s, "cancelled by " + a.action_id);
      s.cancelled = true;
      if (s.running) {
        s.phase = OrderPhase::kCancelling;
        s.cancel_action_id = a.action_id;
        st.action_status = ActionStatus::kRunning;
        out.stop_running = true;
      } else {
        s.phase = OrderPhase::kIdle;
      }
    }
  } else if (a.action_type == action_type::kStartPause) {
    s.report.paused = true;
  } else if (a.action_type == action_type::kStopPause) {
    s.report.paused = false;
  } else if (a.action_type == action_type::kStateRequest) {
    // publish_state is set
  } else if (a.action_type == action_type::kFactsheetRequest) {
    out.publish_factsheet = true;
  } else {
    warn(error_type::kInstantAction, "instant action '" + a.action_type +
                                         "' is not offered (cancelOrder, startPause, stopPause, stateRequest, factsheetRequest)");
  }
  s.report.action_states.push_back(std::move(st));
  trim_instant_actions(s);
}

void on_step_ended(AgvOrderState& s, const StepEnded& e, AgvOutputs& out) {
  if (!s.running || s.steps[*s.running].action_id != e.action_id) {
    ++s.ignored_events;
    return;
  }
  out.publish_state = true;
  const AgvStep st = s.steps[*s.running];
  s.running.reset();
  traverse_through(s.report, st.node_sequence_id);
  s.report.loads.clear();
  if (e.load_held) s.report.loads.push_back({*e.load_held, kLoadTypeMicroplate, "R2"});
  if (ActionState* a = action_state(s.report, st.action_id)) {
    a->action_status = e.ok ? ActionStatus::kFinished : ActionStatus::kFailed;
    a->result_description = e.detail;
  }
  const auto report_failure = [&] {
    add_error(s.report,
              {st.kind == StepKind::kPick ? error_type::kPick : st.kind == StepKind::kDrop ? error_type::kDrop : error_type::kRun,
               {{"actionId", st.action_id}, {"nodeId", st.node_id}, {"loadId", st.load_id}},
               e.detail,
               e.fatal ? ErrorLevel::kFatal : ErrorLevel::kWarning});
  };
  if (s.phase == OrderPhase::kCancelling) {
    if (ActionState* c = action_state(s.report, s.cancel_action_id)) c->action_status = ActionStatus::kFinished;
    if (!e.ok && e.fatal) report_failure();
    s.cancel_action_id.clear();
    s.phase = OrderPhase::kIdle;
    return;
  }
  if (!e.ok) {
    report_failure();
    fail_waiting_steps(s, "not run: " + st.action_id + " failed");
    s.phase = OrderPhase::kIdle;
    return;
  }
  advance(s, out);
}

}  // namespace

const char* to_string(StepKind kind) noexcept {
  switch (kind) {
    case StepKind::kPick: return "pick";
    case StepKind::kDrop: return "drop";
    case StepKind::kRun: return "run";
  }
  return "?";
}

const char* to_string(OrderPhase phase) noexcept {
  switch (phase) {
    case OrderPhase::kIdle: return "idle";
    case OrderPhase::kActive: return "active";
    case OrderPhase::kCancelling: return "cancelling";
  }
  return "?";
}

std::optional<std::string> planned_load(const AgvOrderState& s) {
  std::optional<std::string> load;
  if (!s.report.loads.empty()) load = s.report.loads.front().load_id;
  const std::size_t from = s.running ? *s.running : s.next_step;
  for (std::size_t i = from; i < s.steps.size(); ++i) {
    if (s.steps[i].kind == StepKind::kPick)
      load = s.steps[i].load_id;
    else if (s.steps[i].kind == StepKind::kDrop)
      load.reset();
  }
  return load;
}

AgvStepResult step(const AgvOrderState& state, const AgvEvent& event, const AgvCapabilities& capabilities) {
  AgvStepResult r{state, {}};
  AgvOrderState& s = r.state;
  AgvOutputs& out = r.outputs;
  std::visit(
      [&](const auto& e) {
        using E = std::decay_t<decltype(e)>;
        if constexpr (std::is_same_v<E, OrderReceived>) {
          on_order(s, e.order, capabilities, out);
        } else if constexpr (std::is_same_v<E, MessageMalformed>) {
          // One validationError stands for the latest malformed message (section 6.6.4.1).
          std::erase_if(s.report.errors, [](const Error& x) { return x.error_type == error_type::kValidation; });
          Error err{error_type::kValidation, {{"topic", e.topic}}, e.error, ErrorLevel::kWarning};
          if (e.header_id) err.error_references.push_back({"headerId", std::to_string(*e.header_id)});
          add_error(s.report, std::move(err));
          out.publish_state = true;
        } else if constexpr (std::is_same_v<E, InstantActionsReceived>) {
          for (const auto& a : e.actions.actions) on_instant(s, a, out);
          advance(s, out);
        } else if constexpr (std::is_same_v<E, StepEnded>) {
          on_step_ended(s, e, out);
        } else if constexpr (std::is_same_v<E, FaultCleared>) {
          std::erase_if(s.report.errors, [](const Error& x) { return x.error_level == ErrorLevel::kFatal; });
          out.publish_state = true;
        }
      },
      event);
  return r;
}

}  // namespace platehand::drivers::vda5050
