#pragma once
// robot.yaml `drivers.<device>: {type: robotous_rft, params: {...}}`. Non-RT.
#include <string>

#include "config/yaml_reader.hpp"
#include "drivers/robotous_rft/rft_codec.hpp"

namespace platehand::drivers::robotous_rft {

struct RftParams {
  std::string bus = "udp:239.74.163.2:43113";  // a bus spec (drivers/can/can_bus.hpp)
  std::string record;                          // candump -l file of every frame, or empty
  RftIds ids;
  RftScale scale;
  int output_rate_hz = 1000;                   // 10 20 50 100 200 333 500 1000
  int filter_cutoff_hz = 0;                    // 0: off; else a first-order low-pass cutoff code's Hz
  bool bias_on_activate = true;                // zero the sensor at activation (no load on the probe then)
  double stale_after_ms = 5.0;                 // the HAL stream goes stale after this
  double reply_timeout_ms = 200.0;             // identity / setting replies during bring-up
};

// Unknown keys and out-of-range values are ConfigErrors naming the key.
RftParams parse_rft_params(const config::YamlReader& params);

}  // namespace platehand::drivers::robotous_rft
