// platehand hil: the simulated world in its own process, serving every device of the
// study's robot on its real wire, for a controller (platehand run / serve) in another.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "drivers/sim/hil/hil_world.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/batch_report.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/run_report.hpp"
#include "tools/cli/stop_signal.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand hil [--lab FILE] [--config FILE] [--seed S] [--faults FILE] [--write-robot FILE]\n"
    "                     [--duration S] [--plates N | --batch FILE] [--json]\n"
    "  Hardware in the loop: runs the simulated world (the lab's instruments and plate, both arms, the\n"
    "  grippers, the wrist camera, the base) in this process on the real clock and serves each device on its\n"
    "  real wire: EGM (UDP) for R1 and R2, the Robotous RFT on a CAN bus, Modbus TCP for the OnRobot 2FG7\n"
    "  (R1) and RG2 (R2), MJPEG over HTTP for the wrist camera, the MiR REST API, and the HIL instrument\n"
    "  interface (JSON over HTTP, a test interface). It prints where each is served; --write-robot FILE\n"
    "  writes a robot.yaml whose drivers reach them (--config's file without its sim: block, or the\n"
    "  built-in one), so `platehand run --config FILE --lab SAME_LAB` drives this world across processes.\n"
    "  Ports and addresses: robot.yaml sim.hil (`platehand config schema`); every server binds 127.0.0.1\n"
    "  unless sim.hil.bind_address says otherwise. The EGM ports are the controller's (6510, 6511).\n"
    "  --faults FILE: a YAML list of scripted faults, each triggered at_s seconds after R1's EGM session\n"
    "  began or on an instrument call (on: INSTRUMENT.CALL, nth: N, after_s: S; the call `docked`: the MiR\n"
    "  docked at the instrument's station): egm_drop {arm, ms}, ft_stop {ms; 0: for\n"
    "  good}, can_bus_off {ms}, gripper_timeout {arm, ms}, camera_freeze {ms}, instrument_moved {instrument,\n"
    "  dx_mm, dy_mm, dyaw_deg}, mir_abort {}.\n"
    "  It runs until SIGINT or SIGTERM (or --duration S), then reports as the referee: every placement's\n"
    "  score from the world's truth, the faults fired, what each device side counted (text, or --json on\n"
    "  stdout). Exit 0 when every placement scored 1, 1 when one did not or none happened, 3 on a bad config\n"
    "  or faults file.\n"
    "  The world's truth is the lab file with each instrument off by a seeded error, uniform within\n"
    "  sim.hil.map_error_mm (3) in x and y and map_error_deg (1) in yaw, as a real lab map is approximate;\n"
    "  the report says each instrument's error (truth_error).\n"
    "  --plates N or --batch FILE: the world starts with a batch's plates where it says they start (P001 ...\n"
    "  in storage slots 0 ..., or the batch file's ids and slots), for `platehand run` with the same batch.\n"
    "  Defaults: the built-in lab and robot.yaml, --seed sim.seed (1), no faults, no --duration, one plate\n"
    "  (P001) in storage's slot 0.\n";

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw UsageError("--write-robot: cannot write '" + path + "'");
    out << text;
  }
  std::filesystem::rename(tmp, path);
}
}  // namespace

