#pragma once
// The device side of an OnRobot gripper: a simulated Compute Box serving one tool (unit
// id 65) over Modbus TCP with libmodbus, backed by the cell's fingers: the RG2 on R2
// (which stall on the plate) or the 2FG7 on R1 (which hold the probe tool's block).
// Register maps: drivers/onrobot/onrobot_protocol.hpp.
//
// A server thread answers requests from its register mapping; poll(), called by the
// thread that owns the cell, latches a newly written command into the cell, advances
// the fingers and refreshes the status registers. The two meet under a mutex that
// poll() only ever try-locks, so the owner never waits (it skips a refresh instead).
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/onrobot/onrobot_codec.hpp"
#include "drivers/sim/world/sim_cell.hpp"

typedef struct _modbus modbus_t;
typedef struct _modbus_mapping_t modbus_mapping_t;

namespace platehand::drivers::sim {

enum class OnRobotFingers : std::uint8_t { kR2PlateGripper, kR1ToolGripper };

struct SimOnRobotParams {
  onrobot::Model model = onrobot::Model::kRg2;
  OnRobotFingers fingers = OnRobotFingers::kR2PlateGripper;
  std::string bind_address = "127.0.0.1";
  int port = 0;  // 0: the OS picks (bound_port() says which)
  int unit_id = onrobot::kDefaultUnitId;
};

class SimOnRobotComputeBox {
 public:
  SimOnRobotComputeBox(SimCell& cell, const SimOnRobotParams& params);  // listens; throws on failure
  ~SimOnRobotComputeBox();
  SimOnRobotComputeBox(const SimOnRobotComputeBox&) = delete;
  SimOnRobotComputeBox& operator=(const SimOnRobotComputeBox&) = delete;

  void poll(std::int64_t now_ns) noexcept;  // the cell's owner, each cycle
  int bound_port() const noexcept { return bound_port_; }

  // Faults (tests, HIL): answer nothing for `ms` (the client's requests time out);
  // raise RG2 safety bits (2..6); close the client's connection once.
  void stall_for_ms(int ms) noexcept { stall_until_ms_.store(now_ms() + ms); }
  void set_safety_bits(std::uint16_t bits) noexcept { safety_bits_.store(bits); }
  void drop_connection() noexcept { drop_.store(true); }

  std::uint64_t requests() const noexcept { return requests_.load(); }
  std::uint64_t commands() const noexcept { return commands_.load(); }

 private:
  static std::int64_t now_ms() noexcept;
  void serve();
  void write_status(onrobot::DeviceStatus status) noexcept;  // with the mutex held (or before the server runs)
  SimCell& cell_;
  SimOnRobotParams params_;
  modbus_t* ctx_ = nullptr;
  modbus_mapping_t* map_ = nullptr;
  int listen_fd_ = -1;
  int bound_port_ = 0;
  std::mutex mutex_;             // guards map_ and the pending command
  bool command_pending_ = false;
  hal::GripperCommand pending_;
  std::thread server_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> stall_until_ms_{0};
  std::atomic<std::uint16_t> safety_bits_{0};
  std::atomic<bool> drop_{false};
  std::atomic<std::uint64_t> requests_{0}, commands_{0};
};

}  // namespace platehand::drivers::sim
