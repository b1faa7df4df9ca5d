// platehand: one binary, git-style subcommands.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>
#include <algorithm>

#include <nlohmann/json.hpp>

#include <opencv2/core/utils/logger.hpp>

#include "config/yaml_reader.hpp"
#include "rt/loop_thread.hpp"
#include "drivers/can/can_bus.hpp"
#include "tools/bringup/device_table.hpp"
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
    {"version", "print the version and the git commit it was built from", nullptr},
    {"detect", "detect markers and their poses on recorded or live frames", platehand::tools::cmd_detect},
    {"calibrate", "calibrate camera (ChArUco images) or handeye (in the simulated cell)", platehand::tools::cmd_calibrate},
    {"sim", "simulated-cell utilities: render-board, can-device", platehand::tools::cmd_sim},
    {"can", "CAN bus tools: dump (candump with our devices' frames decoded)", platehand::tools::cmd_can},
    {"ft", "bring up a Robotous RFT force/torque sensor on a CAN bus and show its wrench", platehand::tools::cmd_ft},
    {"gripper", "bring up a CiA 402 gripper drive on CANopen and move it", platehand::tools::cmd_gripper},
    {"serve", "the boot service: drivers up, the RT loop cycling, jobs over an HTTP API", platehand::tools::cmd_serve},
    {"hil", "hardware in the loop: the simulated world in its own process, every device on its real wire",
     platehand::tools::cmd_hil},
    {"fleet", "a VDA 5050 master control: a batch's transfers over MQTT to several robots", platehand::tools::cmd_fleet},
    {"ctl", "client of serve's API: status, submit, job, watch, abort, ack, resume, reset, resolve", platehand::tools::cmd_ctl},
    {"config", "print the effective configuration, check it, or print its schema", platehand::tools::cmd_config},
    {"latency", "run the RT loop on the real clock (SCHED_FIFO) and report cycle latency", platehand::tools::cmd_latency},
};

// Under --json an error is a JSON object on stdout too, so a script reading stdout sees it.
int report_error(const char* command, bool json, int code, const char* kind, const std::string& message,
                 const std::string& file = {}, const std::string& key = {}) {
  std::fprintf(stderr, "platehand %s: %s%s\n", command, kind, message.c_str());
  if (json) {
    nlohmann::json e = {{"code", code == platehand::tools::kExitUsage    ? "bad_argument"
                                 : code == platehand::tools::kExitConfig ? "bad_config"
                                                                         : "failed"},
                        {"exit_code", code},
                        {"message", message}};
    if (!file.empty()) e["file"] = file;
    if (!key.empty()) e["key"] = key;
    std::printf("%s\n", nlohmann::json{{"error", e}}.dump(2).c_str());
  }
  return code;
}

void print_usage(std::FILE* out) {
  std::fprintf(out, "usage: platehand <command> [options]   (platehand <command> --help for its options)\n"
                   "       platehand --version\n\ncommands:\n");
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
  if (name == "--version" || name == "version") {
    std::printf("platehand %s (commit %s)\n", PLATEHAND_VERSION, PLATEHAND_GIT_COMMIT);
    return platehand::tools::kExitOk;
  }
  platehand::tools::Argv rest(argv + 2, argv + argc);
  const bool json = std::find(rest.begin(), rest.end(), "--json") != rest.end();
  using platehand::tools::kExitConfig;
  for (const Command& c : kCommands) {
    if (name != c.name || !c.run) continue;
    try {
      return c.run(rest);
    } catch (const platehand::tools::UsageError& e) {
      return report_error(c.name, json, platehand::tools::kExitUsage, "", e.what());
    } catch (const platehand::tools::InputError& e) {
      return report_error(c.name, json, kExitConfig, "input error: ", e.what());
    } catch (const platehand::config::ConfigError& e) {
      return report_error(c.name, json, kExitConfig, "config error: ", e.what(), e.file(), e.key());
    } catch (const platehand::bringup::DeviceBringUpError& e) {
      return report_error(c.name, json, kExitConfig, "device error: ", e.what());
    } catch (const platehand::drivers::can::BusError& e) {
      return report_error(c.name, json, kExitConfig, "bus error: ", e.what());
    } catch (const platehand::rt::LoopStalled& e) {
      // A driver call blocked the RT thread, which may still hold objects being torn
      // down: report and leave at once instead of running static destructors.
      const int code = report_error(c.name, json, platehand::tools::kExitFailure, "error: ", e.what());
      std::fflush(nullptr);
      std::_Exit(code);
    } catch (const std::exception& e) {
      return report_error(c.name, json, platehand::tools::kExitFailure, "error: ", e.what());
    }
  }
  std::fprintf(stderr, "platehand: unknown command '%s'\n\n", name.c_str());
  print_usage(stderr);
  return platehand::tools::kExitUsage;
}
