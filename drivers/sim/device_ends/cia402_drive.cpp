#include "drivers/sim/device_ends/cia402_drive.hpp"

#include <cmath>

namespace platehand::drivers::sim {

using namespace canopen;

SimCia402Drive::SimCia402Drive(SimCell& cell, std::unique_ptr<can::CanBus> bus, const SimCia402Params& params)
    : cell_(cell), bus_(std::move(bus)), params_(params) {
  const std::uint8_t n = params_.node;
  const std::uint32_t ids[] = {kNmtId, kSyncId, kRpdo1Base + n, kRpdo2Base + n, kSdoRxBase + n};
  bus_->set_receive_filter(ids);
  reset_communication();
}

void SimCia402Drive::reset_communication() noexcept {
  const std::uint8_t n = params_.node;
  // The predefined connection set, with a plain default mapping.
  rpdo_[0] = Pdo{kRpdo1Base + n, 255, 0, {}, 0, {}, false};
  rpdo_[1] = Pdo{kRpdo2Base + n, 255, 0, {}, 0, {}, false};
  tpdo_[0] = Pdo{kTpdo1Base + n, 255, 10, {}, 0, {}, false};
  tpdo_[1] = Pdo{kTpdo2Base + n, 255, 10, {}, 0, {}, false};
  rpdo_[0].mapping.objects[0] = {kControlword, 0, 16};
  rpdo_[0].mapping.count = 1;
  tpdo_[0].mapping.objects[0] = {kStatusword, 0, 16};
  tpdo_[0].mapping.count = 1;
  rpdo_[1].cob_id |= 0x80000000u;
  tpdo_[1].cob_id |= 0x80000000u;
  heartbeat_ms_ = 0;
  nmt_ = NmtState::kBootUp;
  boot_sent_ = false;
}

std::uint16_t SimCia402Drive::statusword() const noexcept {
  std::uint16_t sw = encode_statusword(state_);
  sw |= kSwRemote;
  if (state_ == DriveState::kOperationEnabled || state_ == DriveState::kSwitchedOn) sw |= kSwVoltageEnabled;
  const bool reached = std::abs(position_ - active_target_) <= params_.target_window_mm * params_.counts_per_mm;
  if (reached || !have_set_point_) sw |= kSwTargetReached;
  if (set_point_ack_) sw |= kSwSetPointAcknowledge;
  return sw;
}

std::int64_t SimCia402Drive::object_value(std::uint16_t index) const noexcept {
  switch (index) {
    case kControlword: return controlword_;
    case kStatusword: return statusword();
    case kModesOfOperation: return mode_;
    case kModesOfOperationDisplay: return mode_;
    case kTargetPosition: return target_;
    case kPositionActual: return position_;
    case kVelocityActual: return velocity_;
    case kTorqueActual: return torque_;
    case kMaxTorque: return max_torque_;
    case kProfileVelocity: return profile_velocity_;
    case kErrorCode: return error_code_;
    default: return 0;
  }
}

void SimCia402Drive::set_object(std::uint16_t index, std::int64_t v) noexcept {
  switch (index) {
    case kControlword: apply_controlword(static_cast<std::uint16_t>(v)); break;
    case kModesOfOperation: mode_ = static_cast<std::int8_t>(v); break;
    case kTargetPosition: target_ = static_cast<std::int32_t>(v); break;
    case kMaxTorque: max_torque_ = static_cast<std::uint16_t>(std::min<std::int64_t>(v, 1000)); break;
    case kProfileVelocity: profile_velocity_ = static_cast<std::uint32_t>(v); break;
    default: break;
  }
}

void SimCia402Drive::apply_controlword(std::uint16_t cw) noexcept {
  const std::uint16_t previous = controlword_;
  controlword_ = cw;
  if (state_ == DriveState::kFault) {
    if ((cw & kCwFaultReset) && !(previous & kCwFaultReset)) {
      state_ = DriveState::kSwitchOnDisabled;
      error_code_ = 0;
    }
    return;
  }
  const bool disable_voltage = (cw & 0x0002) == 0;
  const bool quick_stop = (cw & 0x0006) == 0x0002;
  const bool shutdown = (cw & 0x0087) == 0x0006;
  const bool switch_on = (cw & 0x008F) == 0x0007;
  const bool enable = (cw & 0x008F) == 0x000F;
  switch (state_) {
    case DriveState::kSwitchOnDisabled:
      if (shutdown) state_ = DriveState::kReadyToSwitchOn;
      break;
    case DriveState::kReadyToSwitchOn:
      if (switch_on) state_ = DriveState::kSwitchedOn;
      else if (disable_voltage || quick_stop) state_ = DriveState::kSwitchOnDisabled;
      break;
    case DriveState::kSwitchedOn:
      if (enable) state_ = DriveState::kOperationEnabled;
      else if (shutdown) state_ = DriveState::kReadyToSwitchOn;
      else if (disable_voltage || quick_stop) state_ = DriveState::kSwitchOnDisabled;
      break;
    case DriveState::kOperationEnabled:
      if (quick_stop) state_ = DriveState::kQuickStopActive;
      else if (disable_voltage) state_ = DriveState::kSwitchOnDisabled;
      else if (shutdown) state_ = DriveState::kReadyToSwitchOn;
      else if (switch_on) state_ = DriveState::kSwitchedOn;
      break;
    case DriveState::kQuickStopActive:
      if (disable_voltage) state_ = DriveState::kSwitchOnDisabled;
      break;
    default: break;
  }
  if (state_ != DriveState::kOperationEnabled) {
    // Power off: the fingers stop where they are and hold no force.
    hal::GripperCommand hold;
    hold.width_m = position_ / params_.counts_per_mm * 1e-3;
    hold.force_n = 0.0;
    cell_.latch_gripper_command(hold);
    set_point_ack_ = false;
    return;
  }
  // Profile position: a rising bit 4 takes the set-point; bit 12 acknowledges it until bit 4 falls.
  if ((cw & kCwNewSetPoint) && !(previous & kCwNewSetPoint) && mode_ == kProfilePositionMode) {
    active_target_ = target_;
    have_set_point_ = true;
    set_point_ack_ = true;
    hal::GripperCommand c;
    c.width_m = target_ / params_.counts_per_mm * 1e-3;
    c.force_n = max_torque_ * 1e-3 * params_.rated_force_n;
    c.speed_mps = std::max(1.0, static_cast<double>(profile_velocity_)) / params_.counts_per_mm * 1e-3;
    cell_.latch_gripper_command(c);
  }
  if (!(cw & kCwNewSetPoint)) set_point_ack_ = false;
}

void SimCia402Drive::inject_fault(std::uint16_t code) noexcept {
  state_ = DriveState::kFault;
  error_code_ = code;
  apply_controlword(controlword_);  // fingers off
  if (!silent_) (void)bus_->send(encode_emcy(params_.node, code, 0x01));
}

std::uint32_t SimCia402Drive::sdo_read(std::uint16_t index, std::uint8_t sub, std::uint32_t& abort) noexcept {
  abort = 0;
  auto need_sub0 = [&] {
    if (sub != 0) abort = kAbortNoSubindex;
  };
  if (index == kRpdoCommBase || index == kRpdoCommBase + 1 || index == kTpdoCommBase || index == kTpdoCommBase + 1) {
    const Pdo& p = index >= kTpdoCommBase ? tpdo_[index - kTpdoCommBase] : rpdo_[index - kRpdoCommBase];
    switch (sub) {
      case 0: return 5;
      case 1: return p.cob_id;
      case 2: return p.transmission_type;
      case 5: return p.event_timer_ms;
      default: abort = kAbortNoSubindex; return 0;
    }
  }
  if (index == kRpdoMapBase || index == kRpdoMapBase + 1 || index == kTpdoMapBase || index == kTpdoMapBase + 1) {
    const Pdo& p = index >= kTpdoMapBase ? tpdo_[index - kTpdoMapBase] : rpdo_[index - kRpdoMapBase];
    if (sub == 0) return p.mapping.count;
    if (sub > 8) {
      abort = kAbortNoSubindex;
      return 0;
    }
    return PdoMapping::entry(p.mapping.objects[sub - 1]);
  }
  switch (index) {
    case kDeviceType: need_sub0(); return params_.device_type;
    case kProducerHeartbeatTime: need_sub0(); return heartbeat_ms_;
    case kControlword: case kStatusword: case kModesOfOperation: case kModesOfOperationDisplay: case kTargetPosition:
    case kPositionActual: case kVelocityActual: case kTorqueActual: case kMaxTorque: case kProfileVelocity: case kErrorCode:
      need_sub0();
      return static_cast<std::uint32_t>(object_value(index));
    default: abort = kAbortNoObject; return 0;
  }
}

namespace {
std::uint8_t object_size(std::uint16_t index) noexcept {
  switch (index) {
    case kModesOfOperation: case kModesOfOperationDisplay: return 1;
    case kControlword: case kStatusword: case kTorqueActual: case kMaxTorque: case kErrorCode: case kProducerHeartbeatTime: return 2;
    default: return 4;
  }
}
bool mappable(std::uint16_t index, bool tpdo) noexcept {
  switch (index) {
    case kControlword: case kTargetPosition: case kMaxTorque: case kProfileVelocity: case kModesOfOperation: return true;
    case kStatusword: case kPositionActual: case kVelocityActual: case kTorqueActual: case kModesOfOperationDisplay: return tpdo;
    default: return false;
  }
}
}  // namespace

std::uint32_t SimCia402Drive::sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) noexcept {
  const bool comm = index == kRpdoCommBase || index == kRpdoCommBase + 1 || index == kTpdoCommBase || index == kTpdoCommBase + 1;
  const bool map = index == kRpdoMapBase || index == kRpdoMapBase + 1 || index == kTpdoMapBase || index == kTpdoMapBase + 1;
  if (comm) {
    const bool tpdo = index >= kTpdoCommBase;
    Pdo& p = tpdo ? tpdo_[index - kTpdoCommBase] : rpdo_[index - kRpdoCommBase];
    switch (sub) {
      case 1:
        if (size != 4) return kAbortLengthMismatch;
        p.cob_id = value;
        return 0;
      case 2:
        if (size != 1) return kAbortLengthMismatch;
        p.transmission_type = static_cast<std::uint8_t>(value);
        return 0;
      case 5:
        if (size != 2) return kAbortLengthMismatch;
        p.event_timer_ms = static_cast<std::uint16_t>(value);
        return 0;
      default: return kAbortNoSubindex;
    }
  }
  if (map) {
    const bool tpdo = index >= kTpdoMapBase;
    Pdo& p = tpdo ? tpdo_[index - kTpdoMapBase] : rpdo_[index - kRpdoMapBase];
    if (!(p.cob_id & 0x80000000u)) return kAbortDeviceState;  // remap only a disabled PDO
    if (sub == 0) {
      if (size != 1) return kAbortLengthMismatch;
      if (value > 8) return kAbortValueTooHigh;
      PdoMapping m = p.mapping;
      m.count = static_cast<std::uint8_t>(value);
      if (m.bytes() > 8) return kAbortPdoTooLong;
      p.mapping.count = m.count;
      return 0;
    }
    if (sub > 8) return kAbortNoSubindex;
    if (p.mapping.count != 0) return kAbortDeviceState;  // CiA 301: sub 0 = 0 before changing entries
    if (size != 4) return kAbortLengthMismatch;
    const MappedObject o = PdoMapping::from_entry(value);
    if (!mappable(o.index, tpdo) || o.subindex != 0 || o.bits != object_size(o.index) * 8) return kAbortNotMappable;
    p.mapping.objects[sub - 1] = o;
    return 0;
  }
  switch (index) {
    case kDeviceType: case kStatusword: case kModesOfOperationDisplay: case kPositionActual: case kVelocityActual:
    case kTorqueActual: case kErrorCode:
      return sub == 0 ? kAbortReadOnly : kAbortNoSubindex;
    case kProducerHeartbeatTime:
    case kControlword: case kModesOfOperation: case kTargetPosition: case kMaxTorque: case kProfileVelocity:
      if (sub != 0) return kAbortNoSubindex;
      if (size != object_size(index)) return kAbortLengthMismatch;
      if (index == kProducerHeartbeatTime) {
        heartbeat_ms_ = static_cast<std::uint16_t>(value);
        return 0;
      }
      if (index == kModesOfOperation && static_cast<std::int8_t>(value) != kProfilePositionMode) return kAbortValueRange;
      if (index == kMaxTorque && value > 1000) return kAbortValueTooHigh;
      set_object(index, index == kModesOfOperation ? static_cast<std::int8_t>(value) : static_cast<std::int64_t>(value));
      return 0;
    default: return kAbortNoObject;
  }
}

