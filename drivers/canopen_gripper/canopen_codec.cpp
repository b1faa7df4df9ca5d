#include "drivers/canopen_gripper/canopen_codec.hpp"

namespace platehand::drivers::canopen {

const char* to_string(DriveState s) noexcept {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn: return "not_ready_to_switch_on";
    case DriveState::kSwitchOnDisabled: return "switch_on_disabled";
    case DriveState::kReadyToSwitchOn: return "ready_to_switch_on";
    case DriveState::kSwitchedOn: return "switched_on";
    case DriveState::kOperationEnabled: return "operation_enabled";
    case DriveState::kQuickStopActive: return "quick_stop_active";
    case DriveState::kFaultReactionActive: return "fault_reaction_active";
    case DriveState::kFault: return "fault";
    case DriveState::kUnknown: return "unknown";
  }
  return "?";
}

DriveState decode_drive_state(std::uint16_t sw) noexcept {
  if ((sw & 0x4F) == 0x00) return DriveState::kNotReadyToSwitchOn;
  if ((sw & 0x4F) == 0x40) return DriveState::kSwitchOnDisabled;
  if ((sw & 0x6F) == 0x21) return DriveState::kReadyToSwitchOn;
  if ((sw & 0x6F) == 0x23) return DriveState::kSwitchedOn;
  if ((sw & 0x6F) == 0x27) return DriveState::kOperationEnabled;
  if ((sw & 0x6F) == 0x07) return DriveState::kQuickStopActive;
  if ((sw & 0x4F) == 0x0F) return DriveState::kFaultReactionActive;
  if ((sw & 0x4F) == 0x08) return DriveState::kFault;
  return DriveState::kUnknown;
}

std::uint16_t encode_statusword(DriveState s) noexcept {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn: return 0x00;
    case DriveState::kSwitchOnDisabled: return 0x40;
    case DriveState::kReadyToSwitchOn: return 0x21;
    case DriveState::kSwitchedOn: return 0x23;
    case DriveState::kOperationEnabled: return 0x27;
    case DriveState::kQuickStopActive: return 0x07;
    case DriveState::kFaultReactionActive: return 0x0F;
    case DriveState::kFault: return 0x08;
    case DriveState::kUnknown: return 0x00;
  }
  return 0;
}

std::uint16_t controlword_towards_enabled(DriveState s) noexcept {
  switch (s) {
    case DriveState::kSwitchOnDisabled: return kCwShutdown;
    case DriveState::kReadyToSwitchOn: return kCwSwitchOn;
    case DriveState::kSwitchedOn: return kCwEnableOperation;
    case DriveState::kOperationEnabled: return kCwEnableOperation;
    case DriveState::kQuickStopActive: return kCwDisableVoltage;
    case DriveState::kFault: return kCwFaultReset;
    default: return kCwDisableVoltage;
  }
}

const char* nmt_state_name(std::uint8_t s) noexcept {
  switch (static_cast<NmtState>(s)) {
    case NmtState::kBootUp: return "boot_up";
    case NmtState::kStopped: return "stopped";
    case NmtState::kOperational: return "operational";
    case NmtState::kPreOperational: return "pre_operational";
  }
  return "unknown";
}

const char* sdo_abort_text(std::uint32_t code) noexcept {
  switch (code) {
    case kAbortTimeout: return "SDO protocol timed out";
    case kAbortBadCommand: return "client/server command specifier not valid or unknown";
    case kAbortUnsupportedAccess: return "unsupported access to an object";
    case kAbortWriteOnly: return "attempt to read a write-only object";
    case kAbortReadOnly: return "attempt to write a read-only object";
    case kAbortNoObject: return "object does not exist in the object dictionary";
    case kAbortNotMappable: return "object cannot be mapped to the PDO";
    case kAbortPdoTooLong: return "the mapped objects exceed the PDO length";
    case kAbortLengthMismatch: return "data type does not match, length of service parameter does not match";
    case kAbortNoSubindex: return "sub-index does not exist";
    case kAbortValueRange: return "invalid value for parameter";
    case kAbortValueTooHigh: return "value of parameter written too high";
    case kAbortValueTooLow: return "value of parameter written too low";
    case kAbortGeneral: return "general error";
    case kAbortDeviceState: return "data cannot be transferred because of the present device state";
    default: return "unknown abort code";
  }
}

