#pragma once
// The device side of a CANopen CiA 402 gripper drive on a CAN bus, backed by the
// simulated fingers of R2 (SimCell's gripper, which stall on the plate). It emulates
// NMT, the heartbeat producer, an expedited SDO server over its object dictionary, PDO
// mapping, the CiA 402 state machine and profile position mode with the new-set-point
// handshake. Protocol: drivers/canopen_gripper/canopen_protocol.hpp. poll() is RT-safe.
// Event-driven TPDOs (type 254/255) go out on their event timer and whenever their
// values change, and a heartbeat goes out at once on an NMT state change, as many
// drives do; so the drive answers bring-up promptly even while simulated time stands.
#include <memory>

#include "drivers/can/can_bus.hpp"
#include "drivers/canopen_gripper/canopen_codec.hpp"
#include "drivers/sim/world/sim_cell.hpp"

namespace platehand::drivers::sim {

struct SimCia402Params {
  std::uint8_t node = 1;
  double counts_per_mm = 100.0;
  double rated_force_n = 140.0;
  std::uint32_t device_type = 0x00020192;  // CiA 402, servo drive
  double target_window_mm = 0.5;           // target reached within this
};

struct SimCia402Counters {
  std::uint64_t sdo_requests = 0, sdo_aborts = 0, rpdos = 0, tpdos_sent = 0, heartbeats_sent = 0, nmt = 0, bad_frames = 0;
};

class SimCia402Drive {
 public:
  SimCia402Drive(SimCell& cell, std::unique_ptr<can::CanBus> bus, const SimCia402Params& params);
  void poll(std::int64_t now_ns) noexcept;  // RT

  // Fault scripting: raise a drive fault with this EMCY/0x603F code; stop all traffic.
  void inject_fault(std::uint16_t error_code) noexcept;
  void set_silent(bool silent) noexcept { silent_ = silent; }
  // A drive that resets itself (brown-out, watchdog): boot-up again, default PDOs.
  void inject_reset() noexcept {
    reset_communication();
    state_ = canopen::DriveState::kSwitchOnDisabled;
  }
  canopen::DriveState drive_state() const noexcept { return state_; }
  std::uint8_t nmt_state() const noexcept { return static_cast<std::uint8_t>(nmt_); }
  const SimCia402Counters& counters() const noexcept { return counters_; }
  can::CanBus& bus() noexcept { return *bus_; }

 private:
  struct Pdo {
    std::uint32_t cob_id = 0;  // bit 31: not valid
    std::uint8_t transmission_type = 255;
    std::uint16_t event_timer_ms = 0;
    canopen::PdoMapping mapping;
    std::int64_t last_sent_ns = 0;
    can::CanFrame last_sent;  // event-driven TPDOs also go out when their values change
    bool sent_once = false;
  };
  void reset_communication() noexcept;
  void handle(const can::CanFrame& f, std::int64_t now_ns) noexcept;
  void handle_sdo(const canopen::SdoRequest& r) noexcept;
  std::uint32_t sdo_read(std::uint16_t index, std::uint8_t sub, std::uint32_t& abort) noexcept;
  std::uint32_t sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) noexcept;
  void apply_controlword(std::uint16_t cw) noexcept;
  std::int64_t object_value(std::uint16_t index) const noexcept;
  void set_object(std::uint16_t index, std::int64_t value) noexcept;
  void send_tpdo(Pdo& p, std::int64_t now_ns, bool only_if_changed) noexcept;
  void set_nmt(canopen::NmtState state) noexcept;
  void update_fingers(std::int64_t now_ns) noexcept;
  std::uint16_t statusword() const noexcept;

  SimCell& cell_;
  std::unique_ptr<can::CanBus> bus_;
  SimCia402Params params_;
  canopen::NmtState nmt_ = canopen::NmtState::kBootUp;
  bool boot_sent_ = false;
  bool silent_ = false;
  canopen::DriveState state_ = canopen::DriveState::kSwitchOnDisabled;
  std::uint16_t heartbeat_ms_ = 0;
  std::int64_t last_heartbeat_ns_ = 0;
  Pdo rpdo_[2], tpdo_[2];
  // Object dictionary values.
  std::uint16_t controlword_ = 0;
  std::int8_t mode_ = 0;
  std::int32_t target_ = 0;
  std::uint16_t max_torque_ = 1000;
  std::uint32_t profile_velocity_ = 2000;
  std::uint16_t error_code_ = 0;
  std::int32_t position_ = 0;
  std::int32_t velocity_ = 0;
  std::int16_t torque_ = 0;
  bool set_point_ack_ = false;
  bool have_set_point_ = false;
  std::int32_t active_target_ = 0;
  bool gripping_ = false;
  std::int64_t last_update_ns_ = -1;
  SimCia402Counters counters_;
};

}  // namespace platehand::drivers::sim
