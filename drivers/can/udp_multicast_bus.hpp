#pragma once
// udp:GROUP:PORT[@IFACE]: CAN frames over UDP multicast in python-can's udp_multicast
// format (udp_multicast_protocol.hpp), so a python-can bus is a ready peer.
// Frames this bus sent itself are recognised by the sending socket's port and dropped,
// as a CAN controller does not receive its own frames.
#include <netinet/in.h>

#include <string>
#include <vector>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/id_filter.hpp"
#include "drivers/can/udp_multicast_protocol.hpp"

namespace platehand::drivers::can {

struct UdpBusAddress {
  std::string group = udp_wire::kDefaultGroupIpv4;
  std::uint16_t port = udp_wire::kDefaultPort;
  // The interface the group is joined and sent on. `lo` by default, so a udp: bus stays
  // on this host unless told otherwise (`@eth0`); python-can uses the default route's.
  std::string interface_name = "lo";
  bool ipv6 = false;
};

// Non-RT. "239.74.163.2:43113", "[ff15::1]:43113", "239.1.2.3:5000@eth0", "" (defaults).
UdpBusAddress parse_udp_bus_address(const std::string& text, const std::string& spec);

class UdpMulticastBus final : public CanBus {
 public:
  UdpMulticastBus(const UdpBusAddress& address, const std::string& spec, int receive_buffer_bytes);
  ~UdpMulticastBus() override;
  UdpMulticastBus(const UdpMulticastBus&) = delete;
  UdpMulticastBus& operator=(const UdpMulticastBus&) = delete;

  void set_receive_filter(std::span<const std::uint32_t> ids) override;
  [[nodiscard]] SendStatus send(const CanFrame& frame) noexcept override;
  [[nodiscard]] std::size_t receive(std::span<CanFrame> out) noexcept override;
  void wait_readable(std::int64_t timeout_ns) override;
  // From the error frames the peers send (a simulated controller's bus-off and restart).
  BusState state() const noexcept override { return state_; }
  const BusCounters& counters() const noexcept override { return counters_; }
  const std::string& spec() const noexcept override { return spec_; }
  const std::string& channel() const noexcept override { return channel_; }

 private:
  UdpBusAddress address_;
  std::string spec_;
  std::string channel_;
  int receive_fd_ = -1;
  int send_fd_ = -1;
  std::uint16_t own_send_port_ = 0;
  sockaddr_storage destination_{};
  socklen_t destination_length_ = 0;
  IdFilter filter_;
  udp_wire::Decoder decoder_;
  BusCounters counters_;
  BusState state_ = BusState::kActive;
};

}  // namespace platehand::drivers::can
