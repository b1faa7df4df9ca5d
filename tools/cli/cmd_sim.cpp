// platehand sim: dispatches to the simulated-world utilities.
#include <cstdio>
#include <string>

#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

int cmd_sim(const Argv& argv) {
  const std::string usage = "usage: platehand sim render-board|can-device [options]   (--help for them)";
  if (argv.empty()) throw UsageError(usage);
  const Argv rest(argv.begin() + 1, argv.end());
  if (argv[0] == "render-board") return cmd_sim_render_board(rest);
  if (argv[0] == "can-device") return cmd_sim_can_device(rest);
  if (argv[0] == "--help" || argv[0] == "-h") {
    std::puts(usage.c_str());
    return kExitOk;
  }
  throw UsageError("unknown sim utility '" + argv[0] + "'; " + usage);
}

}  // namespace platehand::tools
