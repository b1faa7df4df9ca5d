#pragma once
// robot.yaml `drivers.instruments: {type: hil, params: {...}}`: where `platehand hil`
// serves the instrument interface. Non-RT.
#include <string>

#include "config/yaml_reader.hpp"
#include "drivers/hil_instrument/hil_instrument_protocol.hpp"

namespace platehand::drivers::hil_instrument {

struct HilInstrumentParams {
  std::string host = "127.0.0.1";
  int port = kDefaultPort;
  double request_timeout_ms = 1000.0;
};

// Throws config::ConfigError naming the key.
HilInstrumentParams parse_hil_instrument_params(const config::YamlReader& params);

}  // namespace platehand::drivers::hil_instrument
