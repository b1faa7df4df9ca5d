#pragma once
// The simulated world as the composition root sees it: the cell (and, in a lab session,
// the whole world) the simulated devices stand on, the world's thread when it has one,
// and the simulated ends of real drivers' wires (drivers/sim_peer.hpp) with the fault
// hooks the referee scripts through them. Non-RT.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "drivers/sim/world/device_thread.hpp"
#include "drivers/sim/world/sim_cell.hpp"
#include "drivers/sim/world/sim_world.hpp"
#include "drivers/sim_peer.hpp"

namespace platehand::drivers::sim {

class SimMobileBase;

// For an end that runs in this process, the hooks its faults are scripted through;
// empty where the device has no simulated end here.
struct PeerFaults {
  std::function<void()> abort_next_base_mission;                // MiR: the next mission is aborted
  std::function<void(std::int64_t until_ns)> drop_r1_egm_until;  // EGM: R1's controller sends nothing until then
  std::function<void(int ms)> stall_r2_gripper_ms;               // Modbus: R2's Compute Box answers nothing for ms
};

ArmId arm_of(config::DriverDevice device);  // kR1 / kR2 (a std::logic_error for any other device)

class InProcessWorld final : public SimPeerFactory {
 public:
  // `world`: null for a session with only the cell (touches, no lab). `thread`: the
  // world's own thread (real clock with a simulated peer), null to step in lockstep.
  InProcessWorld(SimCell& cell, SimWorld* world, SimDeviceThread* thread);
  ~InProcessWorld() override;
  InProcessWorld(const InProcessWorld&) = delete;
  InProcessWorld& operator=(const InProcessWorld&) = delete;

  SimCell& cell() noexcept { return cell_; }
  SimWorld& world(const std::string& label);  // a std::logic_error naming `label` when there is none
  SimDeviceThread* thread() noexcept { return thread_; }
  const PeerFaults& peer_faults() const noexcept { return faults_; }

  std::unique_ptr<SimPeer> egm_controller(config::DriverDevice device, int sensor_port) override;
  std::unique_ptr<SimPeer> onrobot_box(config::DriverDevice device, const onrobot::OnRobotParams& params) override;
  std::unique_ptr<SimPeer> rft_sensor(const robotous_rft::RftParams& params) override;
  std::unique_ptr<SimPeer> cia402_gripper(const canopen::GripperParams& params) override;
  std::unique_ptr<SimPeer> mir_robot(const mir::MirParams& params, const std::vector<config::StationConfig>& stations) override;

 private:
  SimCell& cell_;
  SimWorld* world_;
  SimDeviceThread* thread_;
  PeerFaults faults_;
  std::unique_ptr<SimMobileBase> mir_base_;  // the base the simulated MiR drives
};

}  // namespace platehand::drivers::sim
