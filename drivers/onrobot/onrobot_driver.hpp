#pragma once
// hal::GripperInterface over an OnRobot RG2 or 2FG7 behind the Compute Box (Modbus TCP,
// libmodbus).
//   configure  (non-RT): connect, read the status block once (the tool answers, its
//                        stroke for the 2FG7).
//   activate   (non-RT): start the I/O thread.
//   read       (RT):     the newest status from the I/O thread, with its fault and cause.
//   write      (RT):     check the command, hand it to the I/O thread.
//   deactivate (non-RT): stop the I/O thread (the gripper keeps its last target).
// Modbus is request-response and blocking, so it never runs on the RT thread: the I/O
// thread polls the status block every poll_period_ms and writes the command registers
// when the command changes (writing the control register starts a motion, so a repeated
// command is not sent again). A lost connection, a timeout and a Modbus exception are
// gripper faults with their cause, and the thread reconnects on its own.
#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "drivers/onrobot/onrobot_codec.hpp"
#include "drivers/onrobot/onrobot_params.hpp"
#include "hal/gripper.hpp"
#include "rt/clock.hpp"
#include "rt/handoff.hpp"

typedef struct _modbus modbus_t;

namespace platehand::drivers::onrobot {

struct OnRobotCounters {  // written by the I/O thread, relaxed
  std::atomic<std::uint64_t> status_reads{0};
  std::atomic<std::uint64_t> commands_written{0};
  std::atomic<std::uint64_t> timeouts{0};
  std::atomic<std::uint64_t> exceptions{0};     // Modbus exception replies
  std::atomic<std::uint64_t> disconnects{0};
  std::atomic<std::uint64_t> bad_status{0};     // a status block that cannot be (decode_status refused it)
  std::uint64_t rejected_commands = 0;          // RT
};

class OnRobotGripperDriver final : public hal::GripperInterface {
 public:
  OnRobotGripperDriver(const OnRobotParams& params, const rt::Clock& clock);
  ~OnRobotGripperDriver() override;

  [[nodiscard]] hal::ReturnType read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept override;  // RT
  [[nodiscard]] hal::ReturnType write(const hal::CycleInfo& cycle, const hal::GripperCommand& command) noexcept override;  // RT

  const OnRobotCounters& counters() const noexcept { return counters_; }
  std::string last_error() const override { return last_error_; }
  const OnRobotParams& params() const noexcept { return params_; }

 private:
  struct Sample {
    std::uint64_t sequence = 0;
    std::int64_t stamp_ns = 0;      // of the last good status read
    DeviceStatus status;
    hal::GripperFault fault = hal::GripperFault::kNone;
    std::uint16_t code = 0;
  };
  struct Command {
    std::uint64_t sequence = 0;
    hal::GripperCommand command;
  };
  hal::CallbackReturn on_configure() override;
  hal::CallbackReturn on_activate() override;
  hal::CallbackReturn on_deactivate() override;
  hal::CallbackReturn on_cleanup() override;
  hal::CallbackReturn on_error() override;
  bool connect(std::string& why);
  void disconnect() noexcept;
  // One status read; false and the fault when it failed.
  bool read_status(DeviceStatus& out, hal::GripperFault& fault, std::uint16_t& code);
  hal::GripperFault classify(int error, std::uint16_t& code) noexcept;
  void io_main();
  void stop_io();

  OnRobotParams params_;
  const rt::Clock& clock_;
  modbus_t* ctx_ = nullptr;
  bool connected_ = false;
  double max_width_m_ = 0.110;
  std::thread io_;
  std::atomic<bool> io_stop_{false};
  rt::SampleBuffer<Sample> samples_;
  rt::StateBuffer<Command> commands_;
  OnRobotCounters counters_;
  std::string last_error_;
  // RT side.
  Sample latest_;
  Command pending_;
};

}  // namespace platehand::drivers::onrobot
