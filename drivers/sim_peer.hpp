#pragma once
// `peer: sim`: a real driver talks its real wire (UDP, Modbus TCP, CAN, REST) to the
// simulated world's end of it, in this process. The driver entries wire that up through
// these two interfaces; drivers/sim/in_process implements them, so no real driver
// includes the simulated world. Non-RT except SimPeer::poll and WithSimPeer's RT calls.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/canopen_gripper/gripper_params.hpp"
#include "drivers/mir/mir_params.hpp"
#include "drivers/onrobot/onrobot_params.hpp"
#include "drivers/robotous_rft/rft_params.hpp"
#include "hal/arm.hpp"
#include "hal/force_torque.hpp"
#include "hal/gripper.hpp"
#include "hal/lifecycle.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers {

// The simulated end of one wire.
class SimPeer {
 public:
  virtual ~SimPeer() = default;
  // The world's work for this end at `now_ns` (answer requests, stream, latch commands).
  // RT-callable: it never throws; a failing socket shows as a stale stream on the driver.
  virtual void poll(std::int64_t now_ns) noexcept = 0;
  // True when the world's own thread polls it (real clock); else its wrapper does, in
  // the RT read() or, for the base, in each call on the executor's thread.
  virtual bool polled_by_world() const noexcept = 0;
  // A network end's loopback port (0 for a bus end, which shares the driver's bus spec).
  virtual int port() const noexcept { return 0; }
  // What the simulated end itself measured, merged into the driver's counters.
  virtual nlohmann::json counters() const { return nlohmann::json::object(); }
};

// The simulated world's ends, one per wire it can answer. Each throws std::runtime_error
// naming what failed (a port, a bus); `device` says which arm or gripper it stands for.
class SimPeerFactory {
 public:
  virtual ~SimPeerFactory() = default;
  // ABB's robot controller streaming `device`'s arm to the EGM sensor bound at `sensor_port`.
  virtual std::unique_ptr<SimPeer> egm_controller(config::DriverDevice device, int sensor_port) = 0;
  // An OnRobot Compute Box (Modbus TCP server) with `device`'s fingers.
  virtual std::unique_ptr<SimPeer> onrobot_box(config::DriverDevice device, const onrobot::OnRobotParams& params) = 0;
  // A Robotous RFT sensor on R1's wrist, answering on `params.bus`.
  virtual std::unique_ptr<SimPeer> rft_sensor(const robotous_rft::RftParams& params) = 0;
  // A CiA 402 gripper drive on `params.bus`.
  virtual std::unique_ptr<SimPeer> cia402_gripper(const canopen::GripperParams& params) = 0;
  // A MiR's REST API driving the simulated base to the lab's stations.
  virtual std::unique_ptr<SimPeer> mir_robot(const mir::MirParams& params,
                                             const std::vector<config::StationConfig>& stations) = 0;
};

// A real driver with its simulated end: from the controller's side one HAL component.
// The lifecycle is the driver's; the end is polled before each RT read (unless the
// world's thread does it) and through the driver's bring-up pump while it waits for its
// device. Subclasses forward the interface's own calls (read(), write(), ...).
template <typename Interface, typename Driver>
class WithSimPeer : public Interface {
 public:
  using PeerMaker = std::function<std::unique_ptr<SimPeer>(Driver&)>;

  WithSimPeer(std::unique_ptr<Driver> driver, std::unique_ptr<SimPeer> peer, const rt::Clock& clock)
      : driver_(std::move(driver)), peer_(std::move(peer)), clock_(clock) {
    install_pump();
  }
  // For a wire whose end must know the driver's own port (EGM's sensor socket): the end
  // is made right after the driver's configure() has bound it.
  WithSimPeer(std::unique_ptr<Driver> driver, PeerMaker make_peer_after_configure, const rt::Clock& clock)
      : driver_(std::move(driver)), make_peer_(std::move(make_peer_after_configure)), clock_(clock) {
    install_pump();
  }
  std::string last_error() const override {
    return peer_error_.empty() ? driver_->last_error() : "its simulated end could not start: " + peer_error_;
  }
  const Driver& driver() const noexcept { return *driver_; }
  const SimPeer* peer() const noexcept { return peer_.get(); }

 protected:
  void poll_peer(std::int64_t now_ns) noexcept {
    if (peer_ && !peer_->polled_by_world()) peer_->poll(now_ns);
  }
  void poll_peer_now() noexcept { poll_peer(clock_.now_ns()); }
  Driver& drv() noexcept { return *driver_; }

 private:
  void install_pump() {
    if constexpr (requires(Driver& d) { d.set_bring_up_pump(std::function<void()>{}); })
      driver_->set_bring_up_pump([this] { poll_peer_now(); });
  }
  hal::CallbackReturn on_configure() override {
    const hal::CallbackReturn r = driver_->configure();
    if (r == hal::CallbackReturn::kSuccess && make_peer_ && !peer_) {
      try {
        peer_ = make_peer_(*driver_);
      } catch (const std::exception& e) {
        peer_error_ = e.what();
        (void)driver_->cleanup();
        return hal::CallbackReturn::kError;
      }
    }
    return r;
  }
  hal::CallbackReturn on_activate() override { return driver_->activate(); }
  hal::CallbackReturn on_deactivate() override { return driver_->deactivate(); }
  hal::CallbackReturn on_cleanup() override { return driver_->cleanup(); }

  std::unique_ptr<Driver> driver_;
  std::unique_ptr<SimPeer> peer_;
  PeerMaker make_peer_;
  const rt::Clock& clock_;
  std::string peer_error_;
};

// The three streaming interfaces with their simulated end polled before each read.
template <typename Driver>
class ArmWithSimPeer final : public WithSimPeer<hal::ArmInterface, Driver> {
 public:
  using WithSimPeer<hal::ArmInterface, Driver>::WithSimPeer;
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::ArmState& state) noexcept override {
    this->poll_peer(cycle.now_ns);
    return this->drv().read(cycle, state);
  }
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::ArmCommand& command) noexcept override {
    return this->drv().write(cycle, command);
  }
};

template <typename Driver>
class GripperWithSimPeer final : public WithSimPeer<hal::GripperInterface, Driver> {
 public:
  using WithSimPeer<hal::GripperInterface, Driver>::WithSimPeer;
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept override {
    this->poll_peer(cycle.now_ns);
    return this->drv().read(cycle, state);
  }
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::GripperCommand& command) noexcept override {
    return this->drv().write(cycle, command);
  }
};

template <typename Driver>
class ForceTorqueWithSimPeer final : public WithSimPeer<hal::ForceTorqueInterface, Driver> {
 public:
  using WithSimPeer<hal::ForceTorqueInterface, Driver>::WithSimPeer;
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::ForceTorqueState& state) noexcept override {
    this->poll_peer(cycle.now_ns);
    return this->drv().read(cycle, state);
  }
  hal::ReturnType request_bias() noexcept override { return this->drv().request_bias(); }
};

}  // namespace platehand::drivers
