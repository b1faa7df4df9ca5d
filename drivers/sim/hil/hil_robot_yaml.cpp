// The robot.yaml `platehand hil --write-robot` writes: every driver of the controller
// pointed at this world's device ends over their wires.
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "drivers/sim/device_ends/instrument_server.hpp"
#include "drivers/sim/device_ends/mir_device.hpp"
#include "drivers/sim/device_ends/mjpeg_server.hpp"
#include "drivers/sim/device_ends/onrobot_device.hpp"
#include "drivers/sim/hil/hil_world_devices.hpp"

namespace platehand::drivers::sim {

std::string HilWorld::controller_robot_yaml(const std::string& base_robot_yaml) const {
  YAML::Node root = base_robot_yaml.empty() ? YAML::Node(YAML::NodeType::Map) : YAML::LoadFile(base_robot_yaml);
  if (!root.IsMap()) throw std::runtime_error(base_robot_yaml + ": not a YAML map");
  root.remove("sim");  // the world's truth is not the controller's
  root["loop"]["clock"] = "real";
  const Devices& d = *devices_;
  const std::string host = endpoints_.bind_address == "0.0.0.0" ? "127.0.0.1" : endpoints_.bind_address;
  YAML::Node drivers(YAML::NodeType::Map);
  auto external = [](const char* type) {
    YAML::Node n(YAML::NodeType::Map);
    n["type"] = type;
    n["peer"] = "external";
    return n;
  };
  YAML::Node r1 = external("abb_egm"), r2 = external("abb_egm");
  r1["params"]["listen_address"] = endpoints_.controller_address;
  r1["params"]["port"] = endpoints_.egm_r1_port;
  r1["params"]["stale_after_ms"] = endpoints_.controller_stale_after_ms;
  r2["params"]["stale_after_ms"] = endpoints_.controller_stale_after_ms;
  r2["params"]["listen_address"] = endpoints_.controller_address;
  r2["params"]["port"] = endpoints_.egm_r2_port;
  YAML::Node ft = external("robotous_rft");
  ft["params"]["bus"] = endpoints_.ft_bus;
  ft["params"]["stale_after_ms"] = endpoints_.controller_stale_after_ms;
  YAML::Node g1 = external("onrobot");
  g1["params"]["model"] = "2fg7";
  g1["params"]["host"] = host;
  g1["params"]["port"] = d.r1_box->bound_port();
  YAML::Node g2;
  if (d.r2_box) {
    g2 = external("onrobot");
    g2["params"]["model"] = "rg2";
    g2["params"]["host"] = host;
    g2["params"]["port"] = d.r2_box->bound_port();
  } else {
    g2 = external("canopen_402");
    g2["params"]["bus"] = endpoints_.ft_bus;  // node 1 and the rest: the driver's defaults, as served
  }
  YAML::Node cam(YAML::NodeType::Map);
  cam["type"] = "stream";
  cam["params"]["url"] = "http://" + host + ":" + std::to_string(d.camera->bound_port()) + "/wrist.mjpg";
  cam["params"]["width"] = robot_.vision.camera.width_px;
  cam["params"]["height"] = robot_.vision.camera.height_px;
  cam["params"]["capture_time"] = "embedded";  // the MJPEG server writes each frame's capture time into it
  YAML::Node base = external("mir");
  base["params"]["host"] = host;
  base["params"]["port"] = d.mir->bound_port();
  base["params"]["user"] = endpoints_.mir_user;
  base["params"]["password"] = endpoints_.mir_password;
  YAML::Node inst = external("hil");
  inst["params"]["host"] = host;
  inst["params"]["port"] = d.instruments->bound_port();
  drivers["r1"] = r1;
  drivers["r1_ft"] = ft;
  drivers["r1_gripper"] = g1;
  drivers["r2"] = r2;
  drivers["r2_gripper"] = g2;
  drivers["camera"] = cam;
  drivers["base"] = base;
  drivers["instruments"] = inst;
  root["drivers"] = drivers;
  YAML::Emitter out;
  out << root;
  return std::string("# Written by platehand hil: this robot.yaml drives its simulated world over the wires.\n") +
         out.c_str() + "\n";
}

}  // namespace platehand::drivers::sim
