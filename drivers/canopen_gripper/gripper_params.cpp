#include "drivers/canopen_gripper/gripper_params.hpp"

#include <cmath>

namespace platehand::drivers::canopen {

namespace {

struct NamedObject {
  const char* name;
  MappedObject object;
};
constexpr NamedObject kObjects[] = {
    {"controlword", {kControlword, 0, 16}},
    {"statusword", {kStatusword, 0, 16}},
    {"modes_of_operation", {kModesOfOperation, 0, 8}},
    {"modes_of_operation_display", {kModesOfOperationDisplay, 0, 8}},
    {"target_position", {kTargetPosition, 0, 32}},
    {"position_actual", {kPositionActual, 0, 32}},
    {"velocity_actual", {kVelocityActual, 0, 32}},
    {"torque_actual", {kTorqueActual, 0, 16}},
    {"max_torque", {kMaxTorque, 0, 16}},
    {"profile_velocity", {kProfileVelocity, 0, 32}},
};

PdoMapping mapping(std::initializer_list<std::uint16_t> indices) {
  PdoMapping m;
  for (std::uint16_t index : indices)
    for (const NamedObject& o : kObjects)
      if (o.object.index == index) m.objects[m.count++] = o.object;
  return m;
}

bool maps(const PdoMapping& m, std::uint16_t index) {
  for (std::uint8_t i = 0; i < m.count; ++i)
    if (m.objects[i].index == index) return true;
  return false;
}

PdoMapping read_mapping(const config::YamlReader& p, const std::string& key, const PdoMapping& fallback) {
  if (!p.has(key)) return fallback;
  PdoMapping m;
  const YAML::Node list = p.node()[key];
  if (!list.IsSequence()) p.fail(key, "expected a list of object names");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string name = list[i].IsScalar() ? list[i].Scalar() : std::string();
    const NamedObject* found = nullptr;
    for (const NamedObject& o : kObjects)
      if (name == o.name) found = &o;
    if (found == nullptr) {
      std::string names;
      for (const NamedObject& o : kObjects) names += (names.empty() ? "" : ", ") + std::string(o.name);
      p.fail(key, "unknown object '" + name + "' (known: " + names + ")");
    }
    if (m.count == 8) p.fail(key, "at most 8 objects");
    m.objects[m.count++] = found->object;
  }
  if (m.bytes() > 8) p.fail(key, "the mapped objects take " + std::to_string(m.bytes()) + " bytes; a PDO holds 8");
  return m;
}

}  // namespace

const char* object_name(std::uint16_t index) noexcept {
  for (const NamedObject& o : kObjects)
    if (o.object.index == index) return o.name;
  return "?";
}

GripperParams default_gripper_params() {
  GripperParams g;
  g.rpdo1 = mapping({kControlword, kTargetPosition});
  g.rpdo2 = mapping({kMaxTorque, kProfileVelocity});
  g.tpdo1 = mapping({kStatusword, kPositionActual});
  g.tpdo2 = mapping({kVelocityActual, kTorqueActual});
  return g;
}

GripperParams parse_gripper_params(const config::YamlReader& p) {
  p.only_keys({"bus", "record", "node", "counts_per_mm", "rated_force_n", "max_width_mm", "heartbeat_ms",
               "heartbeat_timeout_ms", "sync_period_ms", "tpdo_event_ms", "rpdo_refresh_ms", "sdo_timeout_ms",
               "state_timeout_ms", "stale_after_ms", "grip_tolerance_mm", "stall_speed_mm_s", "rpdo1", "rpdo2", "tpdo1",
               "tpdo2"});
  GripperParams g = default_gripper_params();
  g.bus = p.text_or("bus", g.bus);
  if (g.bus.empty()) p.fail("bus", "must name a bus, e.g. socketcan:can0");
  g.record = p.text_or("record", "");
  const long node = p.integer_or("node", g.node);
  if (node < 1 || node > 127) p.fail("node", "a CANopen node id is 1 to 127, got " + std::to_string(node));
  g.node = static_cast<std::uint8_t>(node);
  g.counts_per_mm = p.positive_or("counts_per_mm", g.counts_per_mm);
  g.rated_force_n = p.positive_or("rated_force_n", g.rated_force_n);
  g.max_width_mm = p.positive_or("max_width_mm", g.max_width_mm);
  if (g.max_width_mm * g.counts_per_mm > 2147483647.0) p.fail("counts_per_mm", "the full width overflows a 32-bit position");
  const long hb = p.integer_or("heartbeat_ms", g.heartbeat_ms);
  if (hb < 1 || hb > 65535) p.fail("heartbeat_ms", "must be 1 to 65535 ms");
  g.heartbeat_ms = static_cast<std::uint16_t>(hb);
  g.heartbeat_timeout_ms = p.positive_or("heartbeat_timeout_ms", g.heartbeat_timeout_ms);
  if (g.heartbeat_timeout_ms <= g.heartbeat_ms) p.fail("heartbeat_timeout_ms", "must exceed heartbeat_ms");
  g.sync_period_ms = p.non_negative_or("sync_period_ms", g.sync_period_ms);
  const long ev = p.integer_or("tpdo_event_ms", g.tpdo_event_ms);
  if (ev < 1 || ev > 65535) p.fail("tpdo_event_ms", "must be 1 to 65535 ms");
  g.tpdo_event_ms = static_cast<std::uint16_t>(ev);
  g.rpdo_refresh_ms = p.positive_or("rpdo_refresh_ms", g.rpdo_refresh_ms);
  g.sdo_timeout_ms = p.positive_or("sdo_timeout_ms", g.sdo_timeout_ms);
  g.state_timeout_ms = p.positive_or("state_timeout_ms", g.state_timeout_ms);
  g.stale_after_ms = p.positive_or("stale_after_ms", g.stale_after_ms);
  g.grip_tolerance_mm = p.positive_or("grip_tolerance_mm", g.grip_tolerance_mm);
  g.stall_speed_mm_s = p.positive_or("stall_speed_mm_s", g.stall_speed_mm_s);
  g.rpdo1 = read_mapping(p, "rpdo1", g.rpdo1);
  g.rpdo2 = read_mapping(p, "rpdo2", g.rpdo2);
  g.tpdo1 = read_mapping(p, "tpdo1", g.tpdo1);
  g.tpdo2 = read_mapping(p, "tpdo2", g.tpdo2);
  for (std::uint16_t need : {kControlword, kTargetPosition, kMaxTorque, kProfileVelocity})
    if (!maps(g.rpdo1, need) && !maps(g.rpdo2, need))
      p.fail("rpdo1", std::string("the RPDOs must map ") + object_name(need));
  for (std::uint16_t need : {kStatusword, kPositionActual})
    if (!maps(g.tpdo1, need) && !maps(g.tpdo2, need))
      p.fail("tpdo1", std::string("the TPDOs must map ") + object_name(need));
  return g;
}

}  // namespace platehand::drivers::canopen