const char* to_string(DecodeResult r) noexcept {
  switch (r) {
    case DecodeResult::kOk: return "ok";
    case DecodeResult::kNotMine: return "not_mine";
    case DecodeResult::kBadDlc: return "bad_dlc";
    case DecodeResult::kBadValue: return "bad_value";
  }
  return "?";
}

namespace {
bool plain(const can::CanFrame& f) noexcept { return !f.error && !f.extended && !f.remote; }
void put_le(can::CanFrame& f, int at, std::uint32_t v, int bytes) noexcept {
  for (int i = 0; i < bytes; ++i) f.data[static_cast<std::size_t>(at + i)] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t get_le(const can::CanFrame& f, int at, int bytes) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(at + i)]) << (8 * i);
  return v;
}
}  // namespace

can::CanFrame encode_nmt(NmtCommand command, std::uint8_t node) noexcept {
  return can::make_frame(kNmtId, {static_cast<std::uint8_t>(command), node});
}
can::CanFrame encode_sync() noexcept { return can::make_frame(kSyncId, {}); }
can::CanFrame encode_heartbeat(std::uint8_t node, NmtState state) noexcept {
  return can::make_frame(kHeartbeatBase + node, {static_cast<std::uint8_t>(state)});
}
can::CanFrame encode_emcy(std::uint8_t node, std::uint16_t error_code, std::uint8_t error_register) noexcept {
  can::CanFrame f;
  f.id = kEmcyBase + node;
  f.dlc = 8;
  put_le(f, 0, error_code, 2);
  f.data[2] = error_register;
  return f;
}

DecodeResult decode_nmt(const can::CanFrame& f, NmtRequest& out) noexcept {
  if (!plain(f) || f.id != kNmtId) return DecodeResult::kNotMine;
  if (f.dlc != 2) return DecodeResult::kBadDlc;
  switch (static_cast<NmtCommand>(f.data[0])) {
    case NmtCommand::kStart: case NmtCommand::kStop: case NmtCommand::kEnterPreOperational:
    case NmtCommand::kResetNode: case NmtCommand::kResetCommunication: break;
    default: return DecodeResult::kBadValue;
  }
  if (f.data[1] > 127) return DecodeResult::kBadValue;
  out = NmtRequest{static_cast<NmtCommand>(f.data[0]), f.data[1]};
  return DecodeResult::kOk;
}

DecodeResult decode_heartbeat(const can::CanFrame& f, std::uint8_t node, std::uint8_t& state) noexcept {
  if (!plain(f) || f.id != kHeartbeatBase + node) return DecodeResult::kNotMine;
  if (f.dlc != 1) return DecodeResult::kBadDlc;
  const std::uint8_t s = f.data[0] & 0x7F;  // bit 7 is the (legacy) node-guarding toggle
  if (s != 0x00 && s != 0x04 && s != 0x05 && s != 0x7F) return DecodeResult::kBadValue;
  state = s;
  return DecodeResult::kOk;
}

DecodeResult decode_emcy(const can::CanFrame& f, std::uint8_t node, Emcy& out) noexcept {
  if (!plain(f) || f.id != kEmcyBase + node) return DecodeResult::kNotMine;
  if (f.dlc != 8) return DecodeResult::kBadDlc;
  out.error_code = static_cast<std::uint16_t>(get_le(f, 0, 2));
  out.error_register = f.data[2];
  return DecodeResult::kOk;
}

can::CanFrame encode_sdo_request(std::uint8_t node, const SdoRequest& r) noexcept {
  can::CanFrame f;
  f.id = kSdoRxBase + node;
  f.dlc = 8;
  if (r.upload) {
    f.data[0] = kSdoUploadRequest;
  } else {
    static constexpr std::uint8_t kBySize[5] = {kSdoDownload4, kSdoDownload1, kSdoDownload2, kSdoDownload3, kSdoDownload4};
    f.data[0] = kBySize[r.size <= 4 ? r.size : 4];
    put_le(f, 4, r.value, 4);
  }
  put_le(f, 1, r.index, 2);
  f.data[3] = r.subindex;
  return f;
}

can::CanFrame encode_sdo_response(std::uint8_t node, const SdoResponse& r) noexcept {
  can::CanFrame f;
  f.id = kSdoTxBase + node;
  f.dlc = 8;
  put_le(f, 1, r.index, 2);
  f.data[3] = r.subindex;
  if (r.abort) {
    f.data[0] = kSdoAbort;
    put_le(f, 4, r.abort_code, 4);
  } else if (r.upload) {
    const std::uint8_t size = r.size == 0 || r.size > 4 ? 4 : r.size;
    f.data[0] = static_cast<std::uint8_t>(0x43 | ((4 - size) << 2));
    put_le(f, 4, r.value, size);
  } else {
    f.data[0] = kSdoDownloadResponse;
  }
  return f;
}

