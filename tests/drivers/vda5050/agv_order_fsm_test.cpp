// The AGV's order handling, state by event: every (phase, event) pair below, and the
// rejections of section 6.6.4 each with its errorType and no step started.
#include "drivers/vda5050/agv_order_fsm.hpp"

#include <gtest/gtest.h>

#include "tests/drivers/vda5050/vda5050_fixtures.hpp"

namespace platehand::drivers::vda5050 {
namespace {

using namespace testing;  // NOLINT: the fixtures

const AgvCapabilities kCaps = lab_stations();

AgvStepResult feed(const AgvOrderState& s, const AgvEvent& e) { return step(s, e, kCaps); }

const ActionState& status_of(const AgvOrderState& s, const std::string& id) {
  for (const auto& a : s.report.action_states)
    if (a.action_id == id) return a;
  static const ActionState kNone{"(none)", "", "", ActionStatus::kWaiting, ""};
  ADD_FAILURE() << "no actionState " << id;
  return kNone;
}

bool has_error(const AgvOrderState& s, const char* type) {
  for (const auto& e : s.report.errors)
    if (e.error_type == type) return true;
  return false;
}

// The phases the tests start from.
AgvOrderState idle() { return {}; }
Order transfer(const std::string& id = "o1") {
  return order(id, 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {drop("a2", "P1")}}});
}
AgvOrderState running() {  // a1 runs (the pick at pipetting)
  return feed(idle(), OrderReceived{transfer()}).state;
}
AgvOrderState paused_between() {  // a1 done, paused before a2
  auto s = feed(running(), InstantActionsReceived{instant(action_type::kStartPause, "p1")}).state;
  return feed(s, StepEnded{"a1", true, "P1", "placement 1", false}).state;
}
AgvOrderState waiting_for_update() {  // the base done, a horizon node left
  Order o = order("o1", 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {}, false}});
  auto s = feed(idle(), OrderReceived{o}).state;
  return feed(s, StepEnded{"a1", true, "P1", "", false}).state;
}
AgvOrderState cancelling() { return feed(running(), InstantActionsReceived{instant(action_type::kCancelOrder, "c1")}).state; }
AgvOrderState finished() {
  auto s = feed(running(), StepEnded{"a1", true, "P1", "", false}).state;
  return feed(s, StepEnded{"a2", true, std::nullopt, "", false}).state;
}

TEST(AgvOrderFsm, IdleTakesAValidOrderAndStartsItsFirstPick) {
  const auto r = feed(idle(), OrderReceived{transfer()});
  EXPECT_EQ(r.state.phase, OrderPhase::kActive);
  ASSERT_TRUE(r.outputs.start);
  EXPECT_EQ(r.outputs.start->action_id, "a1");
  EXPECT_EQ(r.outputs.start->kind, StepKind::kPick);
  EXPECT_EQ(r.outputs.start->node_id, "pipetting");
  EXPECT_EQ(r.outputs.start->load_id, "P1");
  EXPECT_TRUE(r.outputs.publish_state);
  EXPECT_EQ(status_of(r.state, "a1").action_status, ActionStatus::kRunning);
  EXPECT_EQ(status_of(r.state, "a2").action_status, ActionStatus::kWaiting);
  EXPECT_EQ(r.state.report.order_id, "o1");
  EXPECT_EQ(r.state.report.node_states.size(), 2u);
  EXPECT_EQ(r.state.report.edge_states.size(), 1u);
}

TEST(AgvOrderFsm, ActiveRunsStepsInOrderAndFinishesTheOrder) {
  auto r = feed(running(), StepEnded{"a1", true, "P1", "placement 1", false});
  ASSERT_TRUE(r.outputs.start);
  EXPECT_EQ(r.outputs.start->action_id, "a2");
  EXPECT_EQ(r.state.report.last_node_id, "pipetting");
  EXPECT_EQ(r.state.report.last_node_sequence_id, 0u);
  ASSERT_EQ(r.state.report.loads.size(), 1u);
  EXPECT_EQ(r.state.report.loads[0].load_id, "P1");
  EXPECT_EQ(status_of(r.state, "a1").action_status, ActionStatus::kFinished);
  EXPECT_EQ(status_of(r.state, "a1").result_description, "placement 1");
  r = feed(r.state, StepEnded{"a2", true, std::nullopt, "", false});
  EXPECT_FALSE(r.outputs.start);
  EXPECT_EQ(r.state.phase, OrderPhase::kIdle);
  EXPECT_TRUE(r.state.report.node_states.empty());
  EXPECT_TRUE(r.state.report.edge_states.empty());
  EXPECT_TRUE(r.state.report.loads.empty());
  EXPECT_EQ(r.state.report.last_node_id, "sealer");
  EXPECT_EQ(r.state.report.last_node_sequence_id, 2u);
}

