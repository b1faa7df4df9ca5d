// platehand: one binary, git-style subcommands.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include <opencv2/core/utils/logger.hpp>

#include "config/yaml_reader.hpp"
#include "drivers/can/can_bus.hpp"
#include "tools/app/driver_registry.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const platehand::tools::Argv&);
};

const Command kCommands[] = {
    {"run", "run the CMC protocol in the simulated lab (the main job)", platehand::tools::cmd_run},
    {"experiment", "the study's experiments: mockup, instruments", platehand::tools::cmd_experiment},
    {"probe", "touch-probe instrument faces in the simulated cell and report contact statistics",
     platehand::tools::cmd_probe},
    {"localize", "instrument pose from measured touch contacts (JSON file)", platehand::tools::cmd_localize},
    {"eval", "evaluations: localize, handeye, markers, can-stream", platehand::tools::cmd_eval},
    {"detect", "detect markers and their poses on recorded or live frames", platehand::tools::cmd_detect},
    {"calibrate", "calibrate camera (ChArUco images) or handeye (in the simulated cell)", platehand::tools::cmd_calibrate},
    {"sim", "simulated-cell utilities: render-board, can-device", platehand::tools::cmd_sim},
    {"can", "CAN bus tools: dump (candump with our devices' frames decoded)", platehand::tools::cmd_can},
    {"ft", "bring up a Robotous RFT force/torque sensor on a CAN bus and show its wrench", platehand::tools::cmd_ft},
    {"gripper", "bring up a CiA 402 gripper drive on CANopen and move it", platehand::tools::cmd_gripper},
    {"latency", "run the RT loop on the real clock (SCHED_FIFO) and report cycle latency", platehand::tools::cmd_latency},
};

void print_usage(std::FILE* out) {
  std::fprintf(out, "usage: platehand <command> [options]   (platehand <command> --help for its options)\n\ncommands:\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  // Every error the user sees names the argument or the file and key; OpenCV's own log
  // lines would only repeat it in library words.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
      std::strcmp(argv[1], "help") == 0) {
    print_usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? platehand::tools::kExitUsage : platehand::tools::kExitOk;
  }
  const std::string name = argv[1];
  platehand::tools::Argv rest(argv + 2, argv + argc);
  for (const Command& c : kCommands) {
    if (name != c.name) continue;
    try {
      return c.run(rest);
    } catch (const platehand::tools::UsageError& e) {
      std::fprintf(stderr, "platehand %s: %s\n", c.name, e.what());
      return platehand::tools::kExitUsage;
    } catch (const platehand::config::ConfigError& e) {
      std::fprintf(stderr, "platehand %s: config error: %s\n", c.name, e.what());
      return platehand::tools::kExitConfig;
    } catch (const platehand::app::DeviceBringUpError& e) {
      std::fprintf(stderr, "platehand %s: device error: %s\n", c.name, e.what());
      return platehand::tools::kExitConfig;
    } catch (const platehand::drivers::can::BusError& e) {
      std::fprintf(stderr, "platehand %s: bus error: %s\n", c.name, e.what());
      return platehand::tools::kExitConfig;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "platehand %s: error: %s\n", c.name, e.what());
      return platehand::tools::kExitFailure;
    }
  }
  std::fprintf(stderr, "platehand: unknown command '%s'\n\n", name.c_str());
  print_usage(stderr);
  return platehand::tools::kExitUsage;
}
