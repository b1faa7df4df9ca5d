#include "drivers/sim/device_ends/rft_device.hpp"

#include <cmath>

namespace platehand::drivers::sim {

using robotous_rft::Command;
using robotous_rft::kReplyBytes;

SimRftDevice::SimRftDevice(SimCell& cell, ArmId arm, std::unique_ptr<can::CanBus> bus, const SimRftDeviceParams& params)
    : cell_(cell), arm_(arm), bus_(std::move(bus)), params_(params) {
  const std::uint32_t ids[] = {params_.ids.command};
  bus_->set_receive_filter(ids);
}

int SimRftDevice::output_rate_hz() const noexcept { return robotous_rft::kOutputRateHz[rate_code_]; }

void SimRftDevice::send_reply(const std::array<std::uint8_t, kReplyBytes>& bytes) noexcept {
  const auto frames = robotous_rft::encode_reply(params_.ids, bytes);
  if (bus_->send(frames[0]) != can::SendStatus::kOk) ++counters_.send_failures;
  if (drop_second_) return;
  if (bus_->send(frames[1]) != can::SendStatus::kOk) ++counters_.send_failures;
}

void SimRftDevice::send_text(Command echo, const std::string& text) noexcept {
  std::array<std::uint8_t, kReplyBytes> b{};
  b[0] = static_cast<std::uint8_t>(echo);
  for (std::size_t i = 0; i < text.size() && i + 1 < kReplyBytes; ++i) b[i + 1] = static_cast<std::uint8_t>(text[i]);
  send_reply(b);
}

hal::Vector6d SimRftDevice::reading(std::int64_t now_ns) noexcept {
  hal::ForceTorqueState s;
  cell_.sample_force_torque(arm_, s);
  const double t = start_ns_ < 0 ? 0.0 : static_cast<double>(now_ns - start_ns_) * 1e-9;
  hal::Vector6d w = s.wrench_sensor;
  w.head<3>() += params_.preload_n + Eigen::Vector3d::Constant(params_.drift_n_per_s * t);
  return w;
}

void SimRftDevice::send_sample(Command echo, std::int64_t now_ns) noexcept {
  hal::Vector6d w = reading(now_ns) - bias_;
  if (filter_code_ != 0) {
    // First-order low-pass at the set cutoff, sampled at the output rate.
    const double fc = robotous_rft::kFilterCutoffHz[filter_code_];
    const double dt = 1.0 / output_rate_hz();
    const double alpha = dt / (dt + 1.0 / (2.0 * 3.14159265358979323846 * fc));
    filtered_ = have_filtered_ ? hal::Vector6d(filtered_ + alpha * (w - filtered_)) : w;
    have_filtered_ = true;
    w = filtered_;
  }
  std::uint8_t overload = 0;
  for (int axis = 0; axis < 6; ++axis)
    if (std::abs(w(axis)) > params_.range[static_cast<std::size_t>(axis)]) {
      overload = static_cast<std::uint8_t>(overload | (1u << axis));
      if (overload_counts_[static_cast<std::size_t>(axis)] < 255) ++overload_counts_[static_cast<std::size_t>(axis)];
    }
  send_reply(robotous_rft::encode_wrench_reply(echo, w, params_.scale, overload));
  ++counters_.samples_sent;
}

void SimRftDevice::handle_command(const can::CanFrame& f, std::int64_t now_ns) noexcept {
  if (f.dlc != 8 || f.remote || f.extended || !robotous_rft::is_known_command(f.data[0])) {
    ++counters_.bad_commands;  // the sensor ignores what it does not understand
    return;
  }
  ++counters_.commands;
  std::array<std::uint8_t, kReplyBytes> b{};
  b[0] = f.data[0];
  switch (static_cast<Command>(f.data[0])) {
    case Command::kProductName: send_text(Command::kProductName, params_.product_name); break;
    case Command::kSerialNumber: send_text(Command::kSerialNumber, params_.serial_number); break;
    case Command::kFirmwareVersion: send_text(Command::kFirmwareVersion, params_.firmware_version); break;
    case Command::kSetFilter:
      if (f.data[1] > 1 || f.data[2] >= robotous_rft::kFilterCutoffHz.size() || (f.data[1] == 1 && f.data[2] == 0)) {
        b[1] = 0;
        b[2] = 1;  // invalid argument
      } else {
        filter_code_ = f.data[1] == 0 ? 0 : f.data[2];
        have_filtered_ = false;
        b[1] = 1;
      }
      send_reply(b);
      break;
    case Command::kSetOutputRate:
      if (f.data[1] >= robotous_rft::kOutputRateHz.size()) {
        b[1] = 0;
        b[2] = 1;
      } else {
        rate_code_ = f.data[1];
        b[1] = 1;
      }
      send_reply(b);
      break;
    case Command::kSetBias:
      bias_ = f.data[1] == 1 ? reading(now_ns) : hal::Vector6d::Zero();
      break;
    case Command::kOneSample: send_sample(Command::kOneSample, now_ns); break;
    case Command::kStartStreaming:
      streaming_ = true;
      next_sample_ns_ = now_ns;
      break;
    case Command::kStopStreaming: streaming_ = false; break;
    case Command::kOverloadCount:
      for (std::size_t i = 0; i < 6; ++i) b[i + 1] = overload_counts_[i];
      send_reply(b);
      break;
  }
}

void SimRftDevice::poll(std::int64_t now_ns) noexcept {
  if (start_ns_ < 0) start_ns_ = now_ns;
  can::CanFrame frames[16];
  for (;;) {
    const std::size_t n = bus_->receive(frames);
    if (!silent_)
      for (std::size_t i = 0; i < n; ++i)
        if (!frames[i].error) handle_command(frames[i], now_ns);
    if (n < std::size(frames)) break;
  }
  if (!streaming_ || silent_) return;
  const std::int64_t period = 1'000'000'000 / output_rate_hz();
  if (now_ns < next_sample_ns_) return;
  send_sample(Command::kStartStreaming, now_ns);
  next_sample_ns_ += period;
  if (next_sample_ns_ <= now_ns) next_sample_ns_ = now_ns + period;  // fell behind: never burst
}

}  // namespace platehand::drivers::sim