TEST(AgvOrderFsm, TheLoadIsWhatCustodySaysNotWhatTheOrderPlanned) {
  // The pick "succeeded" by the executor's outcome, but custody says R2 holds nothing.
  const auto r = feed(running(), StepEnded{"a1", true, std::nullopt, "", false});
  EXPECT_TRUE(r.state.report.loads.empty());
}

TEST(AgvOrderFsm, AFailedStepFailsTheRestReportsItsErrorAndEndsTheOrder) {
  const auto r = feed(running(), StepEnded{"a1", false, std::nullopt, "no plate at pipetting", false});
  EXPECT_EQ(r.state.phase, OrderPhase::kIdle);
  EXPECT_FALSE(r.outputs.start);
  EXPECT_EQ(status_of(r.state, "a1").action_status, ActionStatus::kFailed);
  EXPECT_EQ(status_of(r.state, "a2").action_status, ActionStatus::kFailed);
  ASSERT_TRUE(has_error(r.state, error_type::kPick));
  EXPECT_EQ(r.state.report.errors.back().error_level, ErrorLevel::kWarning);
  EXPECT_TRUE(r.state.report.node_states.empty());
}

TEST(AgvOrderFsm, AFatalFailureRefusesOrdersUntilTheOperatorClearsIt) {
  auto s = feed(running(), StepEnded{"a1", false, std::nullopt, "custody unknown", true}).state;
  ASSERT_EQ(s.report.errors.back().error_level, ErrorLevel::kFatal);
  auto r = feed(s, OrderReceived{transfer("o2")});
  EXPECT_FALSE(r.outputs.start);
  EXPECT_EQ(r.state.report.order_id, "o1");
  EXPECT_TRUE(has_error(r.state, error_type::kOrder));
  s = feed(r.state, FaultCleared{}).state;
  r = feed(s, OrderReceived{transfer("o2")});
  ASSERT_TRUE(r.outputs.start);
  EXPECT_EQ(r.state.report.order_id, "o2");
  EXPECT_TRUE(r.state.report.errors.empty()) << "the rejection's warning goes with the accepted order";
}

TEST(AgvOrderFsm, AStepResultNamingNoRunningStepIsIgnored) {
  for (const auto& s : {idle(), running(), paused_between(), waiting_for_update(), finished()}) {
    const auto r = feed(s, StepEnded{"zz", true, std::nullopt, "", false});
    EXPECT_FALSE(r.outputs.start);
    EXPECT_FALSE(r.outputs.publish_state);
    EXPECT_EQ(r.state.ignored_events, s.ignored_events + 1);
    EXPECT_EQ(r.state.report.loads.size(), s.report.loads.size());
  }
}

TEST(AgvOrderFsm, PauseHoldsTheNextStepAndResumeStartsIt) {
  const AgvOrderState s = paused_between();
  EXPECT_TRUE(s.report.paused);
  EXPECT_FALSE(s.running);
  EXPECT_EQ(status_of(s, "p1").action_status, ActionStatus::kFinished);
  EXPECT_EQ(status_of(s, "a2").action_status, ActionStatus::kWaiting);
  const auto r = feed(s, InstantActionsReceived{instant(action_type::kStopPause, "p2")});
  EXPECT_FALSE(r.state.report.paused);
  ASSERT_TRUE(r.outputs.start);
  EXPECT_EQ(r.outputs.start->action_id, "a2");
}

TEST(AgvOrderFsm, PauseLetsTheRunningStepEnd) {
  const auto r = feed(running(), InstantActionsReceived{instant(action_type::kStartPause, "p1")});
  EXPECT_TRUE(r.state.report.paused);
  EXPECT_FALSE(r.outputs.stop_running);
  EXPECT_EQ(status_of(r.state, "a1").action_status, ActionStatus::kRunning);
}

