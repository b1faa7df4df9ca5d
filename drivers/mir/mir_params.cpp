#include "drivers/mir/mir_params.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace platehand::drivers::mir {

MirParams parse_mir_params(const config::YamlReader& p, const std::string& config_dir) {
  p.only_keys({"host", "port", "user", "password", "password_file", "poll_period_ms", "request_timeout_ms",
               "mission_timeout_s", "slam_error_bound_mm", "dock_error_bound_mm", "max_failed_polls", "link_lost_after_s"});
  MirParams r;
  r.host = p.text_or("host", r.host);
  if (r.host.empty()) p.fail("host", "must name the MiR (an address or host name)");
  const long port = p.integer_or("port", r.port);
  if (port < 1 || port > 65535) p.fail("port", "must be a TCP port 1..65535, got " + std::to_string(port));
  r.port = static_cast<int>(port);
  if (!p.has("user")) p.fail("user", "must name a MiR web-interface user");
  r.user = p.text("user");
  if (p.has("password") == p.has("password_file"))
    p.fail("password_file", "give exactly one of password_file (a file holding the password) or password");
  if (p.has("password")) {
    r.password = p.text("password");
  } else {
    std::filesystem::path file = p.text("password_file");
    if (file.is_relative() && !config_dir.empty()) file = std::filesystem::path(config_dir) / file;
    std::ifstream in(file);
    if (!in) p.fail("password_file", "cannot read '" + file.string() + "'");
    std::getline(in, r.password);
  }
  r.poll_period_ms = p.positive_or("poll_period_ms", r.poll_period_ms);
  if (r.poll_period_ms < 10.0 || r.poll_period_ms > 10000.0) p.fail("poll_period_ms", "must be 10..10000 ms");
  r.request_timeout_ms = p.positive_or("request_timeout_ms", r.request_timeout_ms);
  if (r.request_timeout_ms < 10.0 || r.request_timeout_ms > 60000.0) p.fail("request_timeout_ms", "must be 10..60000 ms");
  r.mission_timeout_s = p.positive_or("mission_timeout_s", r.mission_timeout_s);
  if (r.mission_timeout_s > 3600.0) p.fail("mission_timeout_s", "must be at most 3600 s");
  const long polls = p.integer_or("max_failed_polls", r.max_failed_polls);
  if (polls < 1 || polls > 100) p.fail("max_failed_polls", "must be 1..100");
  r.max_failed_polls = static_cast<int>(polls);
  r.link_lost_after_s = p.positive_or("link_lost_after_s", r.link_lost_after_s);
  if (r.link_lost_after_s > 600.0) p.fail("link_lost_after_s", "must be at most 600 s");
  r.slam_error_bound_mm = p.positive_or("slam_error_bound_mm", r.slam_error_bound_mm);
  r.dock_error_bound_mm = p.positive_or("dock_error_bound_mm", r.dock_error_bound_mm);
  if (r.slam_error_bound_mm > 5000.0 || r.dock_error_bound_mm > 5000.0)
    p.fail("slam_error_bound_mm", "the error bounds must be at most 5000 mm");
  return r;
}

}  // namespace platehand::drivers::mir
