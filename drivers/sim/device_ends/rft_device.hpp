#pragma once
// The device side of a Robotous RFT on a CAN bus, answering from the simulated world:
// the probe's contact force at R1's wrist (SimCell::sample_force_torque), plus a
// mounting preload that drifts, the sensor's int16 quantisation, its optional low-pass
// filter and per-axis overload. Protocol: drivers/robotous_rft/rft_protocol.hpp.
// poll() is RT-safe: call it once per cycle with the world's time.
#include <array>
#include <memory>
#include <random>
#include <string>

#include "drivers/can/can_bus.hpp"
#include "drivers/robotous_rft/rft_codec.hpp"
#include "drivers/sim/world/sim_cell.hpp"

namespace platehand::drivers::sim {

struct SimRftDeviceParams {
  robotous_rft::RftIds ids;
  robotous_rft::RftScale scale;
  std::string product_name = "RFT80-6A01-SIM";
  std::string serial_number = "SIM-000001";
  std::string firmware_version = "SIM 1.0";
  // A mounted sensor reads its tool's weight and preload before any contact (assumed
  // figures of a 30 mm probe on a 2FG7; the bias command removes them).
  Eigen::Vector3d preload_n = Eigen::Vector3d(0.6, -0.4, 1.1);
  // Thermal drift of that offset, per axis: 0.72 N an hour (assumed, about 0.5 % of a
  // 150 N range); the touch routine re-biases before every touch.
  double drift_n_per_s = 0.0002;
  std::array<double, 6> range = {150, 150, 200, 5, 5, 5};  // N and N m: beyond is an overload
};

struct SimRftDeviceCounters {
  std::uint64_t commands = 0;
  std::uint64_t bad_commands = 0;   // wrong DLC or unknown command byte
  std::uint64_t samples_sent = 0;
  std::uint64_t send_failures = 0;
};

class SimRftDevice {
 public:
  SimRftDevice(SimCell& cell, ArmId arm, std::unique_ptr<can::CanBus> bus, const SimRftDeviceParams& params);
  void poll(std::int64_t now_ns) noexcept;  // RT

  // Fault scripting (tests, HIL): stop answering and streaming; drop every second frame.
  void set_silent(bool silent) noexcept { silent_ = silent; }
  void set_drop_second_frames(bool drop) noexcept { drop_second_ = drop; }
  bool streaming() const noexcept { return streaming_; }
  int output_rate_hz() const noexcept;
  const SimRftDeviceCounters& counters() const noexcept { return counters_; }
  can::CanBus& bus() noexcept { return *bus_; }

 private:
  void handle_command(const can::CanFrame& f, std::int64_t now_ns) noexcept;
  void send_reply(const std::array<std::uint8_t, robotous_rft::kReplyBytes>& bytes) noexcept;
  void send_text(robotous_rft::Command echo, const std::string& text) noexcept;
  void send_sample(robotous_rft::Command echo, std::int64_t now_ns) noexcept;
  hal::Vector6d reading(std::int64_t now_ns) noexcept;

  SimCell& cell_;
  ArmId arm_;
  std::unique_ptr<can::CanBus> bus_;
  SimRftDeviceParams params_;
  bool streaming_ = false;
  bool silent_ = false;
  bool drop_second_ = false;
  std::uint8_t rate_code_ = 0;
  std::uint8_t filter_code_ = 0;
  hal::Vector6d bias_ = hal::Vector6d::Zero();
  hal::Vector6d filtered_ = hal::Vector6d::Zero();
  bool have_filtered_ = false;
  std::array<std::uint8_t, 6> overload_counts_{};
  std::int64_t next_sample_ns_ = 0;
  std::int64_t start_ns_ = -1;
  SimRftDeviceCounters counters_;
};

}  // namespace platehand::drivers::sim