TEST(AgvOrderFsm, APausedRobotTakesAnOrderButStartsNothing) {
  const auto s = feed(idle(), InstantActionsReceived{instant(action_type::kStartPause, "p1")}).state;
  const auto r = feed(s, OrderReceived{transfer()});
  EXPECT_EQ(r.state.phase, OrderPhase::kActive);
  EXPECT_FALSE(r.outputs.start);
  EXPECT_EQ(status_of(r.state, "a1").action_status, ActionStatus::kWaiting);
}

TEST(AgvOrderFsm, CancelWhileAStepRunsStopsItSafelyThenFinishes) {
  const AgvOrderState s = cancelling();
  EXPECT_EQ(s.phase, OrderPhase::kCancelling);
  EXPECT_EQ(status_of(s, "c1").action_status, ActionStatus::kRunning);
  EXPECT_EQ(status_of(s, "a2").action_status, ActionStatus::kFailed);
  EXPECT_TRUE(s.report.node_states.empty());
  const auto first = feed(running(), InstantActionsReceived{instant(action_type::kCancelOrder, "c1")});
  EXPECT_TRUE(first.outputs.stop_running);
  EXPECT_FALSE(first.outputs.start);
  // The executor stopped with the plate in R2: the state says so, the cancel is finished.
  const auto r = feed(s, StepEnded{"a1", false, "P1", "stopped by request", false});
  EXPECT_EQ(r.state.phase, OrderPhase::kIdle);
  EXPECT_EQ(status_of(r.state, "c1").action_status, ActionStatus::kFinished);
  EXPECT_EQ(status_of(r.state, "a1").action_status, ActionStatus::kFailed);
  ASSERT_EQ(r.state.report.loads.size(), 1u);
  EXPECT_EQ(r.state.report.loads[0].load_id, "P1");
  EXPECT_FALSE(has_error(r.state, error_type::kPick)) << "a requested stop is no pick error";
  EXPECT_EQ(r.state.report.order_id, "o1") << "orderId and orderUpdateId are kept (6.6.3)";
}

TEST(AgvOrderFsm, CancelBetweenStepsFinishesAtOnce) {
  const auto r = feed(paused_between(), InstantActionsReceived{instant(action_type::kCancelOrder, "c1")});
  EXPECT_EQ(r.state.phase, OrderPhase::kIdle);
  EXPECT_FALSE(r.outputs.stop_running);
  EXPECT_EQ(status_of(r.state, "c1").action_status, ActionStatus::kFinished);
  EXPECT_EQ(status_of(r.state, "a2").action_status, ActionStatus::kFailed);
}

TEST(AgvOrderFsm, CancelWithNoOrderFailsWithNoOrderToCancel) {
  for (const auto& s : {idle(), finished(), cancelling()}) {
    const auto r = feed(s, InstantActionsReceived{instant(action_type::kCancelOrder, "c9")});
    EXPECT_EQ(status_of(r.state, "c9").action_status, ActionStatus::kFailed);
    ASSERT_TRUE(has_error(r.state, error_type::kNoOrderToCancel));
    const Error& e = r.state.report.errors.back();
    EXPECT_EQ(e.error_level, ErrorLevel::kWarning);
    ASSERT_FALSE(e.error_references.empty());
    EXPECT_EQ(e.error_references[0].reference_key, "actionId");
    EXPECT_EQ(e.error_references[0].reference_value, "c9");
    EXPECT_FALSE(r.outputs.stop_running);
  }
}

TEST(AgvOrderFsm, CancelWhileWaitingForAnUpdateEndsTheOrder) {
  const auto r = feed(waiting_for_update(), InstantActionsReceived{instant(action_type::kCancelOrder, "c1")});
  EXPECT_EQ(r.state.phase, OrderPhase::kIdle);
  EXPECT_TRUE(r.state.report.node_states.empty());
  EXPECT_EQ(status_of(r.state, "c1").action_status, ActionStatus::kFinished);
}

