// platehand eval can-stream: a Robotous RFT stream from a separate process (the simulated
// sensor, `platehand sim can-device`) over a CAN transport into the RFT driver read at
// 1 kHz on the real clock. Reports frames lost and the send-to-loop latency.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drivers/robotous_rft/rft_driver.hpp"
#include "rt/clock.hpp"
#include "rt/rt_setup.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

extern char** environ;

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand eval can-stream [--seconds S] [--bus SPEC] [--rate HZ] [--json]\n"
    "  Starts `platehand sim can-device --device rft` as a separate process on SPEC (default\n"
    "  udp:239.74.163.9:43119, which stays on lo), brings the RFT driver up against it, reads it\n"
    "  at 1 kHz on the real clock for --seconds (default 60) at --rate (default 1000 Hz), and\n"
    "  reports samples sent and received, frames lost, and the latency from the device's send to\n"
    "  the loop's read (p50/p99/max; needs a transport that carries send stamps: udp:).\n";

// Reads what the child wrote to stderr so far (non-blocking).
void drain(int fd, std::string& into) {
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n <= 0) return;
    into.append(buf, static_cast<std::size_t>(n));
  }
}
}  // namespace

int cmd_eval_can_stream(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--seconds", "--bus", "--rate"});
  const double seconds = args.number("--seconds", 60.0, 1.0, 3600.0);
  const std::string bus = args.text("--bus", "udp:239.74.163.9:43119");
  const int rate = static_cast<int>(args.integer("--rate", 1000, 10, 1000));
  if (!drivers::robotous_rft::output_rate_code(rate)) throw UsageError("--rate must be one of 10 20 50 100 200 333 500 1000");
  const bool json = args.flag("--json");

  int err_pipe[2];
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], STDERR_FILENO);
  const std::string device_seconds = std::to_string(seconds + 30.0);
  std::vector<std::string> child_args = {"platehand", "sim", "can-device", "--bus", bus, "--device", "rft",
                                         "--seconds", device_seconds};
  std::vector<char*> child_argv;
  for (auto& a : child_args) child_argv.push_back(a.data());
  child_argv.push_back(nullptr);
  pid_t child = 0;
  const int spawned = posix_spawn(&child, "/proc/self/exe", &actions, nullptr, child_argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(err_pipe[1]);
  if (spawned != 0) throw std::runtime_error("could not start the simulated sensor process");
  ::fcntl(err_pipe[0], F_SETFL, O_NONBLOCK);
  std::string child_err;
  for (int i = 0; i < 300 && child_err.find("serving") == std::string::npos; ++i) {
    pollfd p{err_pipe[0], POLLIN, 0};
    (void)::poll(&p, 1, 100);
    drain(err_pipe[0], child_err);
  }
  auto stop_child = [&] {
    ::kill(child, SIGTERM);
    int status = 0;
    ::waitpid(child, &status, 0);
    drain(err_pipe[0], child_err);
    ::close(err_pipe[0]);
  };
  if (child_err.find("serving") == std::string::npos) {
    stop_child();
    throw drivers::can::BusError("the simulated sensor did not start on " + bus + ": " + child_err);
  }

  drivers::robotous_rft::RftParams p;
  p.bus = bus;
  p.output_rate_hz = rate;
  p.bias_on_activate = false;
  rt::MonotonicClock clock;
  drivers::robotous_rft::RftDriver driver(p, clock);
  if (driver.configure() != hal::CallbackReturn::kSuccess || driver.activate() != hal::CallbackReturn::kSuccess) {
    stop_child();
    std::fprintf(stderr, "platehand eval can-stream: %s\n", driver.last_error().c_str());
    return kExitFailure;
  }
  rt::RtSetupOptions rt_options;
  rt_options.policy = rt::RtPolicy::kBestEffort;
  const rt::RtSetupReport report = rt::configure_realtime_thread(rt_options);
  hal::ForceTorqueState s;
  rt::LatencyHistogram wakeup;
  const std::int64_t start = clock.now_ns();
  for (std::int64_t deadline = start + 1'000'000; deadline - start < static_cast<std::int64_t>(seconds * 1e9);
       deadline += 1'000'000) {
    clock.sleep_until(deadline);
    wakeup.record(clock.now_ns() - deadline);
    (void)driver.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s);
  }
  // Stop the stream from a second handle on the bus while the driver keeps reading, so
  // the samples still in flight are counted too.
  {
    auto control = drivers::can::open_can_bus(bus);
    (void)control->send(drivers::robotous_rft::encode_command(p.ids, drivers::robotous_rft::Command::kStopStreaming));
    for (std::int64_t deadline = clock.now_ns(), end = deadline + 200'000'000; deadline < end; deadline += 1'000'000) {
      clock.sleep_until(deadline);
      (void)driver.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s);
    }
  }
  (void)driver.deactivate();
  stop_child();
  std::uint64_t sent = 0;
  if (const auto at = child_err.find("sent "); at != std::string::npos) sent = std::stoull(child_err.substr(at + 5));
  const std::uint64_t received = driver.counters().samples;
  const std::int64_t lost = static_cast<std::int64_t>(sent) - static_cast<std::int64_t>(received);
  const auto& lat = driver.sample_latency();
  nlohmann::json j = {{"bus", bus},
                      {"seconds", seconds},
                      {"rate_hz", rate},
                      {"samples_sent", sent},
                      {"samples_received", received},
                      {"frames_lost", lost * 2},
                      {"sched_fifo", report.fifo_set},
                      {"latency_us", lat.count() ? nlohmann::json{{"p50", lat.quantile_ns(0.5) * 1e-3},
                                                                  {"p99", lat.quantile_ns(0.99) * 1e-3},
                                                                  {"max", lat.max_ns() * 1e-3},
                                                                  {"samples", lat.count()}}
                                                 : nlohmann::json(nullptr)},
                      {"loop_wakeup_us", {{"p50", wakeup.quantile_ns(0.5) * 1e-3}, {"p99", wakeup.quantile_ns(0.99) * 1e-3},
                                          {"max", wakeup.max_ns() * 1e-3}}}};
  if (json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("eval can-stream: %.0f s at %d Hz on %s: %llu samples sent, %llu received, %lld frames lost\n", seconds,
                rate, bus.c_str(), static_cast<unsigned long long>(sent), static_cast<unsigned long long>(received),
                static_cast<long long>(lost * 2));
    if (lat.count())
      std::printf("  send -> wrench in the loop: p50 %.0f us, p99 %.0f us, max %.0f us (loop wake-up p99 %.0f us)\n",
                  lat.quantile_ns(0.5) * 1e-3, lat.quantile_ns(0.99) * 1e-3, lat.max_ns() * 1e-3,
                  wakeup.quantile_ns(0.99) * 1e-3);
    else
      std::printf("  no send stamps on this transport: latency not measured\n");
  }
  return kExitOk;
}

}  // namespace platehand::tools
