#pragma once
// Wire format of python-can 4.1's `udp_multicast` interface
// (python-can: can/interfaces/udp_multicast/utils.py pack_message / unpack_message,
//  bus.py UdpMulticastBus). One datagram carries one frame as a msgpack map with
// exactly these keys, packed with use_bin_type=True:
//
//   timestamp              float64, seconds since the epoch (sender's clock)
//   arbitration_id         unsigned int
//   is_extended_id         bool
//   is_remote_frame        bool
//   is_error_frame         bool
//   channel                nil (or a str/int naming the sender's channel)
//   dlc                    unsigned int, 0..8 for classic CAN
//   data                   bin, the payload (len <= 8 here)
//   is_fd                  bool (true is rejected: classic CAN only)
//   bitrate_switch         bool
//   error_state_indicator  bool
//
// Defaults: IPv4 group 239.74.163.2, IPv6 group ff15:7079:7468:6f6e:6465:6d6f:6d63:6173,
// port 43113, hop limit (TTL) 1. python-can binds the port on every interface and joins
// the group on the default multicast interface.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "drivers/can/can_frame.hpp"

namespace platehand::drivers::can::udp_wire {

inline constexpr const char* kDefaultGroupIpv4 = "239.74.163.2";
inline constexpr const char* kDefaultGroupIpv6 = "ff15:7079:7468:6f6e:6465:6d6f:6d63:6173";
inline constexpr std::uint16_t kDefaultPort = 43113;
inline constexpr int kDefaultHopLimit = 1;
inline constexpr std::size_t kMaxDatagramBytes = 512;  // a packed classic frame is ~190 bytes

enum class DecodeStatus : std::uint8_t {
  kOk,
  kNotMsgpack,      // truncated or not a msgpack document
  kNotAMap,
  kUnknownKey,      // python-can's Message(**map) would reject it too
  kBadType,         // a key with a value of the wrong type
  kMissingKey,
  kFdFrame,         // is_fd true: CAN FD is not supported
  kBadId,
  kBadDlc,          // dlc > 8, or data longer than 8 bytes
  kTrailingBytes,
};
const char* to_string(DecodeStatus status) noexcept;

// RT, allocation-free. Returns the datagram size, or 0 when `out` is too small.
std::size_t encode(const CanFrame& frame, double timestamp_s, std::span<char> out) noexcept;

// Reusable decoder: the msgpack parse stack is reserved once at construction, so
// decode() allocates nothing in steady state.
class Decoder {
 public:
  Decoder();
  ~Decoder();
  Decoder(const Decoder&) = delete;
  Decoder& operator=(const Decoder&) = delete;
  // RT. On kOk, `frame` holds the frame and `timestamp_s` the sender's stamp.
  [[nodiscard]] DecodeStatus decode(std::span<const char> datagram, CanFrame& frame, double& timestamp_s) noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace platehand::drivers::can::udp_wire
