// platehand gripper: bring up a CiA 402 gripper drive and move it once.
#include <cstdio>
#include <iostream>

#include <nlohmann/json.hpp>

#include "drivers/canopen_gripper/gripper_driver.hpp"
#include "rt/clock.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand gripper --bus SPEC --node N (--open | --close | --width MM) [--force N] [--speed MM_S]\n"
    "                         [--counts-per-mm C] [--rated-force N] [--max-width MM] [--timeout S] [--record FILE] [--json]\n"
    "  Configures the CiA 402 drive at node N (profile position mode, PDO mapping, heartbeat), enables it,\n"
    "  moves the fingers to --width (--open: the maximum width, --close: 0) with --force (default 20 N)\n"
    "  at --speed (default 50 mm/s), and waits until the target is reached or a grip is detected\n"
    "  (stopped short of the target at the force limit), up to --timeout (default 5 s).\n"
    "  Defaults: 100 counts/mm, 140 N at rated torque, 110 mm maximum width.\n"
    "  Exit: 0 reached or gripped; 1 timeout, fault or no answer; 2 bad arguments; 3 bus cannot be opened.\n";
}  // namespace

int cmd_gripper(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json", "--open", "--close"},
                  {"--bus", "--node", "--width", "--force", "--speed", "--counts-per-mm", "--rated-force", "--max-width",
                   "--timeout", "--record"});
  drivers::canopen::GripperParams p = drivers::canopen::default_gripper_params();
  p.bus = args.required_text("--bus");
  p.record = args.text("--record", "");
  if (!args.has("--node")) throw UsageError("--node is required (the drive's CANopen node id, 1..127)");
  p.node = static_cast<std::uint8_t>(args.integer("--node", 1, 1, 127));
  p.counts_per_mm = args.number("--counts-per-mm", p.counts_per_mm, 1e-3, 1e6);
  p.rated_force_n = args.number("--rated-force", p.rated_force_n, 1e-3, 1e5);
  p.max_width_mm = args.number("--max-width", p.max_width_mm, 1.0, 1000.0);
  const int modes = (args.flag("--open") ? 1 : 0) + (args.flag("--close") ? 1 : 0) + (args.has("--width") ? 1 : 0);
  if (modes != 1) throw UsageError("give exactly one of --open, --close or --width MM");
  const double width_mm = args.flag("--open") ? p.max_width_mm
                          : args.flag("--close") ? 0.0
                                                 : args.number("--width", 0.0, 0.0, p.max_width_mm);
  hal::GripperCommand command;
  command.width_m = width_mm * 1e-3;
  command.force_n = args.number("--force", 20.0, 0.0, p.rated_force_n);
  command.speed_mps = args.number("--speed", 50.0, 0.1, 1000.0) * 1e-3;
  const double timeout_s = args.number("--timeout", 5.0, 0.1, 600.0);
  const bool json = args.flag("--json");

  rt::MonotonicClock clock;
  drivers::canopen::GripperDriver driver(p, clock);
  const hal::CallbackReturn configured = driver.configure();
  if (configured == hal::CallbackReturn::kError) throw drivers::can::BusError(driver.last_error());
  if (configured != hal::CallbackReturn::kSuccess || driver.activate() != hal::CallbackReturn::kSuccess) {
    std::fprintf(stderr, "platehand gripper: %s\n", driver.last_error().c_str());
    return kExitFailure;
  }
  hal::GripperState s;
  const std::int64_t start = clock.now_ns();
  std::int64_t deadline = start;
  bool done = false;
  int settle = 0;
  while (clock.now_ns() - start < static_cast<std::int64_t>(timeout_s * 1e9)) {
    deadline += 1'000'000;
    clock.sleep_until(deadline);
    (void)driver.write(hal::CycleInfo{clock.now_ns(), 1'000'000}, command);
    (void)driver.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s);
    if (s.fault) break;
    // Wait a few cycles after the set-point so `busy` reflects the new target.
    if (++settle > 20 && (s.grip_detected || !s.busy)) {
      done = true;
      break;
    }
  }
  const double elapsed_s = static_cast<double>(clock.now_ns() - start) * 1e-9;
  const std::string outcome = s.fault ? "fault" : !done ? "timeout" : s.grip_detected ? "gripped" : "reached";
  if (json) {
    nlohmann::json j = {{"bus", p.bus}, {"node", p.node}, {"target_mm", width_mm}, {"width_mm", s.width_m * 1e3},
                        {"force_n", s.force_n}, {"grip_detected", s.grip_detected}, {"outcome", outcome},
                        {"fault", hal::to_string(s.fault_cause)}, {"device_error_code", s.device_error_code},
                        {"drive_state", drivers::canopen::to_string(driver.drive_state())}, {"seconds", elapsed_s}};
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("node %u: %s at %.2f mm (target %.2f mm), force %.1f N, drive %s%s%s, %.2f s\n", p.node, outcome.c_str(),
                s.width_m * 1e3, width_mm, s.force_n, drivers::canopen::to_string(driver.drive_state()),
                s.fault ? ", fault: " : "", s.fault ? hal::to_string(s.fault_cause) : "", elapsed_s);
  }
  (void)driver.deactivate();
  return outcome == "reached" || outcome == "gripped" ? kExitOk : kExitFailure;
}

}  // namespace platehand::tools
