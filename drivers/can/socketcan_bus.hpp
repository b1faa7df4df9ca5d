#pragma once
// socketcan:IFACE: a raw PF_CAN socket (linux/can/raw.h), non-blocking, with kernel
// receive timestamps (SO_TIMESTAMPNS), the kernel drop counter (SO_RXQ_OVFL) and
// controller error frames (CAN_RAW_ERR_FILTER) counted into the bus state.
#include <string>
#include <vector>

#include "drivers/can/can_bus.hpp"

namespace platehand::drivers::can {

class SocketCanBus final : public CanBus {
 public:
  // Non-RT. Throws BusError naming the interface and the reason.
  SocketCanBus(const std::string& interface_name, int receive_buffer_bytes);
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  void set_receive_filter(std::span<const std::uint32_t> ids) override;
  [[nodiscard]] SendStatus send(const CanFrame& frame) noexcept override;
  [[nodiscard]] std::size_t receive(std::span<CanFrame> out) noexcept override;
  void wait_readable(std::int64_t timeout_ns) override;
  BusState state() const noexcept override { return state_; }
  const BusCounters& counters() const noexcept override { return counters_; }
  const std::string& spec() const noexcept override { return spec_; }
  const std::string& channel() const noexcept override { return interface_name_; }
  int receive_buffer_bytes() const noexcept { return receive_buffer_bytes_; }

 private:
  void account_error_frame(const CanFrame& frame) noexcept;
  std::string interface_name_;
  std::string spec_;
  int fd_ = -1;
  int receive_buffer_bytes_ = 0;
  BusState state_ = BusState::kActive;
  BusCounters counters_;
};

}  // namespace platehand::drivers::can
