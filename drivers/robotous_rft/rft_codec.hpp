#pragma once
// Encoding of RFT commands and assembly/decoding of its two-frame replies.
// Pure, RT-safe and allocation-free; the driver and the simulated device share it.
#include <array>
#include <cstdint>
#include <optional>

#include "drivers/can/can_frame.hpp"
#include "drivers/robotous_rft/rft_protocol.hpp"
#include "hal/types.hpp"

namespace platehand::drivers::robotous_rft {

struct RftIds {
  std::uint32_t command = kDefaultCommandId;
  std::uint32_t response1 = kDefaultResponseId1;
  std::uint32_t response2 = kDefaultResponseId2;
};

struct RftScale {
  double force_divisor = kDefaultForceDivisor;
  double torque_divisor = kDefaultTorqueDivisor;
};

can::CanFrame encode_command(const RftIds& ids, Command command, std::uint8_t arg1 = 0, std::uint8_t arg2 = 0) noexcept;
bool is_known_command(std::uint8_t byte) noexcept;
// Both frames of one reply, from its 16 bytes.
std::array<can::CanFrame, 2> encode_reply(const RftIds& ids, const std::array<std::uint8_t, kReplyBytes>& bytes) noexcept;
std::array<std::uint8_t, kReplyBytes> encode_wrench_reply(Command echo, const hal::Vector6d& wrench, const RftScale& scale,
                                                          std::uint8_t overload_bits) noexcept;

struct Wrench {
  hal::Vector6d wrench = hal::Vector6d::Zero();
  std::uint8_t overload_bits = 0;
};
Wrench decode_wrench(const std::array<std::uint8_t, kReplyBytes>& reply, const RftScale& scale) noexcept;

// Feeds frames from the two response ids; a reply is complete only with its second
// frame right after its first. Anything else is a counted drop: a sample is never
// returned half new.
enum class AssembleResult : std::uint8_t {
  kNotMine,          // another id
  kPending,          // first half stored
  kComplete,         // reply() holds 16 new bytes
  kBadDlc,           // a response frame with DLC != 8: dropped
  kMissingSecond,    // a new first half replaced an unfinished one: that sample is dropped
  kOrphanSecond,     // a second half with no first half: dropped
};
const char* to_string(AssembleResult r) noexcept;

class ReplyAssembler {
 public:
  explicit ReplyAssembler(const RftIds& ids = {}) noexcept : ids_(ids) {}
  AssembleResult feed(const can::CanFrame& frame) noexcept;
  const std::array<std::uint8_t, kReplyBytes>& reply() const noexcept { return reply_; }
  void reset() noexcept { have_first_ = false; }

 private:
  RftIds ids_;
  bool have_first_ = false;
  std::array<std::uint8_t, kReplyBytes> pending_{};
  std::array<std::uint8_t, kReplyBytes> reply_{};
};

// Nearest supported rate / cutoff codes; nullopt when the value is not offered.
std::optional<std::uint8_t> output_rate_code(int hz) noexcept;
std::optional<std::uint8_t> filter_cutoff_code(int hz) noexcept;

}  // namespace platehand::drivers::robotous_rft
