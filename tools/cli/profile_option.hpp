#pragma once
// --profile study|ideal on the eval and experiment commands: the simulated world's realism
// profile (docs/sim.md), over robot.yaml's sim.profile. Non-RT.
#include <string>

#include "config/robot_config.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "tools/cli/args.hpp"

namespace platehand::tools {

inline constexpr const char* kProfileOption = "--profile";

// --profile's value, or `fallback` without it; UsageError naming --profile for anything
// but study or ideal.
drivers::sim::SimProfile profile_option(const Args& args, drivers::sim::SimProfile fallback);

// Sets robot.sim's profile from --profile when given; UsageError naming --profile for
// anything but study or ideal. Returns the profile in force ("study" or "ideal").
std::string apply_profile_option(const Args& args, config::RobotConfig& robot);

}  // namespace platehand::tools
