#include "drivers/sim/in_process/in_process_world.hpp"

#include <stdexcept>

#include "drivers/can/can_bus.hpp"
#include "drivers/driver_entry.hpp"
#include "drivers/sim/device_ends/cia402_drive.hpp"
#include "drivers/sim/device_ends/egm_robot.hpp"
#include "drivers/sim/device_ends/mir_device.hpp"
#include "drivers/sim/device_ends/onrobot_device.hpp"
#include "drivers/sim/device_ends/rft_device.hpp"
#include "drivers/sim/in_process/sim_lab_drivers.hpp"

namespace platehand::drivers::sim {

namespace {

// An end polled by the world's thread when there is one, else by its wrapper.
class PeerBase : public SimPeer {
 public:
  explicit PeerBase(SimDeviceThread* thread) : threaded_(thread != nullptr) {}
  bool polled_by_world() const noexcept override { return threaded_; }

 protected:
  void attach(SimDeviceThread* thread) {
    if (thread) thread->add([this](std::int64_t now) { poll(now); });
  }

 private:
  bool threaded_;
};

// ABB's controller: advances the world's arm to the cycle, then streams it.
class EgmControllerPeer final : public PeerBase {
 public:
  EgmControllerPeer(SimCell& cell, ArmId arm, int sensor_port, SimDeviceThread* thread)
      : PeerBase(thread), cell_(cell), arm_(arm) {
    SimEgmRobotParams p;
    p.sensor_port = sensor_port;
    p.seed = cell.params().seed;
    robot_ = std::make_unique<SimEgmRobot>(cell, arm, p);
    attach(thread);
  }
  void poll(std::int64_t now_ns) noexcept override {
    cell_.advance_arm(arm_, now_ns);
    // The simulated controller's protobuf allocates: this is the world's work, not the
    // controller's, and only with peer: sim. A failing socket shows as a stale stream.
    try {
      robot_->poll(now_ns);
    } catch (...) {
    }
  }
  nlohmann::json counters() const override {
    // What the controller side saw: EgmRobot sent to its EgmSensor answer, by kernel stamps.
    return {{"round_trip_us", latency_us(robot_->round_trip())},
            {"controller_comm_timeouts", robot_->counters().comm_timeouts}};
  }
  SimEgmRobot& robot() noexcept { return *robot_; }

 private:
  SimCell& cell_;
  ArmId arm_;
  std::unique_ptr<SimEgmRobot> robot_;
};

class OnRobotBoxPeer final : public PeerBase {
 public:
  OnRobotBoxPeer(SimCell& cell, const SimOnRobotParams& params, SimDeviceThread* thread)
      : PeerBase(thread), box_(std::make_unique<SimOnRobotComputeBox>(cell, params)) {
    attach(thread);
  }
  void poll(std::int64_t now_ns) noexcept override { box_->poll(now_ns); }
  int port() const noexcept override { return box_->bound_port(); }
  SimOnRobotComputeBox& box() noexcept { return *box_; }

 private:
  std::unique_ptr<SimOnRobotComputeBox> box_;
};

template <typename Device>
class BusPeer final : public PeerBase {
 public:
  BusPeer(std::unique_ptr<Device> device, SimDeviceThread* thread) : PeerBase(thread), device_(std::move(device)) { attach(thread); }
  void poll(std::int64_t now_ns) noexcept override { device_->poll(now_ns); }

 private:
  std::unique_ptr<Device> device_;
};

// The MiR runs on the caller's thread (the executor's), never the world's.
class MirPeer final : public SimPeer {
 public:
  MirPeer(hal::MobileBaseInterface& base, const std::vector<config::StationConfig>& stations, const SimMirParams& params)
      : mir_(std::make_unique<SimMir>(base, stations, params)) {}
  void poll(std::int64_t) noexcept override {
    try {
      mir_->poll();
    } catch (...) {  // its state is under a mutex; a failure shows as a failed request on the driver
    }
  }
  bool polled_by_world() const noexcept override { return false; }
  int port() const noexcept override { return mir_->bound_port(); }
  SimMir& robot() noexcept { return *mir_; }