int cmd_hil(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--lab", "--config", "--seed", "--faults", "--write-robot", "--duration", "--plates", "--batch"});
  const std::string robot_path = args.text("--config", "");
  const config::RobotConfig robot = robot_path.empty() ? config::default_robot_config() : config::load_robot_config(robot_path);
  const drivers::sim::SimWorldParams sim_world = drivers::sim::parse_sim_params(robot);
  const drivers::sim::HilEndpoints endpoints = drivers::sim::parse_hil_endpoints(robot);
  const config::LabConfig lab = args.has("--lab") ? config::load_lab_config(args.text("--lab", "")) : config::default_lab_config();
  const std::uint64_t seed = args.seed("--seed", sim_world.cell.seed);
  const double duration_s = args.number("--duration", 0.0, 0.0, 86400.0);
  std::vector<drivers::sim::HilFault> faults;
  if (args.has("--faults")) faults = drivers::sim::load_hil_faults(args.text("--faults", ""), lab);
  const bool json = args.flag("--json");
  std::vector<drivers::sim::HilPlate> plates;
  if (const std::optional<config::BatchConfig> batch = batch_from_args(args, lab)) {
    for (const fsm::executor::PlateCustody& c : fsm::batch::start_custody(*batch, lab)) {
      if (c.held())
        throw UsageError(std::string(args.has("--plates") ? "--plates" : "--batch") + ": plate " + c.id +
                         " starts in R2, which platehand hil's world cannot start with");
      plates.push_back({c.id, c.instrument, fsm::batch::world_slot(c, lab)});
    }
  }

  drivers::sim::HilWorld world(robot, lab, seed, endpoints, faults, plates);
  std::FILE* info = json ? stderr : stdout;
  std::fprintf(info, "platehand hil: serving the simulated world (lab %s, seed %llu)\n", lab.source.c_str(),
               static_cast<unsigned long long>(seed));
  for (const std::string& line : world.endpoint_lines()) std::fprintf(info, "  %s\n", line.c_str());
  for (const drivers::sim::HilFault& f : faults) std::fprintf(info, "  fault scripted: %s\n", f.label.c_str());
  if (args.has("--write-robot")) {
    const std::string path = args.text("--write-robot", "");
    write_file_atomically(path, world.controller_robot_yaml(robot_path));
    std::fprintf(info, "  robot.yaml for the controller: %s\n", path.c_str());
  }
  std::fflush(info);

  const StopSignalScope stop;
  const auto start = std::chrono::steady_clock::now();
  bool announced = false;
  while (!StopSignalScope::received()) {
    world.tick();
    if (!announced && world.controller_connected()) {
      std::fprintf(stderr, "platehand hil: R1's EGM session began (the controller answers)\n");
      announced = true;
    }
    if (duration_s > 0.0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= duration_s)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  world.stop();
  const nlohmann::json report = world.report();
  // No placement at all is no success: the referee has nothing to vouch for.
  bool all_seated = !report["placements"].empty();
  for (const auto& p : report["placements"]) all_seated = all_seated && p["score"].get<double>() >= 1.0;
  if (json) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("referee: %zu placement(s)\n", report["placements"].size());
    for (const auto& p : report["placements"])
      std::printf("  %-6s %-20s score %.1f (%s)  dx %+.2f mm  dy %+.2f mm  dyaw %+.2f deg\n",
                  p["plate"].get<std::string>().c_str(), p["instrument"].get<std::string>().c_str(), p["score"].get<double>(), p["outcome"].get<std::string>().c_str(),
                  p["dx_mm"].get<double>(), p["dy_mm"].get<double>(), p["dyaw_deg"].get<double>());
    if (report["placements"].empty()) std::printf("  no placement happened: exit 1\n");
    if (report["plates"].size() > 1) {
      for (const auto& p : report["plates"])
        std::printf("  plate %s now: %s\n", p["id"].get<std::string>().c_str(), p["at"].get<std::string>().c_str());
    } else {
      std::printf("  plate now: %s\n", report["plate_location"].get<std::string>().c_str());
    }
    for (const auto& [name, e] : report["truth_error"].items())
      std::printf("  truth of %-18s off the lab file by %+.2f, %+.2f mm, %+.2f deg\n", name.c_str(), e["dx_mm"].get<double>(),
                  e["dy_mm"].get<double>(), e["dyaw_deg"].get<double>());
    for (const auto& f : report["faults_fired"]) std::printf("  fault fired: %s\n", f.get<std::string>().c_str());
    const auto& d = report["devices"];
    for (const char* arm : {"r1", "r2"})
      std::printf("  %s EGM: %llu sent, %llu answers, %llu comm timeouts, round trip p50 %.0f p99 %.0f us\n", arm,
                  static_cast<unsigned long long>(d[arm]["sent"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(d[arm]["targets"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(d[arm]["comm_timeouts"].get<std::uint64_t>()),
                  d[arm]["round_trip_us"]["p50"].get<double>(), d[arm]["round_trip_us"]["p99"].get<double>());
    std::printf("  world loop: %llu cycles, %llu missed\n",
                static_cast<unsigned long long>(report["world_loop"]["cycles"].get<std::uint64_t>()),
                static_cast<unsigned long long>(report["world_loop"]["missed_cycles"].get<std::uint64_t>()));
  }
  warn_if_overloaded("platehand hil (the world's loop)", report["world_loop"]["cycles"].get<std::uint64_t>(),
                     report["world_loop"]["missed_cycles"].get<std::uint64_t>(), -1.0);
  return all_seated ? kExitOk : kExitFailure;
}

}  // namespace platehand::tools