void SimCia402Drive::handle_sdo(const SdoRequest& r) noexcept {
  ++counters_.sdo_requests;
  SdoResponse resp;
  resp.index = r.index;
  resp.subindex = r.subindex;
  std::uint32_t abort = 0;
  if (r.upload) {
    resp.upload = true;
    resp.value = sdo_read(r.index, r.subindex, abort);
    const bool mapping_object = r.index >= kRpdoCommBase && r.index <= kTpdoMapBase + 1;
    resp.size = mapping_object ? (r.subindex == 0 ? 1 : 4) : object_size(r.index);
  } else {
    abort = sdo_write(r.index, r.subindex, r.value, r.size);
  }
  if (abort != 0) {
    resp.abort = true;
    resp.abort_code = abort;
    ++counters_.sdo_aborts;
  }
  (void)bus_->send(encode_sdo_response(params_.node, resp));
}

void SimCia402Drive::send_tpdo(Pdo& p, std::int64_t now_ns, bool only_if_changed) noexcept {
  if ((p.cob_id & 0x80000000u) || p.mapping.count == 0) return;
  std::array<std::int64_t, 8> values{};
  for (std::uint8_t i = 0; i < p.mapping.count; ++i) values[i] = object_value(p.mapping.objects[i].index);
  can::CanFrame f;
  f.id = p.cob_id & 0x7FF;
  pack_pdo(p.mapping, values, f);
  if (only_if_changed && p.sent_once && f.id == p.last_sent.id && f.dlc == p.last_sent.dlc && f.data == p.last_sent.data)
    return;
  if (bus_->send(f) == can::SendStatus::kOk) ++counters_.tpdos_sent;
  p.last_sent = f;
  p.sent_once = true;
  p.last_sent_ns = now_ns;
}

