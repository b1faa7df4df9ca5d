#include "drivers/can/socketcan_bus.hpp"

#include "drivers/can/socket_control.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace platehand::drivers::can {

namespace {

std::string errno_text(int e) { return std::string(std::strerror(e)); }

}  // namespace

SocketCanBus::SocketCanBus(const std::string& interface_name, int receive_buffer_bytes)
    : interface_name_(interface_name), spec_("socketcan:" + interface_name) {
  if (interface_name.empty() || interface_name.size() >= IFNAMSIZ)
    throw BusError(spec_ + ": the interface name must be 1 to " + std::to_string(IFNAMSIZ - 1) + " characters");
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    const int e = errno;
    if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT)
      throw BusError(spec_ + ": this kernel has no PF_CAN sockets (" + errno_text(e) +
                     "); load the can and can_raw modules, or use udp:GROUP:PORT");
    throw BusError(spec_ + ": cannot open a CAN socket: " + errno_text(e));
  }
  const unsigned index = if_nametoindex(interface_name.c_str());
  if (index == 0) {
    ::close(fd_);
    fd_ = -1;
    throw BusError(spec_ + ": no network interface '" + interface_name + "' (see `ip link`; for a virtual bus: " +
                   "ip link add dev " + interface_name + " type vcan && ip link set " + interface_name + " up)");
  }
  // Controller problems arrive as error frames; each class is counted below.
  const can_err_mask_t error_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_TRX | CAN_ERR_ACK |
                                    CAN_ERR_BUSOFF | CAN_ERR_BUSERROR | CAN_ERR_RESTARTED;
  const int on = 1;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &error_mask, sizeof(error_mask)) != 0 ||
      setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) != 0 ||
      setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw BusError(spec_ + ": setsockopt failed: " + errno_text(e));
  }
  // A burst (a log replay, a start-up flood) must not overflow the default buffer;
  // SO_RCVBUFFORCE passes rmem_max with CAP_NET_ADMIN, SO_RCVBUF is capped by it.
  if (setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &receive_buffer_bytes, sizeof(receive_buffer_bytes)) != 0)
    (void)setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof(receive_buffer_bytes));
  socklen_t len = sizeof(receive_buffer_bytes_);
  (void)getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes_, &len);
  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = static_cast<int>(index);
  if (bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw BusError(spec_ + ": cannot bind to the interface: " + errno_text(e));
  }
}

SocketCanBus::~SocketCanBus() {
  if (fd_ >= 0) ::close(fd_);
}

void SocketCanBus::set_receive_filter(std::span<const std::uint32_t> ids) {
  std::vector<can_filter> filters;
  for (std::uint32_t id : ids) {
    can_filter f{};
    const bool extended = id > kStandardIdMask;
    f.can_id = extended ? (id | CAN_EFF_FLAG) : id;
    f.can_mask = (extended ? CAN_EFF_MASK : CAN_SFF_MASK) | CAN_EFF_FLAG;  // data and remote frames alike
    filters.push_back(f);
  }
  if (filters.empty()) filters.push_back(can_filter{0, 0});  // everything
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                 static_cast<socklen_t>(filters.size() * sizeof(can_filter))) != 0)
    throw BusError(spec_ + ": CAN_RAW_FILTER: " + errno_text(errno));
}

SendStatus SocketCanBus::send(const CanFrame& frame) noexcept {
  if (!is_valid(frame) || frame.error) return SendStatus::kInvalidFrame;
  can_frame raw{};
  raw.can_id = frame.id | (frame.extended ? CAN_EFF_FLAG : 0u) | (frame.remote ? CAN_RTR_FLAG : 0u);
  raw.len = frame.dlc;
  std::memcpy(raw.data, frame.data.data(), frame.dlc);
  const ssize_t n = ::write(fd_, &raw, sizeof(raw));
  if (n == static_cast<ssize_t>(sizeof(raw))) {
    ++counters_.tx_frames;
    return SendStatus::kOk;
  }
  const int e = n < 0 ? errno : EIO;
  if (e == EAGAIN || e == EWOULDBLOCK || e == ENOBUFS) {
    ++counters_.tx_queue_full;
    return SendStatus::kQueueFull;
  }
  ++counters_.tx_errors;
  return (e == ENETDOWN || state_ == BusState::kBusOff) ? SendStatus::kBusOff : SendStatus::kError;
}

void SocketCanBus::account_error_frame(const CanFrame& f) noexcept { can::account_error_frame(f, state_, counters_); }

std::size_t SocketCanBus::receive(std::span<CanFrame> out) noexcept {
  std::size_t count = 0;
  while (count < out.size()) {
    can_frame raw{};
    iovec iov{&raw, sizeof(raw)};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) ++counters_.rx_errors;
      break;
    }
    if (n != static_cast<ssize_t>(sizeof(raw)) || raw.len > kMaxDlc) {
      ++counters_.rx_malformed;
      continue;
    }
    CanFrame& f = out[count];
    f = CanFrame{};
    const ReceiveControl control_data = read_receive_control(msg);
    f.stamp_ns = control_data.stamp_ns;
    if (control_data.has_drop_count) counters_.rx_kernel_drops = control_data.drop_count;
    f.error = (raw.can_id & CAN_ERR_FLAG) != 0;
    f.extended = !f.error && (raw.can_id & CAN_EFF_FLAG) != 0;
    f.remote = !f.error && (raw.can_id & CAN_RTR_FLAG) != 0;
    f.id = f.error ? (raw.can_id & CAN_ERR_MASK) : (raw.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK));
    f.dlc = raw.len;
    std::memcpy(f.data.data(), raw.data, raw.len);
    if (f.error) account_error_frame(f);
    ++counters_.rx_frames;
    ++count;
  }
  return count;
}

void SocketCanBus::wait_readable(std::int64_t timeout_ns) {
  pollfd p{fd_, POLLIN, 0};
  (void)::poll(&p, 1, static_cast<int>(timeout_ns / 1'000'000));
}

}  // namespace platehand::drivers::can
