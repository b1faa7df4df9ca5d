// libFuzzer: VDA 5050 messages as a master control (or anyone on the broker) may send
// them. Decoding never throws; a decoded order or instant action goes through the AGV's
// order state machine from an idle and from a busy robot without throwing, and the
// machine never starts a step unless active with nothing running.
#include <cstddef>
#include <cstdint>
#include <string>

#include "drivers/vda5050/agv_order_fsm.hpp"

namespace v = platehand::drivers::vda5050;

namespace {
const v::AgvCapabilities kCaps{{"pipetting", "sealer", "reader"}, "R2"};

v::AgvOrderState busy() {
  v::Order o;
  o.order_id = "o1";
  v::Node n;
  n.node_id = "pipetting";
  n.released = true;
  v::Action a;
  a.action_type = v::action_type::kPick;
  a.action_id = "a1";
  a.parameters.push_back({v::parameter_key::kLoadId, "P1"});
  n.actions.push_back(a);
  o.nodes.push_back(n);
  return v::step(v::AgvOrderState{}, v::OrderReceived{o}, kCaps).state;
}

void check(const v::AgvStepResult& r) {
  if (r.outputs.start && (r.state.phase != v::OrderPhase::kActive || !r.state.running)) __builtin_trap();
  if (r.state.running && *r.state.running >= r.state.steps.size()) __builtin_trap();
  if (r.state.next_step > r.state.steps.size()) __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string body(reinterpret_cast<const char*>(data), size);
  static const v::AgvOrderState kBusy = busy();
  const auto order = v::decode_order(body);
  if (order.value.has_value() == !order.error.empty()) __builtin_trap();  // exactly one of the two
  if (order) {
    check(v::step(v::AgvOrderState{}, v::OrderReceived{*order.value}, kCaps));
    check(v::step(kBusy, v::OrderReceived{*order.value}, kCaps));
    // What it decoded encodes and decodes to the same again.
    const auto again = v::decode_order(v::to_json(*order.value).dump());
    if (!again || v::to_json(*again.value) != v::to_json(*order.value)) __builtin_trap();
  }
  const auto actions = v::decode_instant_actions(body);
  if (actions) {
    check(v::step(v::AgvOrderState{}, v::InstantActionsReceived{*actions.value}, kCaps));
    check(v::step(kBusy, v::InstantActionsReceived{*actions.value}, kCaps));
  }
  (void)v::decode_state(body);
  (void)v::decode_connection(body);
  return 0;
}
