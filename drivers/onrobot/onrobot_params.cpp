#include "drivers/onrobot/onrobot_params.hpp"

namespace platehand::drivers::onrobot {

OnRobotParams parse_onrobot_params(const config::YamlReader& p) {
  p.only_keys({"model", "host", "port", "unit_id", "poll_period_ms", "response_timeout_ms", "stale_after_ms",
               "reconnect_period_ms"});
  OnRobotParams r;
  if (!p.has("model")) p.fail("model", "must name the gripper: rg2 or 2fg7");
  const std::string model = p.text("model");
  if (model == "rg2") r.model = Model::kRg2;
  else if (model == "2fg7") r.model = Model::k2fg7;
  else p.fail("model", "must be rg2 or 2fg7, got '" + model + "'");
  r.host = p.text_or("host", r.host);
  if (r.host.empty()) p.fail("host", "must name the Compute Box (an address or host name)");
  const long port = p.integer_or("port", r.port);
  if (port < 1 || port > 65535) p.fail("port", "must be a TCP port 1..65535, got " + std::to_string(port));
  r.port = static_cast<int>(port);
  const long unit = p.integer_or("unit_id", r.unit_id);
  if (unit < 1 || unit > 247) p.fail("unit_id", "must be a Modbus unit id 1..247, got " + std::to_string(unit));
  r.unit_id = static_cast<int>(unit);
  r.poll_period_ms = p.positive_or("poll_period_ms", r.poll_period_ms);
  if (r.poll_period_ms < 1.0 || r.poll_period_ms > 1000.0) p.fail("poll_period_ms", "must be 1..1000 ms");
  r.response_timeout_ms = p.positive_or("response_timeout_ms", r.response_timeout_ms);
  if (r.response_timeout_ms < 5.0 || r.response_timeout_ms > 10000.0) p.fail("response_timeout_ms", "must be 5..10000 ms");
  r.stale_after_ms = p.positive_or("stale_after_ms", r.stale_after_ms);
  if (r.stale_after_ms < r.poll_period_ms || r.stale_after_ms > 10000.0)
    p.fail("stale_after_ms", "must be at least poll_period_ms and at most 10000 ms");
  r.reconnect_period_ms = p.positive_or("reconnect_period_ms", r.reconnect_period_ms);
  if (r.reconnect_period_ms > 60000.0) p.fail("reconnect_period_ms", "must be at most 60000 ms");
  return r;
}

}  // namespace platehand::drivers::onrobot