 private:
  std::unique_ptr<SimMir> mir_;
};

std::unique_ptr<can::CanBus> open_bus(const std::string& spec) {
  try {
    return can::open_can_bus(spec);
  } catch (const can::BusError& e) {
    throw std::runtime_error(e.what());
  }
}

}  // namespace

ArmId arm_of(config::DriverDevice device) {
  if (device == config::DriverDevice::kR1) return ArmId::kR1;
  if (device == config::DriverDevice::kR2) return ArmId::kR2;
  throw std::logic_error(std::string(config::to_string(device)) + " is not an arm");
}

InProcessWorld::InProcessWorld(SimCell& cell, SimWorld* world, SimDeviceThread* thread)
    : cell_(cell), world_(world), thread_(thread) {}

InProcessWorld::~InProcessWorld() = default;

SimWorld& InProcessWorld::world(const std::string& label) {
  if (world_ == nullptr) throw std::logic_error(label + ": needs the simulated lab, and this session has only the cell");
  return *world_;
}

std::unique_ptr<SimPeer> InProcessWorld::egm_controller(config::DriverDevice device, int sensor_port) {
  auto peer = std::make_unique<EgmControllerPeer>(cell_, arm_of(device), sensor_port, thread_);
  if (device == config::DriverDevice::kR1) {
    EgmControllerPeer* raw = peer.get();
    faults_.drop_r1_egm_until = [raw](std::int64_t until_ns) { raw->robot().drop_until(until_ns); };
  }
  return peer;
}

std::unique_ptr<SimPeer> InProcessWorld::onrobot_box(config::DriverDevice device, const onrobot::OnRobotParams& params) {
  SimOnRobotParams box;
  box.model = params.model;
  box.fingers = device == config::DriverDevice::kR1Gripper ? OnRobotFingers::kR1ToolGripper : OnRobotFingers::kR2PlateGripper;
  box.unit_id = params.unit_id;
  auto peer = std::make_unique<OnRobotBoxPeer>(cell_, box, thread_);
  if (device == config::DriverDevice::kR2Gripper) {
    OnRobotBoxPeer* raw = peer.get();
    faults_.stall_r2_gripper_ms = [raw](int ms) { raw->box().stall_for_ms(ms); };
  }
  return peer;
}

std::unique_ptr<SimPeer> InProcessWorld::rft_sensor(const robotous_rft::RftParams& params) {
  SimRftDeviceParams device;
  device.ids = params.ids;
  device.scale = params.scale;
  return std::make_unique<BusPeer<SimRftDevice>>(std::make_unique<SimRftDevice>(cell_, ArmId::kR1, open_bus(params.bus), device),
                                                 thread_);
}

std::unique_ptr<SimPeer> InProcessWorld::cia402_gripper(const canopen::GripperParams& params) {
  SimCia402Params device;
  device.node = params.node;
  device.counts_per_mm = params.counts_per_mm;
  device.rated_force_n = params.rated_force_n;
  return std::make_unique<BusPeer<SimCia402Drive>>(std::make_unique<SimCia402Drive>(cell_, open_bus(params.bus), device), thread_);
}

std::unique_ptr<SimPeer> InProcessWorld::mir_robot(const mir::MirParams& params, const std::vector<config::StationConfig>& stations) {
  if (!mir_base_) {
    mir_base_ = std::make_unique<SimMobileBase>(world("base (mir, peer: sim)"));
    if (mir_base_->configure() != hal::CallbackReturn::kSuccess || mir_base_->activate() != hal::CallbackReturn::kSuccess)
      throw std::runtime_error("the simulated base under the MiR refused to activate");
  }
  SimMirParams robot;
  robot.user = params.user;
  robot.password = params.password;
  auto peer = std::make_unique<MirPeer>(*mir_base_, stations, robot);
  MirPeer* raw = peer.get();
  faults_.abort_next_base_mission = [raw] { raw->robot().abort_next_mission(); };
  return peer;
}

}  // namespace platehand::drivers::sim
