#pragma once
// Classic CAN frame (ISO 11898-1; CAN FD is not supported yet). Plain data, RT-safe.
#include <array>
#include <cstdint>

namespace platehand::drivers::can {

inline constexpr std::uint32_t kStandardIdMask = 0x7FFu;       // 11-bit identifiers
inline constexpr std::uint32_t kExtendedIdMask = 0x1FFFFFFFu;  // 29-bit identifiers
inline constexpr std::uint8_t kMaxDlc = 8;

struct CanFrame {
  std::uint32_t id = 0;         // 11 or 29 bits; for an error frame, the error class bits (linux/can/error.h)
  std::uint8_t dlc = 0;         // 0..8
  bool extended = false;
  bool remote = false;
  bool error = false;           // a controller error frame, never sent by a driver
  std::array<std::uint8_t, 8> data{};
  std::int64_t stamp_ns = 0;    // receive time, CLOCK_REALTIME ns (kernel stamp where the transport has one)
  std::int64_t source_stamp_ns = 0;  // the sender's send time where the wire carries it (udp:), else 0
};

// True when the id fits its format and the dlc is 0..8.
constexpr bool is_valid(const CanFrame& f) noexcept {
  if (f.dlc > kMaxDlc) return false;
  if (f.error) return f.id <= kExtendedIdMask;
  return f.extended ? f.id <= kExtendedIdMask : f.id <= kStandardIdMask;
}

constexpr CanFrame make_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) noexcept {
  CanFrame f;
  f.id = id;
  std::uint8_t n = 0;
  for (std::uint8_t b : bytes) {
    if (n == kMaxDlc) break;
    f.data[n++] = b;
  }
  f.dlc = n;
  return f;
}

}  // namespace platehand::drivers::can