TEST(AgvOrderFsm, StateAndFactsheetRequestsAreAnsweredInEveryPhase) {
  for (const auto& s : {idle(), running(), paused_between(), waiting_for_update(), cancelling(), finished()}) {
    auto r = feed(s, InstantActionsReceived{instant(action_type::kStateRequest, "s1")});
    EXPECT_TRUE(r.outputs.publish_state);
    EXPECT_EQ(status_of(r.state, "s1").action_status, ActionStatus::kFinished);
    EXPECT_EQ(r.state.phase, s.phase);
    r = feed(s, InstantActionsReceived{instant(action_type::kFactsheetRequest, "f1")});
    EXPECT_TRUE(r.outputs.publish_factsheet);
    EXPECT_EQ(r.state.phase, s.phase);
  }
}

TEST(AgvOrderFsm, AnInstantActionNotOfferedFailsWithAWarningInEveryPhase) {
  for (const auto& s : {idle(), running(), paused_between(), waiting_for_update(), cancelling(), finished()}) {
    const auto r = feed(s, InstantActionsReceived{instant("startCharging", "x1")});
    EXPECT_EQ(status_of(r.state, "x1").action_status, ActionStatus::kFailed);
    EXPECT_TRUE(has_error(r.state, error_type::kInstantAction));
    EXPECT_EQ(r.state.phase, s.phase);
    EXPECT_FALSE(r.outputs.start.has_value() && s.running.has_value());
  }
}

TEST(AgvOrderFsm, AMalformedMessageIsOneValidationErrorInEveryPhase) {
  for (const auto& s : {idle(), running(), paused_between(), waiting_for_update(), cancelling(), finished()}) {
    auto r = feed(s, MessageMalformed{"order", "order.nodes: must be an array", 7u});
    r = feed(r.state, MessageMalformed{"instantActions", "instantActions: not JSON", std::nullopt});
    int count = 0;
    for (const auto& e : r.state.report.errors) count += e.error_type == std::string(error_type::kValidation);
    EXPECT_EQ(count, 1) << "the latest stands for all";
    EXPECT_EQ(r.state.phase, s.phase);
    EXPECT_EQ(r.state.running, s.running);
    EXPECT_FALSE(r.outputs.start);
  }
}

TEST(AgvOrderFsm, ANewOrderWhileOneRunsIsAnOrderError) {
  for (const auto& s : {running(), paused_between(), waiting_for_update(), cancelling()}) {
    const auto r = feed(s, OrderReceived{transfer("o2")});
    EXPECT_TRUE(has_error(r.state, error_type::kOrder));
    EXPECT_EQ(r.state.report.order_id, "o1");
    EXPECT_FALSE(r.outputs.start);
    EXPECT_EQ(r.state.steps.size(), s.steps.size());
  }
}

TEST(AgvOrderFsm, AFinishedRobotTakesTheNextOrder) {
  const auto r = feed(finished(), OrderReceived{order("o2", 0, {{"sealer", {pick("b1", "P1")}}, {"reader", {drop("b2", "P1")}}})});
  ASSERT_TRUE(r.outputs.start);
  EXPECT_EQ(r.outputs.start->action_id, "b1");
  EXPECT_EQ(r.state.report.action_states.size(), 2u) << "the old order's actionStates go";
}

TEST(AgvOrderFsm, TheSameOrderTwiceIsIgnoredAndALowerUpdateIsAnOrderUpdateError) {
  for (const auto& s : {running(), paused_between(), waiting_for_update(), finished()}) {
    auto r = feed(s, OrderReceived{transfer()});
    EXPECT_EQ(r.state.ignored_events, s.ignored_events + 1);
    EXPECT_FALSE(r.outputs.start);
    EXPECT_EQ(r.state.report.errors.size(), s.report.errors.size());
  }
  auto s = waiting_for_update();
  Order update = order("o1", 2, {{"pipetting", {}}, {"sealer", {drop("a3", "P1")}}});
  s = feed(s, OrderReceived{update}).state;
  ASSERT_EQ(s.report.order_update_id, 2u);
  const auto r = feed(s, OrderReceived{order("o1", 1, {{"pipetting", {}}})});
  EXPECT_TRUE(has_error(r.state, error_type::kOrderUpdate));
  EXPECT_EQ(r.state.report.order_update_id, 2u);
}

