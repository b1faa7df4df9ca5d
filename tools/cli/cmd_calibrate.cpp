// platehand calibrate: dispatches to `calibrate camera` and `calibrate handeye`.
#include <cstdio>
#include <string>

#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

int cmd_calibrate(const Argv& argv) {
  const std::string usage = "usage: platehand calibrate camera|handeye [options]   (--help after either)";
  if (argv.empty()) throw UsageError(usage);
  const Argv rest(argv.begin() + 1, argv.end());
  if (argv[0] == "camera") return cmd_calibrate_camera(rest);
  if (argv[0] == "handeye") return cmd_calibrate_handeye(rest);
  if (argv[0] == "--help" || argv[0] == "-h") {
    std::puts(usage.c_str());
    return kExitOk;
  }
  throw UsageError("unknown calibration '" + argv[0] + "'; " + usage);
}

}  // namespace platehand::tools
