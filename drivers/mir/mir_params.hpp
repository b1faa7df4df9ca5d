#pragma once
// robot.yaml `drivers.base: {type: mir, params: {...}}`. Non-RT.
#include <string>

#include "config/yaml_reader.hpp"

namespace platehand::drivers::mir {

struct MirParams {
  std::string host = "192.168.12.20";  // the MiR's factory address on its own Wi-Fi
  int port = 80;
  std::string user;                    // required: a MiR web-interface user
  std::string password;                // from password_file (or password, for tests)
  double poll_period_ms = 250.0;       // GET /mission_queue/{id} while a mission runs
  double request_timeout_ms = 2000.0;  // one HTTP request
  double mission_timeout_s = 300.0;    // a mission not Done by then is deleted and failed
  // A lost link fails the motion long before mission_timeout_s: after this many failed
  // polls in a row, or at the first failed poll this long after the last good answer.
  int max_failed_polls = 4;
  double link_lost_after_s = 5.0;
  double slam_error_bound_mm = 50.0;   // the pose estimate's bound after navigating (study 2.1)
  double dock_error_bound_mm = 10.0;   // ... after docking at a VL marker
};

// `password_file` is read relative to `config_dir` (robot.yaml's folder).
MirParams parse_mir_params(const config::YamlReader& params, const std::string& config_dir);

}  // namespace platehand::drivers::mir
