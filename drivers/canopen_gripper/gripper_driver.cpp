#include "drivers/canopen_gripper/gripper_driver.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

namespace platehand::drivers::canopen {

GripperDriver::GripperDriver(const GripperParams& params, const rt::Clock& clock) : params_(params), clock_(clock) {}

GripperDriver::~GripperDriver() = default;

bool GripperDriver::send(const can::CanFrame& f) noexcept {
  if (!bus_ || bus_->send(f) != can::SendStatus::kOk) {
    ++counters_.send_failures;
    return false;
  }
  return true;
}

bool GripperDriver::await(const std::function<bool()>& done, double timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::microseconds(static_cast<long>(timeout_ms * 1e3));
  auto next_sync = std::chrono::steady_clock::now();
  const auto sync_period = std::chrono::microseconds(static_cast<long>(params_.sync_period_ms * 1e3));
  while (std::chrono::steady_clock::now() < deadline) {
    // With synchronous TPDOs the drive only reports on SYNC: keep producing it here too.
    if (params_.sync_period_ms > 0.0 && std::chrono::steady_clock::now() >= next_sync) {
      (void)send(encode_sync());
      next_sync += sync_period;
    }
    if (pump_) pump_();
    drain();
    if (done()) return true;
    bus_->wait_readable(1'000'000);
  }
  if (pump_) pump_();
  drain();
  return done();
}

bool GripperDriver::sdo_transfer(const SdoRequest& request, SdoResponse& response) {
  // Drop stale SDO replies before asking.
  can::CanFrame frames[16];
  while (bus_->receive(frames) > 0) {
  }
  if (!send(encode_sdo_request(params_.node, request))) {
    last_error_ = bus_->spec() + ": could not send an SDO request";
    return false;
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::microseconds(static_cast<long>(params_.sdo_timeout_ms * 1e3));
  char where[32];
  std::snprintf(where, sizeof(where), "0x%04X:%02X", request.index, request.subindex);
  while (std::chrono::steady_clock::now() < deadline) {
    if (pump_) pump_();
    const std::size_t n = bus_->receive(frames);
    for (std::size_t i = 0; i < n; ++i) {
      SdoResponse r;
      if (decode_sdo_response(frames[i], params_.node, r) != DecodeResult::kOk) {
        handle(frames[i]);
        continue;
      }
      if (r.index != request.index || r.subindex != request.subindex) continue;
      if (r.abort) {
        char code[16];
        std::snprintf(code, sizeof(code), "0x%08X", r.abort_code);
        last_error_ = bus_->spec() + ": node " + std::to_string(params_.node) + " aborted the SDO " +
                      (request.upload ? "read of " : "write of ") + where + ": " + code + " " + sdo_abort_text(r.abort_code);
        return false;
      }
      if (r.upload != request.upload) continue;
      response = r;
      return true;
    }
    if (n == 0) bus_->wait_readable(1'000'000);
  }
  last_error_ = bus_->spec() + ": node " + std::to_string(params_.node) + " did not answer the SDO " +
                (request.upload ? "read of " : "write of ") + where + " within " +
                std::to_string(static_cast<int>(params_.sdo_timeout_ms)) + " ms";
  return false;
}

bool GripperDriver::sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) {
  SdoRequest q;
  q.index = index;
  q.subindex = sub;
  q.value = value;
  q.size = size;
  SdoResponse r;
  return sdo_transfer(q, r);
}

bool GripperDriver::sdo_read(std::uint16_t index, std::uint8_t sub, std::uint32_t& value) {
  SdoRequest q;
  q.upload = true;
  q.index = index;
  q.subindex = sub;
  SdoResponse r;
  if (!sdo_transfer(q, r)) return false;
  value = r.value;
  return true;
}

bool GripperDriver::write_mapping(std::uint16_t comm, std::uint16_t map, std::uint32_t cob_id, const PdoMapping& m,
                                  bool is_tpdo) {
  constexpr std::uint32_t kInvalid = 0x80000000u;  // COB-ID bit 31: PDO disabled while it is remapped
  if (!sdo_write(comm, 1, cob_id | kInvalid, 4) || !sdo_write(map, 0, 0, 1)) return false;
  for (std::uint8_t i = 0; i < m.count; ++i)
    if (!sdo_write(map, static_cast<std::uint8_t>(i + 1), PdoMapping::entry(m.objects[i]), 4)) return false;
  if (!sdo_write(map, 0, m.count, 1)) return false;
  if (is_tpdo) {
    const bool sync = params_.sync_period_ms > 0.0;
    if (!sdo_write(comm, 2, sync ? 1u : 255u, 1)) return false;  // every SYNC, or event-driven
    if (!sync && !sdo_write(comm, 5, params_.tpdo_event_ms, 2)) return false;
  }
  return m.count == 0 ? true : sdo_write(comm, 1, cob_id, 4);
}

hal::CallbackReturn GripperDriver::on_configure() {
  try {
    bus_ = can::open_can_bus(can::BusOptions{params_.bus, params_.record, 1 << 20});
  } catch (const can::BusError& e) {
    last_error_ = e.what();
    return hal::CallbackReturn::kError;
  }
  const std::uint8_t n = params_.node;
  const std::uint32_t ids[] = {kTpdo1Base + n, kTpdo2Base + n, kSdoTxBase + n, kHeartbeatBase + n, kEmcyBase + n};
  bus_->set_receive_filter(ids);
  nmt_state_ = 0xFF;
  have_status_ = false;
  // Reset communication: the node comes back with its boot-up message, default PDOs and
  // in pre-operational, whatever an earlier session left it in.
  if (!send(encode_nmt(NmtCommand::kResetCommunication, n))) {
    last_error_ = bus_->spec() + ": could not send NMT";
    return hal::CallbackReturn::kFailure;
  }
  if (!await([&] { return nmt_state_ == static_cast<std::uint8_t>(NmtState::kBootUp); }, params_.state_timeout_ms)) {
    last_error_ = bus_->spec() + ": node " + std::to_string(n) +
                  " sent no boot-up message after NMT reset communication" + can::udp_peer_hint(params_.bus);
    return hal::CallbackReturn::kFailure;
  }
  if (!send(encode_nmt(NmtCommand::kEnterPreOperational, n))) {
    last_error_ = bus_->spec() + ": could not send NMT";
    return hal::CallbackReturn::kFailure;
  }
  std::uint32_t device_type = 0, mode = 0;
  if (!sdo_read(kDeviceType, 0, device_type)) return hal::CallbackReturn::kFailure;
  if ((device_type & 0xFFFF) != kProfile402) {
    last_error_ = bus_->spec() + ": node " + std::to_string(n) + " is not a CiA 402 drive (0x1000 = " +
                  std::to_string(device_type) + ")";
    return hal::CallbackReturn::kFailure;
  }
  if (!sdo_write(kProducerHeartbeatTime, 0, params_.heartbeat_ms, 2) ||
      !write_mapping(kRpdoCommBase, kRpdoMapBase, kRpdo1Base + n, params_.rpdo1, false) ||
      !write_mapping(kRpdoCommBase + 1, kRpdoMapBase + 1, kRpdo2Base + n, params_.rpdo2, false) ||
      !write_mapping(kTpdoCommBase, kTpdoMapBase, kTpdo1Base + n, params_.tpdo1, true) ||
      !write_mapping(kTpdoCommBase + 1, kTpdoMapBase + 1, kTpdo2Base + n, params_.tpdo2, true) ||
      !sdo_write(kModesOfOperation, 0, static_cast<std::uint8_t>(kProfilePositionMode), 1) ||
      !sdo_read(kModesOfOperationDisplay, 0, mode))
    return hal::CallbackReturn::kFailure;
  if (static_cast<std::int8_t>(mode & 0xFF) != kProfilePositionMode) {
    last_error_ = bus_->spec() + ": node " + std::to_string(n) + " did not enter profile position mode (0x6061 = " +
                  std::to_string(static_cast<std::int8_t>(mode & 0xFF)) + ")";
    return hal::CallbackReturn::kFailure;
  }
  std::uint32_t position = 0;
  if (!sdo_read(kPositionActual, 0, position)) return hal::CallbackReturn::kFailure;
  position_counts_ = static_cast<std::int32_t>(position);
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn GripperDriver::on_activate() {
  const std::uint8_t n = params_.node;
  if (!send(encode_nmt(NmtCommand::kStart, n))) return hal::CallbackReturn::kFailure;
  if (!await([&] { return nmt_state_ == static_cast<std::uint8_t>(NmtState::kOperational) && have_status_; },
             params_.heartbeat_timeout_ms + params_.state_timeout_ms)) {
    last_error_ = bus_->spec() + ": node " + std::to_string(n) + " did not become operational (NMT state " +
                  nmt_state_name(nmt_state_) + (have_status_ ? "" : ", no TPDO") + ")";
    return hal::CallbackReturn::kFailure;
  }
  // Hold where the fingers are: the first enabled set-point must not move them.
  target_counts_ = position_counts_;
  max_torque_permille_ = 300;
  profile_velocity_counts_ = static_cast<std::uint32_t>(20.0 * params_.counts_per_mm);
  for (int step = 0; step < 6 && drive_state() != DriveState::kOperationEnabled; ++step) {
    const DriveState before = drive_state();
    controlword_ = controlword_towards_enabled(before);
    send_rpdos(true);
    if (before == DriveState::kFault) {  // the reset is a rising edge of bit 7
      controlword_ = kCwDisableVoltage;
      send_rpdos(false);
    }
    if (!await([&] { return drive_state() != before; }, params_.state_timeout_ms)) {
      last_error_ = bus_->spec() + ": node " + std::to_string(n) + " stayed in " + to_string(before) +
                    (emcy_code_ ? " (EMCY " + std::to_string(emcy_code_) + ")" : std::string());
      return hal::CallbackReturn::kFailure;
    }
  }
  if (drive_state() != DriveState::kOperationEnabled) {
    last_error_ = bus_->spec() + ": node " + std::to_string(n) + " did not reach operation enabled (" +
                  to_string(drive_state()) + ")";
    return hal::CallbackReturn::kFailure;
  }
  controlword_ = kCwEnableOperation;
  last_heartbeat_ns_ = clock_.now_ns();
  heartbeat_lost_ = false;
  state_ = hal::GripperState{};
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn GripperDriver::on_deactivate() {
  controlword_ = kCwShutdown;
  send_rpdos(false);
  (void)send(encode_nmt(NmtCommand::kStop, params_.node));
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn GripperDriver::on_cleanup() {
  bus_.reset();
  return hal::CallbackReturn::kSuccess;
}

std::int64_t GripperDriver::value_of(std::uint16_t index) const noexcept {
  switch (index) {
    case kControlword: return controlword_;
    case kTargetPosition: return target_counts_;
    case kMaxTorque: return max_torque_permille_;
    case kProfileVelocity: return profile_velocity_counts_;
    case kModesOfOperation: return kProfilePositionMode;
    default: return 0;
  }
}

void GripperDriver::store(std::uint16_t index, std::int64_t v) noexcept {
  switch (index) {
    case kStatusword: statusword_ = static_cast<std::uint16_t>(v); have_status_ = true; break;
    case kPositionActual: position_counts_ = static_cast<std::int32_t>(v); break;
    case kVelocityActual: velocity_counts_ = static_cast<std::int32_t>(v); break;
    case kTorqueActual: torque_permille_ = static_cast<std::int16_t>(v); break;
    default: break;
  }
}

void GripperDriver::send_rpdos(bool also_rpdo2) noexcept {
  const PdoMapping* maps[2] = {&params_.rpdo2, &params_.rpdo1};  // limits before the set-point
  const std::uint32_t ids[2] = {kRpdo2Base + params_.node, kRpdo1Base + params_.node};
  for (int k = also_rpdo2 ? 0 : 1; k < 2; ++k) {
    const PdoMapping& m = *maps[k];
    if (m.count == 0) continue;
    std::array<std::int64_t, 8> values{};
    for (std::uint8_t i = 0; i < m.count; ++i) values[i] = value_of(m.objects[i].index);
    can::CanFrame f;
    f.id = ids[k];
    pack_pdo(m, values, f);
    (void)send(f);
  }
  last_rpdo_ns_ = clock_.now_ns();
}

void GripperDriver::handle(const can::CanFrame& f) noexcept {
  const std::uint8_t n = params_.node;
  if (f.error) return;
  std::uint8_t hb = 0;
  if (decode_heartbeat(f, n, hb) == DecodeResult::kOk) {
    nmt_state_ = hb;
    last_heartbeat_ns_ = clock_.now_ns();
    ++counters_.heartbeats;
    if (heartbeat_lost_) {
      heartbeat_lost_ = false;
      ++counters_.heartbeats_resumed;
    }
    return;
  }
  Emcy e;
  if (decode_emcy(f, n, e) == DecodeResult::kOk) {
    ++counters_.emcy;
    emcy_code_ = e.error_code;
    return;
  }
  const PdoMapping* m = f.id == kTpdo1Base + n ? &params_.tpdo1 : f.id == kTpdo2Base + n ? &params_.tpdo2 : nullptr;
  if (m == nullptr) return;
  std::array<std::int64_t, 8> values{};
  if (unpack_pdo(*m, f, values) != DecodeResult::kOk) {
    ++counters_.bad_pdos;
    return;
  }
  for (std::uint8_t i = 0; i < m->count; ++i) store(m->objects[i].index, values[i]);
  ++counters_.tpdos;
  if (f.id == kTpdo1Base + n) {
    ++state_.header.sequence;
    state_.header.stamp_ns = clock_.now_ns();
  }
}

void GripperDriver::drain() noexcept {
  can::CanFrame frames[32];
  for (std::size_t taken = 0;;) {
    if (taken >= kMaxFramesPerRead) {
      ++counters_.drains_cut_short;  // the rest waits for the next cycle
      break;
    }
    const std::size_t count = bus_->receive(frames);
    taken += count;
    for (std::size_t i = 0; i < count; ++i) handle(frames[i]);
    if (count < std::size(frames)) break;
  }
}

hal::ReturnType GripperDriver::read(const hal::CycleInfo&, hal::GripperState& out) noexcept {
  if (!is_active() || !bus_) return hal::ReturnType::kError;
  drain();
  const std::int64_t now = clock_.now_ns();
  if (!heartbeat_lost_ && now - last_heartbeat_ns_ > static_cast<std::int64_t>(params_.heartbeat_timeout_ms * 1e6)) {
    heartbeat_lost_ = true;
    ++counters_.heartbeat_timeouts;
  }
  const double mm_per_count = 1.0 / params_.counts_per_mm;
  state_.width_m = position_counts_ * mm_per_count * 1e-3;
  state_.force_n = std::abs(static_cast<double>(torque_permille_)) * 1e-3 * params_.rated_force_n;
  const DriveState ds = drive_state();
  const bool target_reached = (statusword_ & kSwTargetReached) != 0;
  const double short_mm = (position_counts_ - target_counts_) * mm_per_count;  // > 0: stopped before closing fully
  const bool stopped = std::abs(velocity_counts_ * mm_per_count) < params_.stall_speed_mm_s;
  stall_samples_ = stopped ? stall_samples_ + 1 : 0;
  const bool at_limit = max_torque_permille_ == 0 ||
                        std::abs(static_cast<int>(torque_permille_)) >= static_cast<int>(0.9 * max_torque_permille_);
  state_.grip_detected = ds == DriveState::kOperationEnabled && stall_samples_ >= 3 &&
                         short_mm > params_.grip_tolerance_mm && at_limit;
  state_.busy = ds == DriveState::kOperationEnabled && !target_reached && !state_.grip_detected;
  state_.device_error_code = emcy_code_;
  state_.fault_cause = hal::GripperFault::kNone;
  if (bus_->state() == can::BusState::kBusOff) state_.fault_cause = hal::GripperFault::kBusOff;
  else if (heartbeat_lost_) state_.fault_cause = hal::GripperFault::kHeartbeatLost;
  else if (nmt_state_ != static_cast<std::uint8_t>(NmtState::kOperational)) state_.fault_cause = hal::GripperFault::kUnexpectedNmtState;
  else if (ds == DriveState::kFault || ds == DriveState::kFaultReactionActive || ds != DriveState::kOperationEnabled)
    state_.fault_cause = hal::GripperFault::kDeviceFault;
  state_.fault = state_.fault_cause != hal::GripperFault::kNone;
  // Finish the set-point handshake: the drive took the target, lower bit 4 again.
  if (set_point_pending_ && (statusword_ & kSwSetPointAcknowledge)) {
    set_point_pending_ = false;
    controlword_ = kCwEnableOperation;
    send_rpdos(false);
  }
  out = state_;
  return state_.fault ? hal::ReturnType::kError : hal::ReturnType::kOk;
}

hal::ReturnType GripperDriver::write(const hal::CycleInfo&, const hal::GripperCommand& c) noexcept {
  if (!is_active() || !bus_) return hal::ReturnType::kError;
  if (!c.keep_current && (!std::isfinite(c.width_m) || !std::isfinite(c.force_n) || !std::isfinite(c.speed_mps) || c.width_m < 0.0 ||
      c.width_m * 1e3 > params_.max_width_mm + 1e-9 || c.force_n < 0.0 || c.force_n > params_.rated_force_n ||
      c.speed_mps <= 0.0)) {
    ++counters_.rejected_commands;
    return hal::ReturnType::kError;
  }
  // keep_current: the drive's own set-point stays (the fields are not read).
  const auto target = c.keep_current ? target_counts_ : static_cast<std::int32_t>(std::lround(c.width_m * 1e3 * params_.counts_per_mm));
  const auto torque = c.keep_current ? max_torque_permille_
                                     : static_cast<std::uint16_t>(std::lround(c.force_n / params_.rated_force_n * 1000.0));
  const auto velocity = c.keep_current ? profile_velocity_counts_
                                       : static_cast<std::uint32_t>(std::lround(c.speed_mps * 1e3 * params_.counts_per_mm));
  const std::int64_t now = clock_.now_ns();
  const bool changed = target != target_counts_ || torque != max_torque_permille_ || velocity != profile_velocity_counts_;
  if (changed && !set_point_pending_) {
    target_counts_ = target;
    max_torque_permille_ = torque;
    profile_velocity_counts_ = velocity;
    controlword_ = kCwEnableOperation | kCwNewSetPoint | kCwChangeImmediately;
    set_point_pending_ = true;
    stall_samples_ = 0;
    ++counters_.set_points;
    send_rpdos(true);
  } else if (now - last_rpdo_ns_ > static_cast<std::int64_t>(params_.rpdo_refresh_ms * 1e6)) {
    send_rpdos(false);
  }
  if (params_.sync_period_ms > 0.0 && now - last_sync_ns_ >= static_cast<std::int64_t>(params_.sync_period_ms * 1e6)) {
    (void)send(encode_sync());
    last_sync_ns_ = now;
  }
  return hal::ReturnType::kOk;
}

}  // namespace platehand::drivers::canopen
