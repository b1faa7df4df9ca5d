#pragma once
// hal::ForceTorqueInterface over a Robotous RFT on a CAN bus.
//   configure (non-RT): open the bus, read product name, serial and firmware.
//   activate  (non-RT): set the output rate and filter, bias when asked, start streaming.
//   read      (RT):     drain the bus, assemble replies, publish the newest whole sample.
//   deactivate(non-RT): stop streaming.
#include <functional>
#include <memory>
#include <string>

#include "drivers/can/can_bus.hpp"
#include "drivers/robotous_rft/rft_codec.hpp"
#include "drivers/robotous_rft/rft_params.hpp"
#include "hal/force_torque.hpp"
#include "rt/clock.hpp"
#include "rt/cycle_stats.hpp"

namespace platehand::drivers::robotous_rft {

struct RftCounters {
  std::uint64_t samples = 0;           // complete data replies
  std::uint64_t dropped_incomplete = 0;  // a first half without its second (or a bad DLC)
  std::uint64_t orphan_frames = 0;     // a second half with no first half
  std::uint64_t unexpected_replies = 0;  // a complete reply that is not data while streaming
  std::uint64_t overload_samples = 0;
  std::uint64_t send_failures = 0;
  // Cycles whose drain stopped at kMaxFramesPerRead with frames still queued: those wait
  // for the next cycle (a burst after a stall), so one cycle's work stays bounded.
  std::uint64_t drains_cut_short = 0;
};

// The most frames one RT read() takes from the bus (a 1 kHz stream brings 2 per cycle).
inline constexpr std::size_t kMaxFramesPerRead = 128;

class RftDriver final : public hal::ForceTorqueInterface {
 public:
  RftDriver(const RftParams& params, const rt::Clock& clock);
  ~RftDriver() override;

  [[nodiscard]] hal::ReturnType read(const hal::CycleInfo& cycle, hal::ForceTorqueState& state) noexcept override;  // RT
  // RT: sends set-bias (0x11, on); the sensor zeroes its current load.
  [[nodiscard]] hal::ReturnType request_bias() noexcept override;

  // Non-RT: called while bring-up waits for a reply, so an in-process device side can answer.
  void set_bring_up_pump(std::function<void()> pump) { pump_ = std::move(pump); }

  const std::string& product_name() const noexcept { return product_name_; }
  const std::string& serial_number() const noexcept { return serial_number_; }
  const std::string& firmware_version() const noexcept { return firmware_version_; }
  const RftCounters& counters() const noexcept { return counters_; }
  // Send-to-read latency of each sample whose transport carries the sender's stamp
  // (udp:): CLOCK_REALTIME at the read() that delivered it minus the second frame's stamp.
  const rt::LatencyHistogram& sample_latency() const noexcept { return latency_; }
  const can::CanBus* bus() const noexcept { return bus_.get(); }
  std::string last_error() const override { return last_error_; }  // why a transition failed
  const RftParams& params() const noexcept { return params_; }

 private:
  hal::CallbackReturn on_configure() override;
  hal::CallbackReturn on_activate() override;
  hal::CallbackReturn on_deactivate() override;
  hal::CallbackReturn on_cleanup() override;
  bool send_command(Command command, std::uint8_t arg1 = 0, std::uint8_t arg2 = 0) noexcept;
  // Non-RT: waits for a complete reply echoing `command`; false (and last_error_) on timeout.
  bool await_reply(Command command, std::array<std::uint8_t, kReplyBytes>& reply);
  bool query_text(Command command, std::string& out);
  bool set_and_check(Command command, std::uint8_t arg1, std::uint8_t arg2, const char* what);

  RftParams params_;
  const rt::Clock& clock_;
  std::unique_ptr<can::CanBus> bus_;
  ReplyAssembler assembler_;
  hal::ForceTorqueState latest_;
  RftCounters counters_;
  rt::LatencyHistogram latency_;
  std::function<void()> pump_;
  std::string product_name_, serial_number_, firmware_version_, last_error_;
};

}  // namespace platehand::drivers::robotous_rft