void SimCia402Drive::set_nmt(NmtState state) noexcept {
  const bool changed = state != nmt_;
  nmt_ = state;
  if (changed && heartbeat_ms_ > 0 && bus_->send(encode_heartbeat(params_.node, nmt_)) == can::SendStatus::kOk)
    ++counters_.heartbeats_sent;
}

void SimCia402Drive::handle(const can::CanFrame& f, std::int64_t now_ns) noexcept {
  const std::uint8_t n = params_.node;
  NmtRequest nmt{};
  if (decode_nmt(f, nmt) == DecodeResult::kOk) {
    if (nmt.node != 0 && nmt.node != n) return;
    ++counters_.nmt;
    switch (nmt.command) {
      case NmtCommand::kStart: set_nmt(NmtState::kOperational); break;
      case NmtCommand::kStop: set_nmt(NmtState::kStopped); break;
      case NmtCommand::kEnterPreOperational: set_nmt(NmtState::kPreOperational); break;
      case NmtCommand::kResetNode:
      case NmtCommand::kResetCommunication:
        reset_communication();
        state_ = nmt.command == NmtCommand::kResetNode ? DriveState::kSwitchOnDisabled : state_;
        break;
    }
    return;
  }
  if (f.id == kSyncId) {
    if (nmt_ == NmtState::kOperational)
      for (Pdo& p : tpdo_)
        if (p.transmission_type >= 1 && p.transmission_type <= 240) send_tpdo(p, now_ns, false);
    return;
  }
  SdoRequest sdo;
  const DecodeResult d = decode_sdo_request(f, n, sdo);
  if (d == DecodeResult::kOk) {
    if (nmt_ == NmtState::kStopped) return;  // no SDO in stopped
    handle_sdo(sdo);
    return;
  }
  if (d == DecodeResult::kBadValue) {
    SdoResponse abort;
    abort.abort = true;
    abort.abort_code = kAbortBadCommand;
    abort.index = sdo.index;
    abort.subindex = sdo.subindex;
    (void)bus_->send(encode_sdo_response(n, abort));
    return;
  }
  if (d == DecodeResult::kBadDlc) {
    ++counters_.bad_frames;
    return;
  }
  for (Pdo& p : rpdo_) {
    if ((p.cob_id & 0x80000000u) || f.id != (p.cob_id & 0x7FF)) continue;
    if (nmt_ != NmtState::kOperational) return;
    std::array<std::int64_t, 8> values{};
    if (unpack_pdo(p.mapping, f, values) != DecodeResult::kOk) {
      ++counters_.bad_frames;
      return;
    }
    ++counters_.rpdos;
    // Limits and target first, the controlword (which may start the move) last.
    for (std::uint8_t i = 0; i < p.mapping.count; ++i)
      if (p.mapping.objects[i].index != kControlword) set_object(p.mapping.objects[i].index, values[i]);
    for (std::uint8_t i = 0; i < p.mapping.count; ++i)
      if (p.mapping.objects[i].index == kControlword) set_object(kControlword, values[i]);
    return;
  }
}

