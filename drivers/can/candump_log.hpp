#pragma once
// The can-utils log line, as `candump -l` writes and `canplayer` reads it
// (can-utils lib.c sprint_canframe / parse_canframe; python-can can/io/canutils.py):
//
//   (SECONDS.MICROS) IFACE ID#DATA [T|R]
//
//   ID     3 hex digits: standard; 8 hex digits: extended, or an error frame when
//          bit 29 (CAN_ERR_FLAG, 0x20000000) is set
//   DATA   0..8 bytes as hex pairs; "R" or "R<dlc>" for a remote frame;
//          "##<flags>..." is CAN FD (rejected: classic CAN only)
//   T / R  python-can's direction suffix (transmitted / received); optional
//
// Allocation-free both ways.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "drivers/can/can_frame.hpp"

namespace platehand::drivers::can::candump {

inline constexpr std::uint32_t kErrorFlag = 0x20000000u;  // linux/can.h CAN_ERR_FLAG

enum class ParseStatus : std::uint8_t {
  kOk,
  kEmpty,          // blank line or comment: skip it
  kBadTimestamp,
  kBadInterface,
  kBadId,
  kBadData,        // odd digit count, a non-hex digit, or more than 8 bytes
  kFdFrame,
  kTrailing,       // anything after the frame but a direction flag
};
const char* to_string(ParseStatus status) noexcept;

struct LogLine {
  CanFrame frame;               // frame.stamp_ns: the line's timestamp (ns)
  std::string_view interface_name;  // a view into the parsed line
  char direction = 0;           // 'T', 'R' or 0 when absent
};

// RT-safe. `line` without its newline (a trailing '\n' or '\r' is tolerated).
ParseStatus parse_line(std::string_view line, LogLine& out) noexcept;

// RT-safe. Writes "(S.US) IFACE ID#DATA\n" (no direction, as candump -l); returns the
// length, or 0 when `out` is too small. stamp_ns is the line's time.
std::size_t format_line(const CanFrame& frame, std::string_view interface_name, std::int64_t stamp_ns,
                        std::span<char> out) noexcept;

inline constexpr std::size_t kMaxLineBytes = 96;

}  // namespace platehand::drivers::can::candump
