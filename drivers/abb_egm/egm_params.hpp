#pragma once
// robot.yaml `drivers.r1|r2: {type: abb_egm, params: {...}}`. Non-RT.
#include <string>

#include "config/yaml_reader.hpp"

namespace platehand::drivers::abb_egm {

struct EgmParams {
  std::string listen_address = "0.0.0.0";  // where the controller's UC device sends (the PC's address)
  int port = 6510;                         // the UC device's remote port (6510 ROB_1, 6511 ROB_2 by habit)
  double stale_after_ms = 12.0;            // 3 missed EGM cycles at 250 Hz: the stream is stale
  double session_timeout_ms = 2000.0;      // activate() waits this long for the first EgmRobot
  double admittance_mass_kg = 1.0;         // the virtual mass of impedance mode (realised as admittance)
  double velocity_filter_hz = 40.0;        // low-pass on the velocity differenced from feedback
  bool send_speed_ref = true;              // also send the target's velocity as speedRef
  int io_priority = 70;                    // SCHED_FIFO priority of the I/O thread (below the loop's); 0: normal
};

EgmParams parse_egm_params(const config::YamlReader& params, int default_port);

}  // namespace platehand::drivers::abb_egm
