// platehand ft: bring up a Robotous RFT on a bus and show its live wrench.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <thread>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "drivers/robotous_rft/rft_driver.hpp"
#include "rt/clock.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/can_common.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {
constexpr const char* kHelp =
    "usage: platehand ft --bus SPEC [--ids CMD,RESP1,RESP2] [--rate HZ] [--filter HZ] [--bias] [--seconds S]\n"
    "                    [--force-divisor D] [--torque-divisor D] [--record FILE] [--json]\n"
    "  Reads the sensor's name, serial and firmware, sets its output rate (default 1000 Hz; 10 20 50 100\n"
    "  200 333 500 1000) and low-pass filter (default 0 = off), biases it with --bias, streams for\n"
    "  --seconds (default 2) and shows the live wrench with the measured rate, dropped samples and\n"
    "  overloads. --json prints one object at the end: the mean wrench (N, N m), the measured rate,\n"
    "  the counts. Ids default to 0x64,0x01,0x02; scale to raw/50 N and raw/2000 N m.\n"
    "  Exit: 0 samples arrived; 1 the sensor did not answer or sent nothing; 2 bad arguments;\n"
    "  3 the bus cannot be opened.\n";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int cmd_ft(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json", "--bias"},
                  {"--bus", "--ids", "--rate", "--filter", "--seconds", "--force-divisor", "--torque-divisor", "--record"});
  drivers::robotous_rft::RftParams p;
  p.bus = args.required_text("--bus");
  p.record = args.text("--record", "");
  p.ids = parse_rft_ids(args.text("--ids", "0x64,0x01,0x02"), "--ids");
  p.output_rate_hz = static_cast<int>(args.integer("--rate", 1000, 1, 1000));
  if (!drivers::robotous_rft::output_rate_code(p.output_rate_hz))
    throw UsageError("--rate must be one of 10 20 50 100 200 333 500 1000, got " + std::to_string(p.output_rate_hz));
  p.filter_cutoff_hz = static_cast<int>(args.integer("--filter", 0, 0, 500));
  if (!drivers::robotous_rft::filter_cutoff_code(p.filter_cutoff_hz))
    throw UsageError("--filter must be 0 (off) or one of 500 300 200 150 100 50 40 30 20 10 5 3 2 1");
  p.bias_on_activate = args.flag("--bias");
  p.scale.force_divisor = args.number("--force-divisor", p.scale.force_divisor, 1e-3, 1e6);
  p.scale.torque_divisor = args.number("--torque-divisor", p.scale.torque_divisor, 1e-3, 1e7);
  const double seconds = args.number("--seconds", 2.0, 0.01, 1e6);
  const bool json = args.flag("--json");

  rt::MonotonicClock clock;
  drivers::robotous_rft::RftDriver driver(p, clock);
  const hal::CallbackReturn configured = driver.configure();
  if (configured == hal::CallbackReturn::kError) throw drivers::can::BusError(driver.last_error());
  if (configured != hal::CallbackReturn::kSuccess || driver.activate() != hal::CallbackReturn::kSuccess) {
    std::fprintf(stderr, "platehand ft: %s\n", driver.last_error().c_str());
    return kExitFailure;
  }
  if (!json)
    std::printf("%s  serial %s  firmware %s  on %s\n", driver.product_name().c_str(), driver.serial_number().c_str(),
                driver.firmware_version().c_str(), p.bus.c_str());
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const bool live = !json && isatty(STDOUT_FILENO);
  hal::Vector6d sum = hal::Vector6d::Zero();
  // The driver's sequence steps once per sample it decoded: that is the count. A poll that
  // finds it stepped by more than one saw the newest only; the ones between were superseded
  // (they arrived, the RT loop reads the newest), which is not a drop.
  std::uint64_t first_sequence = 0, last_sequence = 0, samples = 0, polls_with_a_sample = 0, superseded = 0;
  hal::ForceTorqueState s;
  const std::int64_t start = clock.now_ns();
  std::int64_t first_sample_ns = -1, last_sample_ns = -1, next_print = start;
  for (std::int64_t deadline = start; !g_stop && clock.now_ns() - start < static_cast<std::int64_t>(seconds * 1e9);) {
    deadline += 1'000'000;  // 1 kHz, as the RT loop reads it
    clock.sleep_until(deadline);
    (void)driver.read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s);
    if (s.header.sequence != last_sequence) {
      if (first_sample_ns < 0) first_sequence = s.header.sequence;
      else superseded += s.header.sequence - last_sequence - 1;
      last_sequence = s.header.sequence;
      samples = last_sequence - first_sequence + 1;
      sum += s.wrench_sensor;
      ++polls_with_a_sample;
      last_sample_ns = s.header.stamp_ns;
      if (first_sample_ns < 0) first_sample_ns = last_sample_ns;
    }
    if (live && clock.now_ns() >= next_print) {
      next_print += 100'000'000;
      const double t = static_cast<double>(clock.now_ns() - start) * 1e-9;
      std::printf("\r%6.1f s  F [%8.3f %8.3f %8.3f] N  T [%7.4f %7.4f %7.4f] N m  %5.0f Hz  drops %llu  overload %02X ", t,
                  s.wrench_sensor(0), s.wrench_sensor(1), s.wrench_sensor(2), s.wrench_sensor(3), s.wrench_sensor(4),
                  s.wrench_sensor(5), t > 0 ? static_cast<double>(samples) / t : 0.0,
                  static_cast<unsigned long long>(driver.counters().dropped_incomplete), s.status.overload_axes);
      std::fflush(stdout);
    }
  }
  (void)driver.deactivate();
  const double span_s = samples > 1 ? static_cast<double>(last_sample_ns - first_sample_ns) * 1e-9 : 0.0;
  const double rate_hz = span_s > 0 ? static_cast<double>(samples - 1) / span_s : 0.0;
  // The mean of the samples read (a superseded one was never seen).
  const hal::Vector6d mean =
      polls_with_a_sample > 0 ? hal::Vector6d(sum / static_cast<double>(polls_with_a_sample)) : hal::Vector6d::Zero();
  const auto& c = driver.counters();
  const auto& b = driver.bus()->counters();
  if (json) {
    nlohmann::json j;
    j["bus"] = p.bus;
    j["product"] = driver.product_name();
    j["serial"] = driver.serial_number();
    j["firmware"] = driver.firmware_version();
    j["samples"] = samples;
    j["samples_read"] = polls_with_a_sample;  // by the 1 kHz polls
    j["superseded"] = superseded;             // arrived, replaced by a newer one before a poll: not dropped
    j["rate_hz"] = rate_hz;
    if (samples > 0) {
      j["mean_wrench"] = {{"fx_n", mean(0)}, {"fy_n", mean(1)}, {"fz_n", mean(2)},
                          {"tx_nm", mean(3)}, {"ty_nm", mean(4)}, {"tz_nm", mean(5)}};
    } else {
      j["mean_wrench"] = nullptr;  // no data, not zero
    }
    j["dropped_incomplete"] = c.dropped_incomplete;
    j["orphan_frames"] = c.orphan_frames;
    j["drains_cut_short"] = c.drains_cut_short;
    j["overload_samples"] = c.overload_samples;
    j["bus_counters"] = {{"rx_frames", b.rx_frames}, {"tx_frames", b.tx_frames}, {"rx_kernel_drops", b.rx_kernel_drops},
                         {"rx_malformed", b.rx_malformed}, {"tx_queue_full", b.tx_queue_full}, {"bus_off", b.bus_off}};
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("%s%llu samples at %.1f Hz (%llu read by the 1 kHz polls, %llu superseded before a poll: not lost); "
                "mean F [%.3f %.3f %.3f] N, T [%.4f %.4f %.4f] N m; dropped %llu, orphan %llu, overloaded %llu\n",
                live ? "\n" : "", static_cast<unsigned long long>(samples), rate_hz,
                static_cast<unsigned long long>(polls_with_a_sample), static_cast<unsigned long long>(superseded), mean(0),
                mean(1), mean(2), mean(3), mean(4), mean(5), static_cast<unsigned long long>(c.dropped_incomplete),
                static_cast<unsigned long long>(c.orphan_frames), static_cast<unsigned long long>(c.overload_samples));
  }
  if (samples == 0) {
    std::fprintf(stderr, "platehand ft: the sensor answered but streamed no sample\n");
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace platehand::tools
