#include "drivers/abb_egm/egm_params.hpp"

#include <arpa/inet.h>

namespace platehand::drivers::abb_egm {

EgmParams parse_egm_params(const config::YamlReader& p, int default_port) {
  p.only_keys({"listen_address", "port", "stale_after_ms", "session_timeout_ms", "admittance_mass_kg",
               "velocity_filter_hz", "send_speed_ref", "io_priority"});
  EgmParams r;
  r.port = default_port;
  r.listen_address = p.text_or("listen_address", r.listen_address);
  in_addr a{};
  if (inet_pton(AF_INET, r.listen_address.c_str(), &a) != 1)
    p.fail("listen_address", "must be an IPv4 address such as 0.0.0.0 or 192.168.125.10, got '" + r.listen_address + "'");
  const long port = p.integer_or("port", r.port);
  if (port < 1 || port > 65535) p.fail("port", "must be a UDP port 1..65535, got " + std::to_string(port));
  r.port = static_cast<int>(port);
  r.stale_after_ms = p.positive_or("stale_after_ms", r.stale_after_ms);
  if (r.stale_after_ms < 4.0 || r.stale_after_ms > 200.0)
    p.fail("stale_after_ms", "must be 4..200 ms (EGM sends every 4 ms at the fastest)");
  r.session_timeout_ms = p.positive_or("session_timeout_ms", r.session_timeout_ms);
  if (r.session_timeout_ms > 60000.0) p.fail("session_timeout_ms", "must be at most 60000 ms");
  r.admittance_mass_kg = p.positive_or("admittance_mass_kg", r.admittance_mass_kg);
  if (r.admittance_mass_kg < 0.05 || r.admittance_mass_kg > 100.0) p.fail("admittance_mass_kg", "must be 0.05..100 kg");
  r.velocity_filter_hz = p.positive_or("velocity_filter_hz", r.velocity_filter_hz);
  if (r.velocity_filter_hz > 125.0) p.fail("velocity_filter_hz", "must be at most 125 Hz (half the 250 Hz EGM rate)");
  r.send_speed_ref = p.boolean_or("send_speed_ref", r.send_speed_ref);
  const long priority = p.integer_or("io_priority", r.io_priority);
  if (priority < 0 || priority > 98) p.fail("io_priority", "must be 0 (normal scheduling) or a SCHED_FIFO priority 1..98");
  r.io_priority = static_cast<int>(priority);
  return r;
}

}  // namespace platehand::drivers::abb_egm
