#pragma once
// What the kernel attaches to a received datagram or CAN frame: the SO_TIMESTAMPNS stamp
// and the SO_RXQ_OVFL drop counter. RT-safe.
#include <sys/socket.h>
#include <time.h>

#include <cstdint>
#include <cstring>

namespace platehand::drivers::can {

inline std::int64_t realtime_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct ReceiveControl {
  std::int64_t stamp_ns = 0;       // the kernel's receive stamp (CLOCK_REALTIME), else now
  bool has_drop_count = false;
  std::uint32_t drop_count = 0;    // the kernel's running total of drops for this socket
};

inline ReceiveControl read_receive_control(msghdr& msg) noexcept {
  ReceiveControl out;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SO_TIMESTAMPNS) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
      out.stamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      std::memcpy(&out.drop_count, CMSG_DATA(c), sizeof(out.drop_count));
      out.has_drop_count = true;
    }
  }
  if (out.stamp_ns == 0) out.stamp_ns = realtime_now_ns();
  return out;
}

}  // namespace platehand::drivers::can
