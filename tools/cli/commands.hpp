#pragma once
// Subcommands of the one `platehand` binary. Each takes its own argv (after the
// subcommand name) and returns the process exit code. Exceptions are caught in main.
#include <string>
#include <vector>

namespace platehand::tools {

using Argv = std::vector<std::string>;

int cmd_probe(const Argv& args);
int cmd_latency(const Argv& args);
int cmd_localize(const Argv& args);
int cmd_eval(const Argv& args);
int cmd_eval_markers(const Argv& args);
int cmd_eval_schedule(const Argv& args);
int cmd_eval_fleet_load(const Argv& args);
int cmd_detect(const Argv& args);
int cmd_sim_render_board(const Argv& args);
int cmd_calibrate_camera(const Argv& args);
int cmd_calibrate_handeye(const Argv& args);
int cmd_calibrate(const Argv& args);
int cmd_sim(const Argv& args);
int cmd_run(const Argv& args);
int cmd_experiment(const Argv& args);
int experiment_throughput(const Argv& args);  // `experiment throughput`
int cmd_can(const Argv& args);
int cmd_ft(const Argv& args);
int cmd_gripper(const Argv& args);
int cmd_sim_can_device(const Argv& args);
int cmd_eval_can_stream(const Argv& args);
int cmd_config(const Argv& args);
int cmd_serve(const Argv& args);
int cmd_ctl(const Argv& args);
int cmd_hil(const Argv& args);
int cmd_fleet(const Argv& args);

// Shared by run and config check: the plate's path through the lab's protocol (a pick
// where a plate is, a place with a plate in R2, a run on a loaded instrument).
}  // namespace platehand::tools
namespace platehand::config { struct LabConfig; }
namespace platehand::tools {
void check_protocol_custody(const config::LabConfig& lab);

// Exit codes shared by all subcommands.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;   // the job ran and did not meet its goal
inline constexpr int kExitUsage = 2;     // bad arguments
inline constexpr int kExitConfig = 3;    // bad configuration / input file

}  // namespace platehand::tools
