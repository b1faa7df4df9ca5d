#include "drivers/can/udp_multicast_bus.hpp"

#include "drivers/can/socket_control.hpp"

#include <arpa/inet.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>

namespace platehand::drivers::can {

namespace {

std::string errno_text() { return std::strerror(errno); }

std::uint16_t parse_port(const std::string& text, const std::string& spec) {
  if (text.empty() || text.size() > 5 || text.find_first_not_of("0123456789") != std::string::npos)
    throw BusError(spec + ": the port must be a number from 1 to 65535, got '" + text + "'");
  const long v = std::stol(text);
  if (v < 1 || v > 65535) throw BusError(spec + ": the port must be from 1 to 65535, got " + text);
  return static_cast<std::uint16_t>(v);
}

}  // namespace

UdpBusAddress parse_udp_bus_address(const std::string& text_in, const std::string& spec) {
  UdpBusAddress a;
  std::string text = text_in;
  if (const auto at = text.rfind('@'); at != std::string::npos) {
    a.interface_name = text.substr(at + 1);
    text = text.substr(0, at);
    if (a.interface_name.empty()) throw BusError(spec + ": an interface name must follow '@'");
  }
  if (text.empty()) return a;
  std::string group, port;
  if (text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string::npos) throw BusError(spec + ": an IPv6 group needs its closing ']'");
    group = text.substr(1, close - 1);
    if (close + 1 < text.size()) {
      if (text[close + 1] != ':') throw BusError(spec + ": expected ':PORT' after the IPv6 group");
      port = text.substr(close + 2);
    }
    a.ipv6 = true;
  } else {
    const auto colon = text.find(':');
    group = text.substr(0, colon);
    if (colon != std::string::npos) port = text.substr(colon + 1);
  }
  if (!group.empty()) a.group = group;
  else if (a.ipv6) a.group = udp_wire::kDefaultGroupIpv6;
  if (!port.empty()) a.port = parse_port(port, spec);
  if (a.ipv6) {
    in6_addr g{};
    if (inet_pton(AF_INET6, a.group.c_str(), &g) != 1) throw BusError(spec + ": '" + a.group + "' is not an IPv6 address");
    if (g.s6_addr[0] != 0xff) throw BusError(spec + ": '" + a.group + "' is not a multicast group (ff00::/8)");
  } else {
    in_addr g{};
    if (inet_pton(AF_INET, a.group.c_str(), &g) != 1) throw BusError(spec + ": '" + a.group + "' is not an IPv4 address");
    if ((ntohl(g.s_addr) >> 28) != 0xE) throw BusError(spec + ": '" + a.group + "' is not a multicast group (224.0.0.0/4)");
  }
  return a;
}

UdpMulticastBus::UdpMulticastBus(const UdpBusAddress& address, const std::string& spec, int receive_buffer_bytes)
    : address_(address), spec_(spec), channel_(spec) {
  const int family = address.ipv6 ? AF_INET6 : AF_INET;
  const unsigned if_index = if_nametoindex(address.interface_name.c_str());
  if (if_index == 0) throw BusError(spec + ": no network interface '" + address.interface_name + "'");
  auto fail = [&](const std::string& what) {
    const std::string reason = errno_text();
    if (receive_fd_ >= 0) ::close(receive_fd_);
    if (send_fd_ >= 0) ::close(send_fd_);
    receive_fd_ = send_fd_ = -1;
    throw BusError(spec + ": " + what + ": " + reason);
  };
  receive_fd_ = ::socket(family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  send_fd_ = ::socket(family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (receive_fd_ < 0 || send_fd_ < 0) fail("cannot open a UDP socket");
  const int on = 1;
  if (setsockopt(receive_fd_, SOL_SOCKET, SO_REUSEADDR, &on, sizeof(on)) != 0) fail("SO_REUSEADDR");
  (void)setsockopt(receive_fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on));
  if (setsockopt(receive_fd_, SOL_SOCKET, SO_RCVBUFFORCE, &receive_buffer_bytes, sizeof(receive_buffer_bytes)) != 0)
    (void)setsockopt(receive_fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof(receive_buffer_bytes));
  const int hops = udp_wire::kDefaultHopLimit;
  if (address.ipv6) {
    sockaddr_in6 bind_address{};
    bind_address.sin6_family = AF_INET6;
    bind_address.sin6_port = htons(address.port);
    bind_address.sin6_addr = in6addr_any;
    if (bind(receive_fd_, reinterpret_cast<sockaddr*>(&bind_address), sizeof(bind_address)) != 0) fail("bind");
    ipv6_mreq join{};
    inet_pton(AF_INET6, address.group.c_str(), &join.ipv6mr_multiaddr);
    join.ipv6mr_interface = if_index;
    if (setsockopt(receive_fd_, IPPROTO_IPV6, IPV6_JOIN_GROUP, &join, sizeof(join)) != 0)
      fail("joining " + address.group + " (is there a multicast route?)");
    sockaddr_in6 local{};
    local.sin6_family = AF_INET6;
    local.sin6_addr = in6addr_any;
    if (bind(send_fd_, reinterpret_cast<sockaddr*>(&local), sizeof(local)) != 0) fail("bind (send)");
    if (setsockopt(send_fd_, IPPROTO_IPV6, IPV6_MULTICAST_HOPS, &hops, sizeof(hops)) != 0 ||
        setsockopt(send_fd_, IPPROTO_IPV6, IPV6_MULTICAST_LOOP, &on, sizeof(on)) != 0)
      fail("multicast options");
    if (if_index != 0 && setsockopt(send_fd_, IPPROTO_IPV6, IPV6_MULTICAST_IF, &if_index, sizeof(if_index)) != 0)
      fail("IPV6_MULTICAST_IF");
    sockaddr_in6 dst{};
    dst.sin6_family = AF_INET6;
    dst.sin6_port = htons(address.port);
    dst.sin6_addr = join.ipv6mr_multiaddr;
    std::memcpy(&destination_, &dst, sizeof(dst));
    destination_length_ = sizeof(dst);
  } else {
    sockaddr_in bind_address{};
    bind_address.sin_family = AF_INET;
    bind_address.sin_port = htons(address.port);
    bind_address.sin_addr.s_addr = htonl(INADDR_ANY);
    if (bind(receive_fd_, reinterpret_cast<sockaddr*>(&bind_address), sizeof(bind_address)) != 0) fail("bind");
    ip_mreqn join{};
    inet_pton(AF_INET, address.group.c_str(), &join.imr_multiaddr);
    join.imr_ifindex = static_cast<int>(if_index);
    if (setsockopt(receive_fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &join, sizeof(join)) != 0)
      fail("joining " + address.group + " (is there a multicast route?)");
    sockaddr_in local{};
    local.sin_family = AF_INET;
    if (bind(send_fd_, reinterpret_cast<sockaddr*>(&local), sizeof(local)) != 0) fail("bind (send)");
    const unsigned char ttl = static_cast<unsigned char>(hops), loop = 1;
    if (setsockopt(send_fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)) != 0 ||
        setsockopt(send_fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop)) != 0)
      fail("multicast options");
    if (if_index != 0) {
      ip_mreqn via{};
      via.imr_ifindex = static_cast<int>(if_index);
      if (setsockopt(send_fd_, IPPROTO_IP, IP_MULTICAST_IF, &via, sizeof(via)) != 0) fail("IP_MULTICAST_IF");
    }
    sockaddr_in dst{};
    dst.sin_family = AF_INET;
    dst.sin_port = htons(address.port);
    dst.sin_addr = join.imr_multiaddr;
    std::memcpy(&destination_, &dst, sizeof(dst));
    destination_length_ = sizeof(dst);
  }
  sockaddr_storage own{};
  socklen_t own_length = sizeof(own);
  if (getsockname(send_fd_, reinterpret_cast<sockaddr*>(&own), &own_length) != 0) fail("getsockname");
  own_send_port_ = ntohs(address.ipv6 ? reinterpret_cast<sockaddr_in6*>(&own)->sin6_port
                                      : reinterpret_cast<sockaddr_in*>(&own)->sin_port);
}

