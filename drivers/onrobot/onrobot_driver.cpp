#include "drivers/onrobot/onrobot_driver.hpp"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include <modbus/modbus.h>

namespace platehand::drivers::onrobot {

namespace {
void set_timeout(modbus_t* ctx, double ms) {
  const auto us = static_cast<std::uint32_t>(ms * 1e3);
  modbus_set_response_timeout(ctx, us / 1'000'000, us % 1'000'000);
}
}  // namespace

OnRobotGripperDriver::OnRobotGripperDriver(const OnRobotParams& params, const rt::Clock& clock)
    : params_(params), clock_(clock) {}

OnRobotGripperDriver::~OnRobotGripperDriver() {
  stop_io();
  disconnect();
  if (ctx_ != nullptr) modbus_free(ctx_);
}

bool OnRobotGripperDriver::connect(std::string& why) {
  if (ctx_ == nullptr) {
    ctx_ = modbus_new_tcp_pi(params_.host.c_str(), std::to_string(params_.port).c_str());
    if (ctx_ == nullptr) {
      why = "cannot create a Modbus TCP context for " + params_.host + ":" + std::to_string(params_.port) + ": " +
            modbus_strerror(errno);
      return false;
    }
    modbus_set_slave(ctx_, params_.unit_id);
    set_timeout(ctx_, params_.response_timeout_ms);
  }
  if (modbus_connect(ctx_) != 0) {
    why = "cannot connect to the Compute Box at " + params_.host + ":" + std::to_string(params_.port) + ": " +
          modbus_strerror(errno);
    return false;
  }
  connected_ = true;
  return true;
}

void OnRobotGripperDriver::disconnect() noexcept {
  if (ctx_ != nullptr && connected_) modbus_close(ctx_);
  connected_ = false;
}

hal::GripperFault OnRobotGripperDriver::classify(int error, std::uint16_t& code) noexcept {
  // Codes 1..11 are the device's exception replies; libmodbus's own (bad TID, bad data)
  // mean the stream is out of step, which only a new connection cures.
  if (error >= MODBUS_ENOBASE + MODBUS_EXCEPTION_ILLEGAL_FUNCTION && error <= MODBUS_ENOBASE + MODBUS_EXCEPTION_GATEWAY_TARGET) {
    code = static_cast<std::uint16_t>(error - MODBUS_ENOBASE);
    counters_.exceptions.fetch_add(1, std::memory_order_relaxed);
    return hal::GripperFault::kDeviceException;
  }
  code = 0;
  if (error == ETIMEDOUT) {
    // A late answer must not be taken for the next request's.
    modbus_flush(ctx_);
    counters_.timeouts.fetch_add(1, std::memory_order_relaxed);
    return hal::GripperFault::kTimeout;
  }
  // Anything else (reset, refused, a reply that is not Modbus) leaves the link unusable.
  counters_.disconnects.fetch_add(1, std::memory_order_relaxed);
  disconnect();
  return hal::GripperFault::kConnectionLost;
}

bool OnRobotGripperDriver::read_status(DeviceStatus& out, hal::GripperFault& fault, std::uint16_t& code) {
  RegisterBlock block{};
  const int n = status_block_count(params_.model);
  if (modbus_read_registers(ctx_, status_block_start(params_.model), n, block.data()) != n) {
    fault = classify(errno, code);
    return false;
  }
  if (decode_status(params_.model, block, out) != StatusError::kOk) {
    counters_.bad_status.fetch_add(1, std::memory_order_relaxed);
    fault = hal::GripperFault::kDeviceFault;
    code = 0;
    return false;
  }
  counters_.status_reads.fetch_add(1, std::memory_order_relaxed);
  fault = hal::GripperFault::kNone;
  return true;
}

hal::CallbackReturn OnRobotGripperDriver::on_configure() {
  if (!connect(last_error_)) return hal::CallbackReturn::kError;
  DeviceStatus s;
  hal::GripperFault fault;
  std::uint16_t code = 0;
  if (!read_status(s, fault, code)) {
    last_error_ = std::string("the ") + to_string(params_.model) + " at unit " + std::to_string(params_.unit_id) +
                  " did not answer its status read (" + hal::to_string(fault) +
                  (code != 0 ? ", Modbus exception " + std::to_string(code) : std::string()) + ")";
    disconnect();
    return hal::CallbackReturn::kError;
  }
  max_width_m_ = params_.model == Model::kRg2 ? rg2::kMaxWidthM : s.max_width_m;
  latest_ = Sample{1, clock_.now_ns(), s, hal::GripperFault::kNone, 0};
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn OnRobotGripperDriver::on_activate() {
  if (!connected_ && !connect(last_error_)) return hal::CallbackReturn::kError;
  pending_ = Command{};
  io_stop_ = false;
  io_ = std::thread([this] { io_main(); });
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn OnRobotGripperDriver::on_deactivate() {
  stop_io();
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn OnRobotGripperDriver::on_cleanup() {
  stop_io();
  disconnect();
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn OnRobotGripperDriver::on_error() {
  stop_io();
  disconnect();
  return hal::CallbackReturn::kSuccess;
}

void OnRobotGripperDriver::stop_io() {
  io_stop_ = true;
  if (io_.joinable()) io_.join();
}

void OnRobotGripperDriver::io_main() {
  using std::chrono::steady_clock;
  const auto period = std::chrono::microseconds(static_cast<std::int64_t>(params_.poll_period_ms * 1e3));
  const auto reconnect = std::chrono::microseconds(static_cast<std::int64_t>(params_.reconnect_period_ms * 1e3));
  Sample s = latest_;
  Command sent;           // the last command the device accepted
  bool resend = false;    // after a reconnect the device may have lost it
  auto next = steady_clock::now();
  auto next_connect = next;
  while (!io_stop_.load(std::memory_order_relaxed)) {
    next += period;
    std::this_thread::sleep_until(next);
    if (!connected_) {
      s.fault = hal::GripperFault::kConnectionLost;
      if (steady_clock::now() >= next_connect) {
        std::string why;
        if (connect(why)) resend = sent.sequence != 0;
        next_connect = steady_clock::now() + reconnect;
      }
      if (!connected_) {
        samples_.write_from_non_rt(s);
        continue;
      }
    }
    Command c;
    const bool fresh = commands_.read_from_non_rt(c) && c.sequence != sent.sequence;
    if (fresh || resend) {
      const Command& to_send = fresh ? c : sent;
      const CommandRegisters r = encode_command(params_.model, to_send.command, max_width_m_);
      if (modbus_write_registers(ctx_, 0, r.count, r.values.data()) == r.count) {
        sent = to_send;
        resend = false;
        counters_.commands_written.fetch_add(1, std::memory_order_relaxed);
      } else {
        s.fault = classify(errno, s.code);
        if (fresh) {
          sent.command = c.command;  // keep trying the newest one
          resend = true;
        }
        samples_.write_from_non_rt(s);
        continue;
      }
    }
    DeviceStatus status;
    hal::GripperFault fault = hal::GripperFault::kNone;
    std::uint16_t code = 0;
    if (read_status(status, fault, code)) {
      s.status = status;
      s.stamp_ns = clock_.now_ns();
      ++s.sequence;
      s.fault = status.safety_bits != 0 ? hal::GripperFault::kSafety : hal::GripperFault::kNone;
      s.code = status.safety_bits;
    } else {
      s.fault = fault;
      s.code = code;
    }
    samples_.write_from_non_rt(s);
  }
}

hal::ReturnType OnRobotGripperDriver::read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  Sample s;
  if (samples_.read_from_rt(s)) latest_ = s;
  state.header.sequence = latest_.sequence;
  state.header.stamp_ns = latest_.stamp_ns;
  state.width_m = latest_.status.width_m;
  state.force_n = latest_.status.force_n;
  state.grip_detected = latest_.status.grip_detected;
  state.busy = latest_.status.busy;
  state.fault_cause = latest_.fault;
  state.device_error_code = latest_.code;
  // A status older than stale_after_ms is no status: the link is as good as lost.
  if (state.fault_cause == hal::GripperFault::kNone &&
      cycle.now_ns - latest_.stamp_ns > static_cast<std::int64_t>(params_.stale_after_ms * 1e6))
    state.fault_cause = hal::GripperFault::kTimeout;
  state.fault = state.fault_cause != hal::GripperFault::kNone;
  return state.fault ? hal::ReturnType::kError : hal::ReturnType::kOk;
}

hal::ReturnType OnRobotGripperDriver::write(const hal::CycleInfo&, const hal::GripperCommand& command) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  if (command.keep_current) return hal::ReturnType::kOk;  // no register written
  if (!std::isfinite(command.width_m) || !std::isfinite(command.force_n) || !std::isfinite(command.speed_mps) ||
      command.width_m < 0.0 || command.force_n < 0.0 || command.speed_mps < 0.0) {
    ++counters_.rejected_commands;
    return hal::ReturnType::kError;
  }
  const hal::GripperCommand& last = pending_.command;
  // Within the registers' resolution it is the same command: do not restart the motion.
  if (pending_.sequence != 0 && std::abs(command.width_m - last.width_m) < 0.5e-4 &&
      std::abs(command.force_n - last.force_n) < 0.05 && std::abs(command.speed_mps - last.speed_mps) < 1e-3)
    return hal::ReturnType::kOk;
  pending_.command = command;
  ++pending_.sequence;
  commands_.write_from_rt(pending_);
  return hal::ReturnType::kOk;
}

}  // namespace platehand::drivers::onrobot
