#include "drivers/hil_instrument/hil_instrument_params.hpp"

namespace platehand::drivers::hil_instrument {

HilInstrumentParams parse_hil_instrument_params(const config::YamlReader& p) {
  p.only_keys({"host", "port", "request_timeout_ms"});
  HilInstrumentParams r;
  r.host = p.text_or("host", r.host);
  if (r.host.empty()) p.fail("host", "must name the host serving the instrument interface");
  const long port = p.integer_or("port", r.port);
  if (port < 1 || port > 65535) p.fail("port", "must be a TCP port 1..65535, got " + std::to_string(port));
  r.port = static_cast<int>(port);
  r.request_timeout_ms = p.positive_or("request_timeout_ms", r.request_timeout_ms);
  if (r.request_timeout_ms < 10.0 || r.request_timeout_ms > 60000.0) p.fail("request_timeout_ms", "must be 10..60000 ms");
  return r;
}

}  // namespace platehand::drivers::hil_instrument