UdpMulticastBus::~UdpMulticastBus() {
  if (receive_fd_ >= 0) ::close(receive_fd_);
  if (send_fd_ >= 0) ::close(send_fd_);
}

void UdpMulticastBus::set_receive_filter(std::span<const std::uint32_t> ids) { filter_.assign(ids); }

SendStatus UdpMulticastBus::send(const CanFrame& frame) noexcept {
  // python-can's format carries error frames: a simulated controller reports bus-off so.
  if (!is_valid(frame)) return SendStatus::kInvalidFrame;
  char buf[udp_wire::kMaxDatagramBytes];
  const std::size_t n = udp_wire::encode(frame, static_cast<double>(realtime_now_ns()) * 1e-9, buf);
  if (n == 0) return SendStatus::kInvalidFrame;
  const ssize_t sent = ::sendto(send_fd_, buf, n, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&destination_),
                                destination_length_);
  if (sent == static_cast<ssize_t>(n)) {
    ++counters_.tx_frames;
    return SendStatus::kOk;
  }
  if (sent < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    ++counters_.tx_queue_full;
    return SendStatus::kQueueFull;
  }
  ++counters_.tx_errors;
  return SendStatus::kError;
}

std::size_t UdpMulticastBus::receive(std::span<CanFrame> out) noexcept {
  std::size_t count = 0;
  while (count < out.size()) {
    char buf[udp_wire::kMaxDatagramBytes];
    iovec iov{buf, sizeof(buf)};
    sockaddr_storage source{};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
    msghdr msg{};
    msg.msg_name = &source;
    msg.msg_namelen = sizeof(source);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(receive_fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) ++counters_.rx_errors;
      break;
    }
    const std::uint16_t source_port = ntohs(source.ss_family == AF_INET6
                                                ? reinterpret_cast<sockaddr_in6*>(&source)->sin6_port
                                                : reinterpret_cast<sockaddr_in*>(&source)->sin_port);
    if (source_port == own_send_port_) continue;  // our own datagram, looped back
    if (msg.msg_flags & MSG_TRUNC) {
      ++counters_.rx_malformed;
      continue;
    }
    CanFrame f;
    double sender_stamp = 0.0;
    if (decoder_.decode(std::span<const char>(buf, static_cast<std::size_t>(n)), f, sender_stamp) !=
        udp_wire::DecodeStatus::kOk) {
      ++counters_.rx_malformed;
      continue;
    }
    if (!filter_.passes(f)) continue;
    f.stamp_ns = read_receive_control(msg).stamp_ns;
    f.source_stamp_ns = static_cast<std::int64_t>(sender_stamp * 1e9);
    if (f.error) account_error_frame(f, state_, counters_);
    ++counters_.rx_frames;
    out[count++] = f;
  }
  return count;
}

void UdpMulticastBus::wait_readable(std::int64_t timeout_ns) {
  pollfd p{receive_fd_, POLLIN, 0};
  (void)::poll(&p, 1, static_cast<int>(timeout_ns / 1'000'000));
}

}  // namespace platehand::drivers::can
