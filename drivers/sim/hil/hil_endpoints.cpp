#include "drivers/sim/hil/hil_endpoints.hpp"

#include "config/yaml_reader.hpp"

namespace platehand::drivers::sim {

namespace {
int tcp_port(const config::YamlReader& r, const char* key, int fallback) {
  const long port = r.integer_or(key, fallback);
  if (port < 0 || port > 65535) r.fail(key, "must be a TCP port 1..65535 (or 0: the OS picks one), got " + std::to_string(port));
  return static_cast<int>(port);
}
int udp_port(const config::YamlReader& r, const char* key, int fallback) {
  const long port = r.integer_or(key, fallback);
  if (port < 1 || port > 65535) r.fail(key, "must be a UDP port 1..65535, got " + std::to_string(port));
  return static_cast<int>(port);
}
}  // namespace

HilEndpoints parse_hil_endpoints(const config::RobotConfig& robot) {
  HilEndpoints e;
  const config::YamlReader sim(robot.sim.node, robot.sim.file, robot.sim.path);
  const config::YamlReader h = sim.child_or_empty("hil");
  h.only_keys({"bind_address", "controller_address", "egm_r1_port", "egm_r2_port", "ft_bus", "r1_gripper_port",
               "r2_gripper_port", "r2_gripper", "camera_port", "camera_fps", "mir_port", "instruments_port", "mir_user", "mir_password",
               "controller_stale_after_ms", "map_error_mm", "map_error_deg"});
  e.bind_address = h.text_or("bind_address", e.bind_address);
  e.controller_address = h.text_or("controller_address", e.controller_address);
  e.egm_r1_port = udp_port(h, "egm_r1_port", e.egm_r1_port);
  e.egm_r2_port = udp_port(h, "egm_r2_port", e.egm_r2_port);
  if (e.egm_r1_port == e.egm_r2_port) h.fail("egm_r2_port", "must differ from egm_r1_port");
  e.ft_bus = h.text_or("ft_bus", e.ft_bus);
  e.r1_gripper_port = tcp_port(h, "r1_gripper_port", e.r1_gripper_port);
  e.r2_gripper_port = tcp_port(h, "r2_gripper_port", e.r2_gripper_port);
  e.r2_gripper = h.text_or("r2_gripper", e.r2_gripper);
  if (e.r2_gripper != "onrobot" && e.r2_gripper != "canopen_402")
    h.fail("r2_gripper", "must be onrobot (Modbus TCP) or canopen_402 (CiA 402 on ft_bus), got '" + e.r2_gripper + "'");
  e.camera_port = tcp_port(h, "camera_port", e.camera_port);
  e.camera_fps = h.positive_or("camera_fps", e.camera_fps);
  if (e.camera_fps > 120.0) h.fail("camera_fps", "must be at most 120");
  e.mir_port = tcp_port(h, "mir_port", e.mir_port);
  e.instruments_port = tcp_port(h, "instruments_port", e.instruments_port);
  e.mir_user = h.text_or("mir_user", e.mir_user);
  e.mir_password = h.text_or("mir_password", e.mir_password);
  if (e.mir_user.empty()) h.fail("mir_user", "must not be empty");
  e.controller_stale_after_ms = h.positive_or("controller_stale_after_ms", e.controller_stale_after_ms);
  if (e.controller_stale_after_ms < 4.0 || e.controller_stale_after_ms > 200.0)
    h.fail("controller_stale_after_ms", "must be 4..200 ms (the EGM driver's range)");
  e.map_error_mm = h.non_negative_or("map_error_mm", e.map_error_mm);
  if (e.map_error_mm > 50.0) h.fail("map_error_mm", "must be 0..50 mm (beyond, the marker search cannot find the instrument)");
  e.map_error_deg = h.non_negative_or("map_error_deg", e.map_error_deg);
  if (e.map_error_deg > 10.0) h.fail("map_error_deg", "must be 0..10 deg");
  return e;
}

}  // namespace platehand::drivers::sim
