#pragma once
// robot.yaml `drivers.r1_gripper|r2_gripper: {type: onrobot, params: {...}}`. Non-RT.
#include <string>

#include "config/yaml_reader.hpp"
#include "drivers/onrobot/onrobot_codec.hpp"

namespace platehand::drivers::onrobot {

struct OnRobotParams {
  Model model = Model::kRg2;            // rg2 | 2fg7 (required)
  std::string host = "192.168.1.1";     // the Compute Box (its factory address)
  int port = kDefaultPort;
  int unit_id = kDefaultUnitId;
  double poll_period_ms = 10.0;         // status read every this long on the I/O thread
  double response_timeout_ms = 100.0;   // a request without an answer this long is a timeout
  double stale_after_ms = 250.0;        // no good status this long: the gripper reports a fault
  double reconnect_period_ms = 500.0;   // after a lost connection, try again this often
};

OnRobotParams parse_onrobot_params(const config::YamlReader& params);

}  // namespace platehand::drivers::onrobot
