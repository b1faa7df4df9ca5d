#pragma once
// hal::GripperInterface over a CiA 402 drive (profile position mode) on CANopen.
//   configure (non-RT): open the bus, NMT reset communication (wait for the boot-up
//                       message), pre-operational, check the 402 profile (0x1000),
//                       set the heartbeat (0x1017), write the PDO mappings, select profile
//                       position mode (0x6060) and check its display (0x6061).
//   activate  (non-RT): NMT start, then shutdown -> switch on -> enable operation through
//                       RPDO1, holding the current position.
//   read      (RT):     TPDOs, heartbeat and EMCY; faults with their cause. A heartbeat
//                       timeout is a fault until the heartbeat resumes (CiA 301's
//                       "resumed" event): the drive's NMT state and statusword, checked
//                       every cycle, still catch a drive that rebooted or faulted meanwhile.
//   write     (RT):     width -> target position, force -> max torque, speed -> profile
//                       velocity, with the new-set-point handshake (bit 4 / bit 12).
//   deactivate(non-RT): shutdown (the drive stops powering the fingers), NMT stop.
#include <functional>
#include <memory>
#include <string>

#include "drivers/can/can_bus.hpp"
#include "drivers/canopen_gripper/canopen_codec.hpp"
#include "drivers/canopen_gripper/gripper_params.hpp"
#include "hal/gripper.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::canopen {

struct GripperCounters {
  std::uint64_t tpdos = 0;
  std::uint64_t bad_pdos = 0;            // wrong DLC for the mapping
  std::uint64_t heartbeats = 0;
  std::uint64_t heartbeat_timeouts = 0;
  std::uint64_t heartbeats_resumed = 0;  // a heartbeat after a timeout: the loss is cleared
  std::uint64_t emcy = 0;
  std::uint64_t rejected_commands = 0;
  std::uint64_t send_failures = 0;
  std::uint64_t set_points = 0;
  // Cycles whose drain stopped at kMaxFramesPerRead with frames still queued (they wait
  // for the next cycle), so one cycle's work stays bounded.
  std::uint64_t drains_cut_short = 0;
};

// The most frames one RT read() takes from the bus.
inline constexpr std::size_t kMaxFramesPerRead = 128;

class GripperDriver final : public hal::GripperInterface {
 public:
  GripperDriver(const GripperParams& params, const rt::Clock& clock);
  ~GripperDriver() override;

  [[nodiscard]] hal::ReturnType read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept override;
  [[nodiscard]] hal::ReturnType write(const hal::CycleInfo& cycle, const hal::GripperCommand& command) noexcept override;

  void set_bring_up_pump(std::function<void()> pump) { pump_ = std::move(pump); }
  std::string last_error() const override { return last_error_; }
  const GripperCounters& counters() const noexcept { return counters_; }
  DriveState drive_state() const noexcept { return decode_drive_state(statusword_); }
  std::uint8_t nmt_state() const noexcept { return nmt_state_; }
  const can::CanBus* bus() const noexcept { return bus_.get(); }
  const GripperParams& params() const noexcept { return params_; }

 private:
  hal::CallbackReturn on_configure() override;
  hal::CallbackReturn on_activate() override;
  hal::CallbackReturn on_deactivate() override;
  hal::CallbackReturn on_cleanup() override;

  // Non-RT helpers for bring-up.
  bool sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size);
  bool sdo_read(std::uint16_t index, std::uint8_t sub, std::uint32_t& value);
  bool sdo_transfer(const SdoRequest& request, SdoResponse& response);
  bool write_mapping(std::uint16_t comm_index, std::uint16_t map_index, std::uint32_t cob_id, const PdoMapping& m,
                     bool is_tpdo);
  bool await(const std::function<bool()>& done, double timeout_ms);
  // RT helpers.
  void drain() noexcept;
  void handle(const can::CanFrame& f) noexcept;
  void send_rpdos(bool also_rpdo2) noexcept;
  std::int64_t value_of(std::uint16_t index) const noexcept;
  void store(std::uint16_t index, std::int64_t value) noexcept;
  bool send(const can::CanFrame& f) noexcept;

  GripperParams params_;
  const rt::Clock& clock_;
  std::unique_ptr<can::CanBus> bus_;
  std::function<void()> pump_;
  std::string last_error_;
  GripperCounters counters_;
  // Process image.
  std::uint16_t controlword_ = 0;
  std::int32_t target_counts_ = 0;
  std::uint16_t max_torque_permille_ = 0;
  std::uint32_t profile_velocity_counts_ = 0;
  std::uint16_t statusword_ = 0;
  std::int32_t position_counts_ = 0;
  std::int32_t velocity_counts_ = 0;
  std::int16_t torque_permille_ = 0;
  std::uint8_t nmt_state_ = 0xFF;
  bool have_status_ = false;
  std::uint16_t emcy_code_ = 0;
  // Timing.
  std::int64_t last_heartbeat_ns_ = 0;
  std::int64_t last_rpdo_ns_ = 0;
  std::int64_t last_sync_ns_ = 0;
  bool set_point_pending_ = false;   // bit 4 raised, waiting for bit 12
  bool heartbeat_lost_ = false;
  int stall_samples_ = 0;
  hal::GripperState state_;
};

}  // namespace platehand::drivers::canopen