DecodeResult decode_sdo_request(const can::CanFrame& f, std::uint8_t node, SdoRequest& out) noexcept {
  if (!plain(f) || f.id != kSdoRxBase + node) return DecodeResult::kNotMine;
  if (f.dlc != 8) return DecodeResult::kBadDlc;
  out = SdoRequest{};
  out.index = static_cast<std::uint16_t>(get_le(f, 1, 2));
  out.subindex = f.data[3];
  const std::uint8_t cs = f.data[0];
  if (cs == kSdoUploadRequest) {
    out.upload = true;
    return DecodeResult::kOk;
  }
  // Expedited download with size indicated: ccs=1, e=1, s=1, n in bits 2..3.
  if ((cs & 0xF3) == 0x23) {
    out.size = static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x3));
    out.value = get_le(f, 4, out.size);
    return DecodeResult::kOk;
  }
  return DecodeResult::kBadValue;
}

DecodeResult decode_sdo_response(const can::CanFrame& f, std::uint8_t node, SdoResponse& out) noexcept {
  if (!plain(f) || f.id != kSdoTxBase + node) return DecodeResult::kNotMine;
  if (f.dlc != 8) return DecodeResult::kBadDlc;
  out = SdoResponse{};
  out.index = static_cast<std::uint16_t>(get_le(f, 1, 2));
  out.subindex = f.data[3];
  const std::uint8_t cs = f.data[0];
  if (cs == kSdoAbort) {
    out.abort = true;
    out.abort_code = get_le(f, 4, 4);
    return DecodeResult::kOk;
  }
  if (cs == kSdoDownloadResponse) return DecodeResult::kOk;
  if ((cs & 0xE0) == 0x40 && (cs & 0x02)) {  // upload response, expedited
    out.upload = true;
    out.size = (cs & 0x01) ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x3)) : 0;
    out.value = get_le(f, 4, out.size == 0 ? 4 : out.size);
    return DecodeResult::kOk;
  }
  return DecodeResult::kBadValue;  // segmented transfers are not used here
}

std::uint8_t PdoMapping::bytes() const noexcept {
  unsigned bits = 0;
  for (std::uint8_t i = 0; i < count; ++i) bits += objects[i].bits;
  return static_cast<std::uint8_t>(bits / 8);
}

bool is_signed_object(std::uint16_t index) noexcept {
  return index == kTargetPosition || index == kPositionActual || index == kVelocityActual || index == kTorqueActual ||
         index == kModesOfOperation || index == kModesOfOperationDisplay;
}

void pack_pdo(const PdoMapping& m, const std::array<std::int64_t, 8>& values, can::CanFrame& f) noexcept {
  int at = 0;
  for (std::uint8_t i = 0; i < m.count && i < 8; ++i) {
    const int bytes = m.objects[i].bits / 8;
    if (at + bytes > 8) break;
    put_le(f, at, static_cast<std::uint32_t>(values[i]), bytes);
    at += bytes;
  }
  f.dlc = static_cast<std::uint8_t>(at);
}

DecodeResult unpack_pdo(const PdoMapping& m, const can::CanFrame& f, std::array<std::int64_t, 8>& values) noexcept {
  if (f.error || f.remote || f.extended) return DecodeResult::kNotMine;
  if (f.dlc != m.bytes()) return DecodeResult::kBadDlc;
  int at = 0;
  for (std::uint8_t i = 0; i < m.count && i < 8; ++i) {
    const int bytes = m.objects[i].bits / 8;
    const std::uint32_t raw = get_le(f, at, bytes);
    std::int64_t v = raw;
    if (is_signed_object(m.objects[i].index) && bytes < 8) {
      const std::uint32_t sign = 1u << (bytes * 8 - 1);
      if (bytes == 4) v = static_cast<std::int32_t>(raw);
      else if (raw & sign) v = static_cast<std::int64_t>(raw) - (static_cast<std::int64_t>(1) << (bytes * 8));
    }
    values[i] = v;
    at += bytes;
  }
  return DecodeResult::kOk;
}

}  // namespace platehand::drivers::canopen
