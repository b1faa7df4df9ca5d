// platehand can dump: candump for our devices, with each known frame decoded.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>

#include <nlohmann/json.hpp>

#include "drivers/can/can_bus.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/can_common.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {

constexpr const char* kHelp =
    "usage: platehand can dump --bus SPEC [--count N] [--seconds S] [--rft-ids CMD,R1,R2] [--record FILE] [--json]\n"
    "  Prints every frame on the bus (like candump) and what it means for the devices platehand\n"
    "  knows: Robotous RFT commands and replies (ids from --rft-ids, default 0x64,0x01,0x02) and\n"
    "  CANopen NMT, SYNC, EMCY, PDO, SDO and heartbeat frames. Stops after --count frames,\n"
    "  after --seconds (default: run until Ctrl-C), or at the end of a log: replay.\n"
    "  --json prints one JSON object per frame; a summary goes to stderr.\n"
    "  Bus specs: ";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int cmd_can(const Argv& argv) {
  const std::string help = std::string(kHelp) + drivers::can::kBusSpecHelp + "\n";
  if (argv.empty() || argv[0] == "--help" || argv[0] == "-h") {
    if (argv.empty()) throw UsageError("usage: platehand can dump --bus SPEC [options]   (--help for them)");
    std::fputs(help.c_str(), stdout);
    return kExitOk;
  }
  if (argv[0] != "dump") throw UsageError("unknown can tool '" + argv[0] + "'; usage: platehand can dump --bus SPEC");
  const Argv rest(argv.begin() + 1, argv.end());
  if (wants_help(rest, help.c_str())) return kExitOk;
  const Args args(rest, {"--json"}, {"--bus", "--count", "--seconds", "--rft-ids", "--record"});
  const std::string spec = args.required_text("--bus");
  const long count = args.integer("--count", 0, 0, 1'000'000'000);
  const double seconds = args.number("--seconds", 0.0, 0.0, 1e7);
  const auto ids = parse_rft_ids(args.text("--rft-ids", "0x64,0x01,0x02"), "--rft-ids");
  const bool json = args.flag("--json");
  auto bus = drivers::can::open_can_bus(drivers::can::BusOptions{spec, args.text("--record", ""), 1 << 20});
  bus->set_receive_filter({});
  std::fprintf(stderr, "can dump: listening on %s\n", spec.c_str());  // scripts wait for this line
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const auto start = std::chrono::steady_clock::now();
  long seen = 0;
  drivers::can::CanFrame frames[64];
  while (!g_stop) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (seconds > 0.0 && elapsed >= seconds) break;
    if (count > 0 && seen >= count) break;
    const std::size_t n = bus->receive(frames);
    for (std::size_t i = 0; i < n && (count == 0 || seen < count); ++i, ++seen) {
      const auto& f = frames[i];
      const std::string meaning = describe_frame(f, ids);
      if (json) {
        nlohmann::json j = {{"stamp_s", static_cast<double>(f.stamp_ns) * 1e-9}, {"id", f.id}, {"extended", f.extended},
                            {"remote", f.remote}, {"error", f.error}, {"dlc", f.dlc}};
        j["data"] = std::vector<int>(f.data.begin(), f.data.begin() + (f.remote ? 0 : f.dlc));
        if (!meaning.empty()) j["meaning"] = meaning;
        std::cout << j.dump() << "\n";
      } else {
        std::printf("(%.6f) %s  %s%s%s\n", static_cast<double>(f.stamp_ns) * 1e-9, bus->channel().c_str(),
                    frame_text(f).c_str(), meaning.empty() ? "" : "   ", meaning.c_str());
      }
    }
    std::fflush(stdout);
    if (n == 0) {
      if (bus->finished()) break;
      bus->wait_readable(50'000'000);
    }
  }
  const auto& c = bus->counters();
  std::fprintf(stderr, "can dump: %ld frames; bus %s; kernel drops %llu, malformed %llu, error frames %llu, bus-off %llu\n",
               seen, drivers::can::to_string(bus->state()), static_cast<unsigned long long>(c.rx_kernel_drops),
               static_cast<unsigned long long>(c.rx_malformed), static_cast<unsigned long long>(c.error_frames),
               static_cast<unsigned long long>(c.bus_off));
  return kExitOk;  // Ctrl-C is how an open-ended dump ends
}

}  // namespace platehand::tools
