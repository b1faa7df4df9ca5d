#pragma once
// Encoders and decoders for NMT, SYNC, heartbeat, EMCY, expedited SDO and mapped PDOs,
// and the CiA 402 state decoding. Pure, RT-safe, allocation-free; shared by the driver
// and the simulated drive.
#include <array>
#include <cstdint>

#include "drivers/can/can_frame.hpp"
#include "drivers/canopen_gripper/canopen_protocol.hpp"

namespace platehand::drivers::canopen {

// ---- CiA 402 drive states (statusword decoding, CiA 402 table 31)
enum class DriveState : std::uint8_t {
  kNotReadyToSwitchOn, kSwitchOnDisabled, kReadyToSwitchOn, kSwitchedOn, kOperationEnabled,
  kQuickStopActive, kFaultReactionActive, kFault, kUnknown
};
const char* to_string(DriveState s) noexcept;
DriveState decode_drive_state(std::uint16_t statusword) noexcept;
std::uint16_t encode_statusword(DriveState s) noexcept;  // the state bits only
// The next controlword on the way from `s` towards operation enabled (fault reset from fault).
std::uint16_t controlword_towards_enabled(DriveState s) noexcept;
const char* nmt_state_name(std::uint8_t state) noexcept;
const char* sdo_abort_text(std::uint32_t code) noexcept;

// ---- NMT / SYNC / heartbeat / EMCY
can::CanFrame encode_nmt(NmtCommand command, std::uint8_t node) noexcept;
can::CanFrame encode_sync() noexcept;
can::CanFrame encode_heartbeat(std::uint8_t node, NmtState state) noexcept;
can::CanFrame encode_emcy(std::uint8_t node, std::uint16_t error_code, std::uint8_t error_register) noexcept;

enum class DecodeResult : std::uint8_t { kOk, kNotMine, kBadDlc, kBadValue };
const char* to_string(DecodeResult r) noexcept;
struct NmtRequest { NmtCommand command; std::uint8_t node; };
DecodeResult decode_nmt(const can::CanFrame& f, NmtRequest& out) noexcept;
DecodeResult decode_heartbeat(const can::CanFrame& f, std::uint8_t node, std::uint8_t& state) noexcept;
struct Emcy { std::uint16_t error_code = 0; std::uint8_t error_register = 0; };
DecodeResult decode_emcy(const can::CanFrame& f, std::uint8_t node, Emcy& out) noexcept;

// ---- expedited SDO
struct SdoRequest {
  bool upload = false;        // true: read; false: download (write)
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;    // download data
  std::uint8_t size = 0;      // download bytes 1..4
};
struct SdoResponse {
  bool abort = false;
  bool upload = false;
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;    // upload data
  std::uint8_t size = 0;      // upload bytes (0: size not indicated)
  std::uint32_t abort_code = 0;
};
can::CanFrame encode_sdo_request(std::uint8_t node, const SdoRequest& r) noexcept;
can::CanFrame encode_sdo_response(std::uint8_t node, const SdoResponse& r) noexcept;
// kBadValue: a command specifier that is not expedited download/upload (the server aborts with kAbortBadCommand).
DecodeResult decode_sdo_request(const can::CanFrame& f, std::uint8_t node, SdoRequest& out) noexcept;
DecodeResult decode_sdo_response(const can::CanFrame& f, std::uint8_t node, SdoResponse& out) noexcept;

// ---- PDO mapping: up to 8 bytes of objects, packed little-endian in order.
struct MappedObject {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint8_t bits = 0;  // 8, 16 or 32
};
struct PdoMapping {
  std::array<MappedObject, 8> objects{};
  std::uint8_t count = 0;
  std::uint8_t bytes() const noexcept;
  // CiA 301 mapping entry: index << 16 | subindex << 8 | bits.
  static std::uint32_t entry(const MappedObject& o) noexcept {
    return static_cast<std::uint32_t>(o.index) << 16 | static_cast<std::uint32_t>(o.subindex) << 8 | o.bits;
  }
  static MappedObject from_entry(std::uint32_t e) noexcept {
    return MappedObject{static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>(e >> 8), static_cast<std::uint8_t>(e)};
  }
};
// Values in mapping order (sign-extended on unpack according to `is_signed`).
void pack_pdo(const PdoMapping& m, const std::array<std::int64_t, 8>& values, can::CanFrame& f) noexcept;
DecodeResult unpack_pdo(const PdoMapping& m, const can::CanFrame& f, std::array<std::int64_t, 8>& values) noexcept;
bool is_signed_object(std::uint16_t index) noexcept;

}  // namespace platehand::drivers::canopen