TEST(AgvOrderFsm, AnUpdateStitchesOntoTheBaseAndRunsTheNewNodes) {
  const AgvOrderState s = waiting_for_update();
  ASSERT_EQ(s.phase, OrderPhase::kActive);
  ASSERT_EQ(s.report.node_states.size(), 1u);
  EXPECT_FALSE(s.report.node_states[0].released);
  const auto r = feed(s, OrderReceived{order("o1", 1, {{"pipetting", {}}, {"sealer", {drop("a3", "P1")}}})});
  ASSERT_TRUE(r.outputs.start);
  EXPECT_EQ(r.outputs.start->action_id, "a3");
  EXPECT_EQ(r.outputs.start->node_sequence_id, 2u);
  EXPECT_EQ(r.state.report.order_update_id, 1u);
  EXPECT_EQ(status_of(r.state, "a1").action_status, ActionStatus::kFinished) << "the base's states are kept";
  // An update that does not start at the base's last node is refused.
  const auto bad = feed(s, OrderReceived{order("o1", 1, {{"sealer", {drop("a3", "P1")}}}, 2)});
  EXPECT_TRUE(has_error(bad.state, error_type::kOrderUpdate));
  EXPECT_FALSE(bad.outputs.start);
}

TEST(AgvOrderFsm, AnUpdateWhileAStepRunsQueuesBehindIt) {
  Order o = order("o1", 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {}, false}});
  auto s = feed(idle(), OrderReceived{o}).state;
  ASSERT_TRUE(s.running);
  const auto r = feed(s, OrderReceived{order("o1", 1, {{"pipetting", {}}, {"sealer", {drop("a3", "P1")}}})});
  EXPECT_FALSE(r.outputs.start) << "one step at a time";
  const auto next = feed(r.state, StepEnded{"a1", true, "P1", "", false});
  ASSERT_TRUE(next.outputs.start);
  EXPECT_EQ(next.outputs.start->action_id, "a3");
}

TEST(AgvOrderFsm, AnUpdateOfACancelledOrderIsRefused) {
  auto s = feed(waiting_for_update(), InstantActionsReceived{instant(action_type::kCancelOrder, "c1")}).state;
  const auto r = feed(s, OrderReceived{order("o1", 1, {{"pipetting", {}}, {"sealer", {drop("a3", "P1")}}})});
  EXPECT_TRUE(has_error(r.state, error_type::kOrderUpdate));
  EXPECT_EQ(r.state.phase, OrderPhase::kIdle);
}

// Section 6.6.4: each refused order leaves no trace but its warning, and starts nothing.
struct Refused {
  const char* name;
  Order order;
  const char* error_type;
  const char* reference_value;  // one of the error's references, "" for none checked
};

std::vector<Refused> refused_orders() {
  std::vector<Refused> out;
  out.push_back({"no nodes", order("o9", 0, {}), error_type::kValidation, ""});
  Order edges = transfer("o9");
  edges.edges.clear();
  out.push_back({"edges != nodes - 1", edges, error_type::kValidation, ""});
  Order seq = transfer("o9");
  seq.nodes[1].sequence_id = 5;
  out.push_back({"sequence ids", seq, error_type::kValidation, ""});
  Order released = order("o9", 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {}, false}, {"reader", {}}});
  out.push_back({"released after the horizon", released, error_type::kValidation, ""});
  Order wrong_edge = transfer("o9");
  wrong_edge.edges[0].end_node_id = "reader";
  out.push_back({"edge joins other nodes", wrong_edge, error_type::kValidation, ""});
  out.push_back({"duplicate actionId", order("o9", 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {drop("a1", "P1")}}}),
                 error_type::kValidation, ""});
  out.push_back({"unknown station", order("o9", 0, {{"centrifuge", {pick("a1", "P1")}}}), error_type::kOrder, "centrifuge"});
  out.push_back({"drop with no load", order("o9", 0, {{"sealer", {drop("a1", "P1")}}}), error_type::kOrder, "a1"});
  out.push_back({"two picks", order("o9", 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {pick("a2", "P2")}}}),
                 error_type::kOrder, "a2"});
  out.push_back({"drop of another plate", order("o9", 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {drop("a2", "P2")}}}),
                 error_type::kOrder, "a2"});
  Order no_load_id = transfer("o9");
  no_load_id.nodes[0].actions[0].parameters.clear();
  out.push_back({"pick without loadId", no_load_id, error_type::kOrder, "a1"});
  Order other_station = transfer("o9");
  other_station.nodes[0].actions[0].parameters.push_back({parameter_key::kStationName, "reader"});
  out.push_back({"stationName not the node's", other_station, error_type::kOrder, "a1"});
  Order load_type = transfer("o9");
  load_type.nodes[0].actions[0].parameters[1].value = "EPAL";
  out.push_back({"loadType", load_type, error_type::kOrder, "a1"});
  Order other_action = order("o9", 0, {{"pipetting", {station_action("finePositioning", "a1", "P1")}}});
  out.push_back({"action not offered", other_action, error_type::kOrder, "a1"});
  Order edge_action = transfer("o9");
  edge_action.edges[0].actions.push_back(pick("e1", "P1"));
  out.push_back({"edge action", edge_action, error_type::kOrder, "e1"});
  Order trajectory = transfer("o9");
  trajectory.edges[0].unsupported_fields.push_back("order.edges[0].trajectory");
  out.push_back({"a field it cannot use", trajectory, error_type::kOrder, "order.edges[0].trajectory"});
  Order zones = transfer("o9");
  zones.zone_set_id = "z1";
  out.push_back({"zones", zones, error_type::kOrder, "z1"});
  return out;
}

