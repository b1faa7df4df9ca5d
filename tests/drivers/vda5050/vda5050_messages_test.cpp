// The VDA 5050 codec: orders and instant actions as a master control writes them decode;
// every broken field is named; the AGV's messages carry the header and enums of 2.0.0.
#include "drivers/vda5050/vda5050_messages.hpp"

#include <gtest/gtest.h>

#include "tests/drivers/vda5050/vda5050_fixtures.hpp"

namespace platehand::drivers::vda5050 {
namespace {

using namespace testing;  // NOLINT: the fixtures

TEST(Vda5050Topics, FollowSection63AndRefuseBadLevels) {
  EXPECT_EQ(topic_for("uagv", "platehand", "r1", Topic::kInstantActions), "uagv/v2/platehand/r1/instantActions");
  EXPECT_EQ(topic_for("uagv", "platehand", "r1", Topic::kConnection), "uagv/v2/platehand/r1/connection");
  EXPECT_EQ(qos_of(Topic::kConnection), 1);
  EXPECT_EQ(qos_of(Topic::kState), 0);
  EXPECT_TRUE(retained(Topic::kConnection));
  EXPECT_FALSE(retained(Topic::kState));
  try {
    (void)topic_for("uagv", "plate/hand", "r1", Topic::kState);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("manufacturer 'plate/hand' holds '/'"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)topic_for("uagv", "platehand", "", Topic::kState), std::invalid_argument);
  EXPECT_THROW((void)topic_for("uagv", "platehand", "r#", Topic::kState), std::invalid_argument);
}

TEST(Vda5050Enums, RoundTrip) {
  for (int i = 0; i < 6; ++i) {
    const auto v = static_cast<ActionStatus>(i);
    EXPECT_EQ(parse_action_status(to_string(v)), v);
  }
  EXPECT_EQ(parse_blocking_type("SOFT"), BlockingType::kSoft);
  EXPECT_EQ(parse_connection_state("CONNECTIONBROKEN"), ConnectionState::kConnectionBroken);
  EXPECT_FALSE(parse_blocking_type("soft"));  // enumerations are upper case (6.1.3)
  EXPECT_FALSE(parse_e_stop(""));
}

TEST(Vda5050Time, Iso8601UtcWithMilliseconds) {
  EXPECT_EQ(iso8601_utc(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(iso8601_utc(1'798'107'845'123'456'789), "2026-12-24T10:24:05.123Z");
  EXPECT_EQ(iso8601_utc(-1'000'000), "1969-12-31T23:59:59.999Z");
}

TEST(Vda5050Order, RoundTripsThroughJson) {
  Order o = order("o1", 3, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {drop("a2", "P1")}}, {"reader", {}, false}}, 4, 42);
  o.nodes[0].position = NodePosition{1.5, -2.0, 0.5, 0.2, std::nullopt, "lab"};
  const auto d = decode_order(to_json(o).dump());
  ASSERT_TRUE(d) << d.error;
  const Order& b = *d.value;
  EXPECT_EQ(d.header_id, 42u);
  EXPECT_EQ(b.header.version, "2.0.0");
  EXPECT_EQ(b.order_id, "o1");
  EXPECT_EQ(b.order_update_id, 3u);
  ASSERT_EQ(b.nodes.size(), 3u);
  ASSERT_EQ(b.edges.size(), 2u);
  EXPECT_EQ(b.nodes[1].sequence_id, 6u);
  EXPECT_FALSE(b.nodes[2].released);
  ASSERT_TRUE(b.nodes[0].position);
  EXPECT_DOUBLE_EQ(b.nodes[0].position->x, 1.5);
  EXPECT_EQ(b.nodes[0].position->map_id, "lab");
  ASSERT_EQ(b.nodes[0].actions.size(), 1u);
  bool wrong = false;
  const std::string* plate = b.nodes[0].actions[0].string_parameter(parameter_key::kLoadId, wrong);
  ASSERT_NE(plate, nullptr);
  EXPECT_EQ(*plate, "P1");
  EXPECT_EQ(b.edges[1].start_node_id, "sealer");
  EXPECT_TRUE(b.edges[0].unsupported_fields.empty());
}

TEST(Vda5050Order, OptionalDrivingFieldsAreNotedForRefusal) {
  nlohmann::json j = to_json(order("o1", 0, {{"pipetting", {}}, {"sealer", {}}}));
  j["edges"][0]["maxSpeed"] = 0.5;
  j["edges"][0]["trajectory"] = {{"degree", 1}, {"knotVector", {0, 1}}, {"controlPoints", nlohmann::json::array()}};
  const auto d = decode_order(j.dump());
  ASSERT_TRUE(d) << d.error;
  EXPECT_EQ(d.value->edges[0].unsupported_fields,
            (std::vector<std::string>{"order.edges[0].maxSpeed", "order.edges[0].trajectory"}));
}

TEST(Vda5050Order, EveryBrokenFieldIsNamed) {
  const std::string good = to_json(order("o1", 0, {{"pipetting", {pick("a1", "P1")}}, {"sealer", {}}})).dump();
  const auto broken = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json j = nlohmann::json::parse(good);
    edit(j);
    return decode_order(j.dump()).error;
  };
  EXPECT_EQ(decode_order("{nope").error.rfind("order: not JSON", 0), 0u);
  EXPECT_EQ(decode_order("[]").error, "order: must be an object");
  EXPECT_EQ(broken([](auto& j) { j.erase("orderId"); }), "order.orderId: is required");
  EXPECT_EQ(broken([](auto& j) { j["orderUpdateId"] = -1; }), "order.orderUpdateId: must not be negative");
  EXPECT_EQ(broken([](auto& j) { j["orderUpdateId"] = 4294967296LL; }), "order.orderUpdateId: is beyond uint32");
  EXPECT_EQ(broken([](auto& j) { j["orderUpdateId"] = 1.5; }), "order.orderUpdateId: must be an integer");
  EXPECT_EQ(broken([](auto& j) { j["version"] = "1.1.0"; }), "order.version: '1.1.0' is not a 2.x version");
  EXPECT_EQ(broken([](auto& j) { j["nodes"] = "x"; }), "order.nodes: must be an array");
  EXPECT_EQ(broken([](auto& j) { j["nodes"][1]["released"] = "yes"; }), "order.nodes[1].released: must be true or false");
  EXPECT_EQ(broken([](auto& j) { j["nodes"][0]["actions"][0]["blockingType"] = "soft"; }),
            "order.nodes[0].actions[0].blockingType: 'soft' is not one of NONE, SOFT, HARD");
  EXPECT_EQ(broken([](auto& j) { j["nodes"][0]["actions"][0]["actionParameters"][0]["value"] = nullptr; }),
            "order.nodes[0].actions[0].actionParameters[0].value: must be a string, number, boolean or array");
  EXPECT_EQ(broken([](auto& j) { j["nodes"][0]["nodePosition"] = {{"x", 1}, {"y", "2"}, {"mapId", "m"}}; }),
            "order.nodes[0].nodePosition.y: must be a number");
  EXPECT_EQ(broken([](auto& j) { j["edges"][0].erase("endNodeId"); }), "order.edges[0].endNodeId: is required");
}

TEST(Vda5050InstantActions, DecodeAndNameBrokenFields) {
  const auto d = decode_instant_actions(to_json(instant(action_type::kCancelOrder, "c1")).dump());
  ASSERT_TRUE(d) << d.error;
  EXPECT_EQ(d.value->actions.at(0).action_type, "cancelOrder");
  nlohmann::json j = to_json(instant(action_type::kCancelOrder, "c1"));
  j["actions"][0].erase("actionId");
  EXPECT_EQ(decode_instant_actions(j.dump()).error, "instantActions.actions[0].actionId: is required");
}

TEST(Vda5050State, RoundTripsWithEveryRequiredField) {
  State s;
  s.header = master_header(9);
  s.order_id = "o1";
  s.order_update_id = 2;
  s.last_node_id = "sealer";
  s.last_node_sequence_id = 2;
  s.node_states = {{"reader", 4, "", true}};
  s.edge_states = {{"sealer->reader", 3, "", true}};
  s.agv_position = AgvPosition{1.0, 2.0, 0.1, "lab", true, 0.9, 0.05};
  s.loads = {{"P1", kLoadTypeMicroplate, "R2"}};
  s.action_states = {{"a2", "drop", "", ActionStatus::kRunning, ""}};
  s.battery_state = {76.0, false, 48.1};
  s.errors = {{error_type::kPick, {{"actionId", "a1"}}, "no plate", ErrorLevel::kFatal}};
  s.safety_state = {EStop::kNone, false};
  const nlohmann::json j = to_json(s);
  for (const char* key : {"headerId", "timestamp", "version", "manufacturer", "serialNumber", "orderId", "orderUpdateId",
                          "lastNodeId", "lastNodeSequenceId", "nodeStates", "edgeStates", "driving", "actionStates",
                          "batteryState", "operatingMode", "errors", "safetyState"})
    EXPECT_TRUE(j.contains(key)) << key;
  const auto d = decode_state(j.dump());
  ASSERT_TRUE(d) << d.error;
  EXPECT_EQ(d.value->loads.at(0).load_id, "P1");
  EXPECT_EQ(d.value->action_states.at(0).action_status, ActionStatus::kRunning);
  EXPECT_EQ(d.value->errors.at(0).error_level, ErrorLevel::kFatal);
  EXPECT_DOUBLE_EQ(d.value->agv_position->x, 1.0);
  EXPECT_EQ(to_json(*d.value), j);
}

TEST(Vda5050Connection, RoundTrips) {
  Connection c{master_header(1), ConnectionState::kConnectionBroken};
  const auto d = decode_connection(to_json(c).dump());
  ASSERT_TRUE(d) << d.error;
  EXPECT_EQ(d.value->connection_state, ConnectionState::kConnectionBroken);
  nlohmann::json j = to_json(c);
  j["connectionState"] = "GONE";
  EXPECT_EQ(decode_connection(j.dump()).error,
            "connection.connectionState: 'GONE' is not one of ONLINE, OFFLINE, CONNECTIONBROKEN");
}

// What a master reads of a factsheet: the actions offered (ours offer run), and a broken
// one named by its field.
TEST(Vda5050Factsheet, AMasterReadsTheOfferedActions) {
  FactsheetInfo f;
  f.header.header_id = 3;
  f.header.timestamp = iso8601_utc(0);
  f.header.manufacturer = "platehand";
  f.header.serial_number = "r1";
  const auto d = decode_factsheet_offer(to_json(f).dump());
  ASSERT_TRUE(d) << d.error;
  EXPECT_EQ(d.value->header.serial_number, "r1");
  for (const char* a : {action_type::kPick, action_type::kDrop, action_type::kRun, action_type::kCancelOrder})
    EXPECT_TRUE(d.value->offers(a)) << a;
  EXPECT_FALSE(d.value->offers("startCharging"));
  nlohmann::json broken = to_json(f);
  broken["protocolFeatures"]["agvActions"][1].erase("actionType");
  EXPECT_EQ(decode_factsheet_offer(broken.dump()).error, "factsheet.protocolFeatures.agvActions[1].actionType: is required");
  EXPECT_FALSE(decode_factsheet_offer("{").error.empty());
}

}  // namespace
}  // namespace platehand::drivers::vda5050
