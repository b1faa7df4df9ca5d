#include "drivers/robotous_rft/rft_driver.hpp"

#include <chrono>
#include <ctime>

namespace platehand::drivers::robotous_rft {

RftDriver::RftDriver(const RftParams& params, const rt::Clock& clock)
    : params_(params), clock_(clock), assembler_(params.ids) {}

RftDriver::~RftDriver() {
  if (bus_ && is_active()) (void)send_command(Command::kStopStreaming);
}

bool RftDriver::send_command(Command command, std::uint8_t arg1, std::uint8_t arg2) noexcept {
  if (!bus_ || bus_->send(encode_command(params_.ids, command, arg1, arg2)) != can::SendStatus::kOk) {
    ++counters_.send_failures;
    return false;
  }
  return true;
}

bool RftDriver::await_reply(Command command, std::array<std::uint8_t, kReplyBytes>& reply) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::microseconds(static_cast<long>(params_.reply_timeout_ms * 1000.0));
  can::CanFrame frames[16];
  while (std::chrono::steady_clock::now() < deadline) {
    if (pump_) pump_();
    const std::size_t n = bus_->receive(frames);
    for (std::size_t i = 0; i < n; ++i) {
      if (assembler_.feed(frames[i]) != AssembleResult::kComplete) continue;
      if (assembler_.reply()[0] == static_cast<std::uint8_t>(command)) {
        reply = assembler_.reply();
        return true;
      }
    }
    if (n == 0) bus_->wait_readable(1'000'000);
  }
  char text[160];
  std::snprintf(text, sizeof(text),
                ": no reply to RFT command 0x%02X within %d ms (is the sensor powered, on this bus, with command id 0x%02X "
                "and response ids 0x%02X, 0x%02X?)",
                static_cast<unsigned>(command), static_cast<int>(params_.reply_timeout_ms), params_.ids.command,
                params_.ids.response1, params_.ids.response2);
  last_error_ = bus_->spec() + text + can::udp_peer_hint(params_.bus);
  return false;
}

bool RftDriver::query_text(Command command, std::string& out) {
  std::array<std::uint8_t, kReplyBytes> reply{};
  if (!send_command(command) || !await_reply(command, reply)) return false;
  out.clear();
  for (std::size_t i = 1; i < kReplyBytes && reply[i] != 0; ++i)
    out.push_back(reply[i] >= 0x20 && reply[i] < 0x7F ? static_cast<char>(reply[i]) : '?');
  return true;
}

bool RftDriver::set_and_check(Command command, std::uint8_t arg1, std::uint8_t arg2, const char* what) {
  std::array<std::uint8_t, kReplyBytes> reply{};
  if (!send_command(command, arg1, arg2) || !await_reply(command, reply)) return false;
  if (reply[1] != 1) {
    last_error_ = bus_->spec() + ": the RFT refused " + what + " (error code " + std::to_string(reply[2]) + ")";
    return false;
  }
  return true;
}

hal::CallbackReturn RftDriver::on_configure() {
  try {
    bus_ = can::open_can_bus(can::BusOptions{params_.bus, params_.record, 1 << 20});
  } catch (const can::BusError& e) {
    last_error_ = e.what();
    return hal::CallbackReturn::kError;
  }
  const std::uint32_t ids[] = {params_.ids.response1, params_.ids.response2};
  bus_->set_receive_filter(ids);
  assembler_.reset();
  if (!query_text(Command::kProductName, product_name_) || !query_text(Command::kSerialNumber, serial_number_) ||
      !query_text(Command::kFirmwareVersion, firmware_version_))
    return hal::CallbackReturn::kFailure;
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn RftDriver::on_activate() {
  const std::uint8_t rate = *output_rate_code(params_.output_rate_hz);
  const std::uint8_t cutoff = *filter_cutoff_code(params_.filter_cutoff_hz);
  const auto type = static_cast<std::uint8_t>(cutoff == 0 ? FilterType::kNone : FilterType::kFirstOrderLowPass);
  if (!set_and_check(Command::kSetOutputRate, rate, 0, "the output rate") ||
      !set_and_check(Command::kSetFilter, type, cutoff, "the filter setting"))
    return hal::CallbackReturn::kFailure;
  if (params_.bias_on_activate && !send_command(Command::kSetBias, 1)) {
    last_error_ = bus_->spec() + ": could not send the bias command";
    return hal::CallbackReturn::kFailure;
  }
  latest_ = hal::ForceTorqueState{};
  assembler_.reset();
  if (!send_command(Command::kStartStreaming)) {
    last_error_ = bus_->spec() + ": could not send start-streaming";
    return hal::CallbackReturn::kFailure;
  }
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn RftDriver::on_deactivate() {
  (void)send_command(Command::kStopStreaming);
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn RftDriver::on_cleanup() {
  bus_.reset();
  return hal::CallbackReturn::kSuccess;
}

hal::ReturnType RftDriver::request_bias() noexcept {
  if (!is_active() || !bus_) return hal::ReturnType::kError;
  return send_command(Command::kSetBias, 1) ? hal::ReturnType::kOk : hal::ReturnType::kError;
}

hal::ReturnType RftDriver::read(const hal::CycleInfo&, hal::ForceTorqueState& state) noexcept {
  if (!is_active() || !bus_) return hal::ReturnType::kError;
  can::CanFrame frames[32];
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  const std::int64_t now_realtime_ns = static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
  // Drain: a late cycle may find several samples waiting; the newest whole one wins. At
  // most kMaxFramesPerRead a cycle: a longer burst is carried over to the next cycle.
  for (std::size_t taken = 0;;) {
    if (taken >= kMaxFramesPerRead) {
      ++counters_.drains_cut_short;
      break;
    }
    const std::size_t n = bus_->receive(frames);
    taken += n;
    for (std::size_t i = 0; i < n; ++i) {
      switch (assembler_.feed(frames[i])) {
        case AssembleResult::kComplete: {
          const auto& reply = assembler_.reply();
          const auto echo = static_cast<Command>(reply[0]);
          if (echo != Command::kStartStreaming && echo != Command::kOneSample) {
            ++counters_.unexpected_replies;
            break;
          }
          const Wrench w = decode_wrench(reply, params_.scale);
          latest_.wrench_sensor = w.wrench;
          latest_.status.overload_axes = w.overload_bits;
          if (w.overload_bits != 0) ++counters_.overload_samples;
          latest_.header.stamp_ns = clock_.now_ns();
          ++latest_.header.sequence;
          ++counters_.samples;
          if (frames[i].source_stamp_ns > 0) latency_.record(now_realtime_ns - frames[i].source_stamp_ns);
          break;
        }
        case AssembleResult::kBadDlc:
        case AssembleResult::kMissingSecond: ++counters_.dropped_incomplete; break;
        case AssembleResult::kOrphanSecond: ++counters_.orphan_frames; break;
        case AssembleResult::kPending:
        case AssembleResult::kNotMine: break;
      }
    }
    if (n < std::size(frames)) break;
  }
  latest_.status.bus_fault = bus_->state() == can::BusState::kBusOff;
  state = latest_;
  return latest_.status.bus_fault ? hal::ReturnType::kError : hal::ReturnType::kOk;
}

}  // namespace platehand::drivers::robotous_rft