TEST(AgvOrderFsm, EachRefusedOrderGetsItsErrorTypeAndStartsNothing) {
  for (const auto& c : refused_orders()) {
    const auto r = feed(idle(), OrderReceived{c.order});
    EXPECT_FALSE(r.outputs.start) << c.name;
    EXPECT_EQ(r.state.phase, OrderPhase::kIdle) << c.name;
    EXPECT_TRUE(r.state.report.order_id.empty()) << c.name;
    EXPECT_TRUE(r.state.report.action_states.empty()) << c.name;
    ASSERT_EQ(r.state.report.errors.size(), 1u) << c.name;
    const Error& e = r.state.report.errors[0];
    EXPECT_EQ(e.error_type, c.error_type) << c.name << ": " << e.error_description;
    EXPECT_EQ(e.error_level, ErrorLevel::kWarning) << c.name;
    EXPECT_FALSE(e.error_description.empty()) << c.name;
    if (*c.reference_value) {
      bool found = false;
      for (const auto& ref : e.error_references) found |= ref.reference_value == c.reference_value;
      EXPECT_TRUE(found) << c.name << ": no reference " << c.reference_value;
    }
  }
}

TEST(AgvOrderFsm, ARefusalsWarningStandsUntilAnOrderIsAccepted) {
  auto s = feed(idle(), OrderReceived{order("o9", 0, {{"centrifuge", {pick("a1", "P1")}}})}).state;
  s = feed(s, InstantActionsReceived{instant(action_type::kStateRequest, "s1")}).state;
  EXPECT_TRUE(has_error(s, error_type::kOrder));
  s = feed(s, OrderReceived{transfer()}).state;
  EXPECT_FALSE(has_error(s, error_type::kOrder));
}

TEST(AgvOrderFsm, ARobotHoldingAPlateTakesAnOrderThatDropsItAndRefusesOneThatPicks) {
  auto held = feed(running(), InstantActionsReceived{instant(action_type::kCancelOrder, "c1")}).state;
  held = feed(held, StepEnded{"a1", false, "P1", "stopped", false}).state;
  ASSERT_EQ(held.report.loads.size(), 1u);
  auto r = feed(held, OrderReceived{order("o2", 0, {{"reader", {pick("b1", "P7")}}})});
  EXPECT_TRUE(has_error(r.state, error_type::kOrder));
  r = feed(held, OrderReceived{order("o2", 0, {{"reader", {drop("b1", "P1")}}})});
  ASSERT_TRUE(r.outputs.start);
  EXPECT_EQ(r.outputs.start->kind, StepKind::kDrop);
}

TEST(AgvOrderFsm, NodesWithoutActionsArePassedOnTheWay) {
  const auto s = feed(idle(), OrderReceived{order("o1", 0, {{"hotel", {}}, {"pipetting", {pick("a1", "P1")}}, {"sealer", {}},
                                                             {"reader", {drop("a2", "P1")}}})})
                     .state;
  EXPECT_EQ(s.report.last_node_id, "hotel") << "passed before the pick's node";
  const auto r = feed(s, StepEnded{"a1", true, "P1", "", false});
  EXPECT_EQ(r.state.report.last_node_id, "sealer");
  EXPECT_EQ(r.state.report.node_states.size(), 1u);
  EXPECT_EQ(r.state.report.edge_states.size(), 1u);
}

