// platehand sim can-device: the simulated world's CAN devices served on a bus, on the
// real clock, for bring-up tests of `ft`, `gripper` and `can dump` without hardware.
#include <csignal>
#include <cstdio>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "drivers/can/can_bus.hpp"
#include "drivers/sim/device_ends/cia402_drive.hpp"
#include "drivers/sim/device_ends/rft_device.hpp"
#include "rt/clock.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/can_common.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand sim can-device --bus SPEC [--device rft|gripper|both] [--rft-ids CMD,R1,R2] [--node N]\n"
    "                                [--preload-n FX,FY,FZ] [--object-mm W] [--silent-after S] [--seconds S] [--json]\n"
    "  Serves the simulated Robotous RFT (default ids 0x64,0x01,0x02; the probe in free air, reading\n"
    "  --preload-n, default 0.6,-0.4,1.1 N, plus noise until biased) and/or the simulated CiA 402\n"
    "  gripper drive (node --node, default 1; --object-mm puts an object of that width between the\n"
    "  fingers) on SPEC at 1 kHz on the real clock, until --seconds (default: until SIGINT/SIGTERM).\n"
    "  --silent-after S stops all its traffic after S seconds (a device that dies). At the end it prints\n"
    "  what it served (commands, samples, SDOs, PDOs); --json prints that as one object on stdout.\n";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

Eigen::Vector3d parse_vector3(const std::string& text, const std::string& flag) {
  std::stringstream in(text);
  std::string part;
  Eigen::Vector3d v;
  int i = 0;
  while (std::getline(in, part, ',')) {
    char* end = nullptr;
    const double x = std::strtod(part.c_str(), &end);
    if (i >= 3 || part.empty() || *end != '\0' || !std::isfinite(x))
      throw UsageError(flag + " expects three numbers X,Y,Z, got '" + text + "'");
    v(i++) = x;
  }
  if (i != 3) throw UsageError(flag + " expects three numbers X,Y,Z, got '" + text + "'");
  return v;
}
}  // namespace

int cmd_sim_can_device(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--bus", "--device", "--rft-ids", "--node", "--preload-n", "--object-mm", "--silent-after",
                             "--seconds"});
  const std::string spec = args.required_text("--bus");
  const std::string which = args.text("--device", "both");
  if (which != "rft" && which != "gripper" && which != "both") throw UsageError("--device must be rft, gripper or both");
  const double seconds = args.number("--seconds", 0.0, 0.0, 1e7);
  const double silent_after = args.number("--silent-after", 0.0, 0.0, 1e7);
  drivers::sim::SimCell cell(drivers::sim::default_cell_params());
  if (args.has("--object-mm")) cell.set_object_between_fingers(args.number("--object-mm", 0.0, 1.0, 200.0) * 1e-3);
  std::unique_ptr<drivers::sim::SimRftDevice> rft;
  std::unique_ptr<drivers::sim::SimCia402Drive> drive;
  if (which != "gripper") {
    drivers::sim::SimRftDeviceParams p;
    p.ids = parse_rft_ids(args.text("--rft-ids", "0x64,0x01,0x02"), "--rft-ids");
    if (args.has("--preload-n")) p.preload_n = parse_vector3(args.text("--preload-n", ""), "--preload-n");
    p.drift_n_per_s = 0.0;  // a bring-up check wants a steady reading
    rft = std::make_unique<drivers::sim::SimRftDevice>(cell, drivers::sim::ArmId::kR1, drivers::can::open_can_bus(spec), p);
  }
  if (which != "rft") {
    drivers::sim::SimCia402Params p;
    p.node = static_cast<std::uint8_t>(args.integer("--node", 1, 1, 127));
    drive = std::make_unique<drivers::sim::SimCia402Drive>(cell, drivers::can::open_can_bus(spec), p);
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  rt::MonotonicClock clock;
  const std::int64_t start = clock.now_ns();
  std::fprintf(stderr, "sim can-device: serving %s on %s\n", which.c_str(), spec.c_str());
  for (std::int64_t deadline = start; !g_stop;) {
    const std::int64_t now = clock.now_ns();
    const double t = static_cast<double>(now - start) * 1e-9;
    if (seconds > 0.0 && t >= seconds) break;
    const bool silent = silent_after > 0.0 && t >= silent_after;
    if (rft) {
      rft->set_silent(silent);
      rft->poll(now);
    }
    if (drive) {
      drive->set_silent(silent);
      drive->poll(now);
    }
    deadline += 1'000'000;
    clock.sleep_until(deadline);
  }
  if (args.flag("--json")) {
    nlohmann::json j = {{"bus", spec}};
    if (rft) j["rft"] = {{"commands", rft->counters().commands}, {"bad_commands", rft->counters().bad_commands},
                         {"samples_sent", rft->counters().samples_sent}};
    if (drive) j["drive"] = {{"sdo_requests", drive->counters().sdo_requests}, {"sdo_aborts", drive->counters().sdo_aborts},
                             {"rpdos", drive->counters().rpdos}, {"tpdos_sent", drive->counters().tpdos_sent},
                             {"heartbeats_sent", drive->counters().heartbeats_sent}};
    std::cout << j.dump(2) << std::endl;
  }
  if (rft)
    std::fprintf(stderr, "sim can-device: rft answered %llu commands, sent %llu samples\n",
                 static_cast<unsigned long long>(rft->counters().commands),
                 static_cast<unsigned long long>(rft->counters().samples_sent));
  if (drive)
    std::fprintf(stderr, "sim can-device: drive answered %llu SDOs, took %llu RPDOs, sent %llu TPDOs\n",
                 static_cast<unsigned long long>(drive->counters().sdo_requests),
                 static_cast<unsigned long long>(drive->counters().rpdos),
                 static_cast<unsigned long long>(drive->counters().tpdos_sent));
  return kExitOk;
}

}  // namespace platehand::tools
