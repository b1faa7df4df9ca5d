#include "tools/cli/profile_option.hpp"

#include "drivers/sim/world/sim_params.hpp"

namespace platehand::tools {

drivers::sim::SimProfile profile_option(const Args& args, drivers::sim::SimProfile fallback) {
  if (!args.has(kProfileOption)) return fallback;
  const std::string text = args.text(kProfileOption, "");
  drivers::sim::SimProfile profile = fallback;
  if (!drivers::sim::parse_sim_profile(text, profile))
    throw UsageError(std::string(kProfileOption) + ": must be study or ideal, got '" + text + "'");
  return profile;
}

std::string apply_profile_option(const Args& args, config::RobotConfig& robot) {
  if (args.has(kProfileOption)) {
    const std::string text = drivers::sim::to_string(profile_option(args, drivers::sim::SimProfile::kStudy));
    if (!robot.sim.node || !robot.sim.node.IsMap()) robot.sim.node = YAML::Node(YAML::NodeType::Map);
    robot.sim.node = YAML::Clone(robot.sim.node);  // the caller's config may share the node
    robot.sim.node["profile"] = text;
  }
  return drivers::sim::to_string(drivers::sim::parse_sim_params(robot).profile);
}

}  // namespace platehand::tools