TEST(AgvOrderFsm, EndedInstantActionsAreCappedSoPollingNeverGrowsTheState) {
  AgvOrderState s = running();
  for (int i = 0; i < 500; ++i) {
    std::string id = "s";
    id.append(std::to_string(i));
    s = feed(s, InstantActionsReceived{instant(action_type::kStateRequest, id)}).state;
  }
  EXPECT_LE(s.report.action_states.size(), 2u + 32u);
  EXPECT_EQ(status_of(s, "a1").action_status, ActionStatus::kRunning) << "order actions are never trimmed";
  EXPECT_EQ(status_of(s, "s499").action_status, ActionStatus::kFinished);
}

TEST(AgvOrderFsm, TheSameEventsGiveTheSameStates) {
  const std::vector<AgvEvent> events = {
      OrderReceived{transfer()}, InstantActionsReceived{instant(action_type::kStartPause, "p1")},
      StepEnded{"a1", true, "P1", "", false}, InstantActionsReceived{instant(action_type::kStopPause, "p2")},
      StepEnded{"a2", true, std::nullopt, "", false}};
  const auto run = [&] {
    AgvOrderState s;
    std::string trace;
    for (const auto& e : events) {
      const auto r = feed(s, e);
      s = r.state;
      trace += to_json(s.report).dump() + (r.outputs.start ? r.outputs.start->action_id : "-") + "\n";
    }
    return trace;
  };
  EXPECT_EQ(run(), run());
}

}  // namespace
}  // namespace platehand::drivers::vda5050

namespace platehand::drivers::vda5050 {
namespace {

using namespace testing;  // NOLINT: the fixtures

// This AGV's own run action: after the drop, the instrument runs on the plate; it moves no
// plate (the load stays empty), a failed run is a runError, and a run of the plate R2 holds
// is refused before anything starts.
TEST(AgvOrderFsm, ARunAfterTheDropRunsThereAndMovesNoPlate) {
  const AgvCapabilities caps = lab_stations();
  const Order o = order("o1", 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {drop("a2", "P1"), run("a3", "P1")}}});
  auto r = step(AgvOrderState{}, OrderReceived{o}, caps);
  ASSERT_TRUE(r.outputs.start);
  r = step(r.state, StepEnded{"a1", true, "P1", "", false}, caps);
  r = step(r.state, StepEnded{"a2", true, std::nullopt, "", false}, caps);
  ASSERT_TRUE(r.outputs.start);
  EXPECT_EQ(r.outputs.start->kind, StepKind::kRun);
  EXPECT_EQ(r.outputs.start->node_id, "sealer");
  EXPECT_EQ(r.outputs.start->load_id, "P1");
  EXPECT_FALSE(planned_load(r.state)) << "a run moves no plate";
  auto ok = step(r.state, StepEnded{"a3", true, std::nullopt, "ran", false}, caps);
  EXPECT_EQ(ok.state.phase, OrderPhase::kIdle);
  EXPECT_TRUE(ok.state.report.loads.empty());
  auto bad = step(r.state, StepEnded{"a3", false, std::nullopt, "instrument sealer ended its run FAULT", false}, caps);
  bool run_error = false;
  for (const auto& e : bad.state.report.errors) run_error |= std::string(e.error_type) == error_type::kRun;
  EXPECT_TRUE(run_error);

  const Order held = order("o2", 0, {{"pipetting", {pick("b1", "P1"), run("b2", "P1")}}});
  const auto refused = step(AgvOrderState{}, OrderReceived{held}, caps);
  EXPECT_FALSE(refused.outputs.start);
  bool order_error = false;
  for (const auto& e : refused.state.report.errors) order_error |= std::string(e.error_type) == error_type::kOrder;
  EXPECT_TRUE(order_error) << "a run of the plate R2 holds";
  EXPECT_STREQ(to_string(StepKind::kRun), "run");
}

}  // namespace
}  // namespace platehand::drivers::vda5050
