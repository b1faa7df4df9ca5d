#include "drivers/robotous_rft/rft_codec.hpp"

#include <cmath>
#include <cstring>

namespace platehand::drivers::robotous_rft {

const char* to_string(AssembleResult r) noexcept {
  switch (r) {
    case AssembleResult::kNotMine: return "not_mine";
    case AssembleResult::kPending: return "pending";
    case AssembleResult::kComplete: return "complete";
    case AssembleResult::kBadDlc: return "bad_dlc";
    case AssembleResult::kMissingSecond: return "missing_second";
    case AssembleResult::kOrphanSecond: return "orphan_second";
  }
  return "?";
}

can::CanFrame encode_command(const RftIds& ids, Command command, std::uint8_t arg1, std::uint8_t arg2) noexcept {
  can::CanFrame f;
  f.id = ids.command;
  f.dlc = 8;
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = arg1;
  f.data[2] = arg2;
  return f;
}

bool is_known_command(std::uint8_t b) noexcept {
  switch (static_cast<Command>(b)) {
    case Command::kProductName: case Command::kSerialNumber: case Command::kFirmwareVersion:
    case Command::kSetFilter: case Command::kOneSample: case Command::kStartStreaming:
    case Command::kStopStreaming: case Command::kSetOutputRate: case Command::kSetBias:
    case Command::kOverloadCount:
      return true;
  }
  return false;
}

std::array<can::CanFrame, 2> encode_reply(const RftIds& ids, const std::array<std::uint8_t, kReplyBytes>& bytes) noexcept {
  std::array<can::CanFrame, 2> frames;
  frames[0].id = ids.response1;
  frames[1].id = ids.response2;
  for (int i = 0; i < 2; ++i) {
    frames[static_cast<std::size_t>(i)].dlc = 8;
    std::memcpy(frames[static_cast<std::size_t>(i)].data.data(), bytes.data() + 8 * i, 8);
  }
  return frames;
}

namespace {
std::int16_t saturate_int16(double v) noexcept {
  if (!std::isfinite(v)) return 0;
  const double r = std::round(v);
  if (r > 32767.0) return 32767;
  if (r < -32768.0) return -32768;
  return static_cast<std::int16_t>(r);
}
}  // namespace

std::array<std::uint8_t, kReplyBytes> encode_wrench_reply(Command echo, const hal::Vector6d& w, const RftScale& scale,
                                                          std::uint8_t overload_bits) noexcept {
  std::array<std::uint8_t, kReplyBytes> b{};
  b[0] = static_cast<std::uint8_t>(echo);
  for (int axis = 0; axis < 6; ++axis) {
    const double divisor = axis < 3 ? scale.force_divisor : scale.torque_divisor;
    const auto raw = static_cast<std::uint16_t>(saturate_int16(w(axis) * divisor));
    b[static_cast<std::size_t>(1 + 2 * axis)] = static_cast<std::uint8_t>(raw >> 8);
    b[static_cast<std::size_t>(2 + 2 * axis)] = static_cast<std::uint8_t>(raw & 0xFF);
  }
  b[kOverloadByte] = overload_bits;
  return b;
}

Wrench decode_wrench(const std::array<std::uint8_t, kReplyBytes>& b, const RftScale& scale) noexcept {
  Wrench out;
  for (int axis = 0; axis < 6; ++axis) {
    const auto raw = static_cast<std::int16_t>(static_cast<std::uint16_t>(b[static_cast<std::size_t>(1 + 2 * axis)] << 8 |
                                                                          b[static_cast<std::size_t>(2 + 2 * axis)]));
    const double divisor = axis < 3 ? scale.force_divisor : scale.torque_divisor;
    out.wrench(axis) = static_cast<double>(raw) / divisor;
  }
  out.overload_bits = static_cast<std::uint8_t>(b[kOverloadByte] & 0x3F);
  return out;
}

AssembleResult ReplyAssembler::feed(const can::CanFrame& f) noexcept {
  if (f.error || f.remote || f.extended || (f.id != ids_.response1 && f.id != ids_.response2)) return AssembleResult::kNotMine;
  if (f.dlc != 8) {
    have_first_ = false;  // the sample it belonged to is lost
    return AssembleResult::kBadDlc;
  }
  if (f.id == ids_.response1) {
    const bool replaced = have_first_;
    std::memcpy(pending_.data(), f.data.data(), 8);
    have_first_ = true;
    return replaced ? AssembleResult::kMissingSecond : AssembleResult::kPending;
  }
  if (!have_first_) return AssembleResult::kOrphanSecond;
  std::memcpy(pending_.data() + 8, f.data.data(), 8);
  reply_ = pending_;
  have_first_ = false;
  return AssembleResult::kComplete;
}

std::optional<std::uint8_t> output_rate_code(int hz) noexcept {
  for (std::size_t code = 1; code < kOutputRateHz.size(); ++code)
    if (kOutputRateHz[code] == hz) return static_cast<std::uint8_t>(code);
  return std::nullopt;
}

std::optional<std::uint8_t> filter_cutoff_code(int hz) noexcept {
  for (std::size_t code = 0; code < kFilterCutoffHz.size(); ++code)
    if (kFilterCutoffHz[code] == hz) return static_cast<std::uint8_t>(code);
  return std::nullopt;
}

}  // namespace platehand::drivers::robotous_rft