void SimCia402Drive::update_fingers(std::int64_t now_ns) noexcept {
  cell_.advance_gripper(now_ns);
  hal::GripperState g;
  cell_.sample_gripper(g);
  const std::int32_t previous = position_;
  position_ = static_cast<std::int32_t>(std::lround(cell_.gripper_true_width_m() * 1e3 * params_.counts_per_mm));
  if (last_update_ns_ >= 0 && now_ns > last_update_ns_) {
    const double dt = static_cast<double>(now_ns - last_update_ns_) * 1e-9;
    velocity_ = static_cast<std::int32_t>(std::lround((position_ - previous) / dt));
  }
  last_update_ns_ = now_ns;
  gripping_ = g.grip_detected;
  const bool enabled = state_ == DriveState::kOperationEnabled;
  // At the stall the drive pushes with its torque limit; in free motion it needs little.
  torque_ = static_cast<std::int16_t>(!enabled ? 0 : gripping_ ? max_torque_ : g.busy ? 30 : 0);
}

void SimCia402Drive::poll(std::int64_t now_ns) noexcept {
  if (silent_) {
    can::CanFrame sink[16];
    while (bus_->receive(sink) == std::size(sink)) {
    }
    return;
  }
  if (!boot_sent_) {
    (void)bus_->send(encode_heartbeat(params_.node, NmtState::kBootUp));
    boot_sent_ = true;
    nmt_ = NmtState::kPreOperational;
    last_heartbeat_ns_ = now_ns;
  }
  can::CanFrame frames[16];
  for (;;) {
    const std::size_t count = bus_->receive(frames);
    for (std::size_t i = 0; i < count; ++i)
      if (!frames[i].error) handle(frames[i], now_ns);
    if (count < std::size(frames)) break;
  }
  update_fingers(now_ns);
  if (heartbeat_ms_ > 0 && now_ns - last_heartbeat_ns_ >= static_cast<std::int64_t>(heartbeat_ms_) * 1'000'000) {
    if (bus_->send(encode_heartbeat(params_.node, nmt_)) == can::SendStatus::kOk) ++counters_.heartbeats_sent;
    last_heartbeat_ns_ = now_ns;
  }
  if (nmt_ != NmtState::kOperational) return;
  for (Pdo& p : tpdo_) {
    if (p.transmission_type < 254) continue;
    const bool timer_due = p.event_timer_ms > 0 &&
                           now_ns - p.last_sent_ns >= static_cast<std::int64_t>(p.event_timer_ms) * 1'000'000;
    send_tpdo(p, now_ns, !timer_due);
  }
}

}  // namespace platehand::drivers::sim
