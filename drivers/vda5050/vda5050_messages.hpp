#pragma once
// VDA 5050 2.0.0 messages as types, and their JSON (the map: vda5050_protocol.hpp). Non-RT:
// the fleet link runs on its own threads. Decoding never throws: a payload that breaks the
// protocol comes back as an error naming the field ("order.nodes[1].actions[0].blockingType:
// ..."), which the AGV reports as a validationError.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "drivers/vda5050/vda5050_protocol.hpp"

namespace platehand::drivers::vda5050 {

struct Header {
  std::uint32_t header_id = 0;
  std::string timestamp;  // ISO 8601 UTC
  std::string version = kProtocolVersion;
  std::string manufacturer;
  std::string serial_number;
};

struct ActionParameter {
  std::string key;
  nlohmann::json value;  // string, number, boolean or array (the schema's four)
};

struct Action {
  std::string action_type;
  std::string action_id;
  std::string action_description;
  BlockingType blocking_type = BlockingType::kHard;
  std::vector<ActionParameter> parameters;
  // The parameter's value if present and a string; nullptr if absent; `wrong_type` set if
  // present but not a string.
  const std::string* string_parameter(std::string_view key, bool& wrong_type) const;
};

struct NodePosition {
  double x = 0.0;
  double y = 0.0;
  std::optional<double> theta;
  std::optional<double> allowed_deviation_xy;
  std::optional<double> allowed_deviation_theta;
  std::string map_id;
};

struct Node {
  std::string node_id;
  std::uint32_t sequence_id = 0;
  std::string node_description;
  bool released = false;
  std::optional<NodePosition> position;
  std::vector<Action> actions;
};

struct Edge {
  std::string edge_id;
  std::uint32_t sequence_id = 0;
  std::string edge_description;
  bool released = false;
  std::string start_node_id;
  std::string end_node_id;
  std::vector<Action> actions;
  // Optional fields present in the message that this AGV does not use (section 6.1.1: it
  // may not ignore them, so an order carrying them is refused with an orderError).
  std::vector<std::string> unsupported_fields;
};

struct Order {
  Header header;
  std::string order_id;
  std::uint32_t order_update_id = 0;
  std::optional<std::string> zone_set_id;
  std::vector<Node> nodes;
  std::vector<Edge> edges;
};

struct InstantActions {
  Header header;
  std::vector<Action> actions;
};

struct NodeState {
  std::string node_id;
  std::uint32_t sequence_id = 0;
  std::string node_description;
  bool released = false;
};

struct EdgeState {
  std::string edge_id;
  std::uint32_t sequence_id = 0;
  std::string edge_description;
  bool released = false;
};

struct ActionState {
  std::string action_id;
  std::string action_type;
  std::string action_description;
  ActionStatus action_status = ActionStatus::kWaiting;
  std::string result_description;
};

struct ErrorReference {
  std::string reference_key;
  std::string reference_value;
};

struct Error {
  std::string error_type;
  std::vector<ErrorReference> error_references;
  std::string error_description;
  ErrorLevel error_level = ErrorLevel::kWarning;
};

struct Load {
  std::string load_id;
  std::string load_type;
  std::string load_position;
};

struct AgvPosition {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
  std::string map_id;
  bool position_initialized = false;
  std::optional<double> localization_score;  // [0, 1]
  std::optional<double> deviation_range;     // metres
};

struct Velocity {
  double vx = 0.0;
  double vy = 0.0;
  double omega = 0.0;
};

struct BatteryState {
  double battery_charge = 0.0;  // percent
  bool charging = false;
  std::optional<double> battery_voltage;
};

struct SafetyState {
  EStop e_stop = EStop::kNone;
  bool field_violation = false;
};

struct State {
  Header header;
  std::string order_id;
  std::uint32_t order_update_id = 0;
  std::string last_node_id;
  std::uint32_t last_node_sequence_id = 0;
  std::vector<NodeState> node_states;
  std::vector<EdgeState> edge_states;
  std::optional<AgvPosition> agv_position;
  std::optional<Velocity> velocity;
  std::vector<Load> loads;  // this AGV always knows its load: an empty list is "unloaded"
  bool driving = false;
  bool paused = false;
  std::vector<ActionState> action_states;
  BatteryState battery_state;
  OperatingMode operating_mode = OperatingMode::kAutomatic;
  std::vector<Error> errors;
  SafetyState safety_state;
};

struct Connection {
  Header header;
  ConnectionState connection_state = ConnectionState::kOnline;
};

struct Visualization {
  Header header;
  std::optional<AgvPosition> agv_position;
  std::optional<Velocity> velocity;
};

// What the factsheet tells a master control of this AGV (section 6.15).
struct FactsheetInfo {
  Header header;
  std::string series_name = "platehand";
  std::string series_description = "bi-manual mobile manipulator moving SBS microplates between lab instruments";
  double max_load_mass_kg = 0.5;
  double speed_max_m_s = 1.0;
  double acceleration_max_m_s2 = 0.5;
  double deceleration_max_m_s2 = 0.5;
  double height_max_m = 1.8;
  double width_m = 0.58;
  double length_m = 0.8;
  std::vector<std::string> load_positions = {"R2"};  // the arm that carries the plate
  double pick_time_s = 60.0;
  double drop_time_s = 60.0;
};

// ISO 8601 UTC with milliseconds, "2026-12-24T10:00:00.123Z", from Unix-epoch nanoseconds.
std::string iso8601_utc(std::int64_t unix_ns);

nlohmann::json to_json(const Order& order);
nlohmann::json to_json(const InstantActions& actions);
nlohmann::json to_json(const State& state);
nlohmann::json to_json(const Connection& connection);
nlohmann::json to_json(const Visualization& visualization);
nlohmann::json to_json(const FactsheetInfo& factsheet);

template <typename T>
struct Decoded {
  std::optional<T> value;
  std::string error;              // the field and what is wrong with it, when !value
  std::optional<std::uint32_t> header_id;  // when readable, for the error's references
  explicit operator bool() const noexcept { return value.has_value(); }
};

Decoded<Order> decode_order(std::string_view payload);
Decoded<InstantActions> decode_instant_actions(std::string_view payload);
Decoded<State> decode_state(std::string_view payload);
Decoded<Connection> decode_connection(std::string_view payload);
// What a master control reads of a robot's factsheet: its header and the actionTypes its
// protocolFeatures.agvActions offer.
struct FactsheetOffer {
  Header header;
  std::vector<std::string> action_types;
  bool offers(std::string_view action_type) const;
};
Decoded<FactsheetOffer> decode_factsheet_offer(std::string_view payload);

}  // namespace platehand::drivers::vda5050
