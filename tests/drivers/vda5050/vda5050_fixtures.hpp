#pragma once
// Orders and instant actions as a master control would send them, for the VDA 5050 tests.
#include <string>
#include <utility>
#include <vector>

#include "drivers/vda5050/agv_order_fsm.hpp"

namespace platehand::drivers::vda5050::testing {

inline Header master_header(std::uint32_t id) {
  Header h;
  h.header_id = id;
  h.timestamp = "2026-12-24T10:00:00.000Z";
  h.manufacturer = "platehand";
  h.serial_number = "r1";
  return h;
}

inline Action station_action(const char* type, std::string id, std::string plate) {
  Action a;
  a.action_type = type;
  a.action_id = std::move(id);
  a.blocking_type = BlockingType::kHard;
  a.parameters.push_back({parameter_key::kLoadId, plate});
  a.parameters.push_back({parameter_key::kLoadType, kLoadTypeMicroplate});
  return a;
}
inline Action pick(std::string id, std::string plate) { return station_action(action_type::kPick, std::move(id), std::move(plate)); }
inline Action drop(std::string id, std::string plate) { return station_action(action_type::kDrop, std::move(id), std::move(plate)); }
inline Action run(std::string id, std::string plate) { return station_action(action_type::kRun, std::move(id), std::move(plate)); }

struct NodeSpec {
  std::string station;
  std::vector<Action> actions;
  bool released = true;
};

// Nodes in sequence from `first_sequence_id`, joined by edges (released where both ends are).
inline Order order(std::string id, std::uint32_t update, std::vector<NodeSpec> nodes, std::uint32_t first_sequence_id = 0,
                   std::uint32_t header_id = 1) {
  Order o;
  o.header = master_header(header_id);
  o.order_id = std::move(id);
  o.order_update_id = update;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    Node n;
    n.node_id = nodes[i].station;
    n.sequence_id = first_sequence_id + static_cast<std::uint32_t>(2 * i);
    n.released = nodes[i].released;
    n.actions = nodes[i].actions;
    o.nodes.push_back(n);
    if (i + 1 < nodes.size()) {
      Edge e;
      e.edge_id = nodes[i].station + "->" + nodes[i + 1].station;
      e.sequence_id = n.sequence_id + 1;
      e.released = nodes[i].released && nodes[i + 1].released;
      e.start_node_id = nodes[i].station;
      e.end_node_id = nodes[i + 1].station;
      o.edges.push_back(e);
    }
  }
  return o;
}

inline InstantActions instant(const char* type, std::string id) {
  InstantActions ia;
  ia.header = master_header(1);
  Action a;
  a.action_type = type;
  a.action_id = std::move(id);
  a.blocking_type = BlockingType::kHard;
  ia.actions.push_back(a);
  return ia;
}

inline AgvCapabilities lab_stations() { return {{"pipetting", "sealer", "reader", "hotel"}, "R2"}; }

}  // namespace platehand::drivers::vda5050::testing
