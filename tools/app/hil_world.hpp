#pragma once
// `platehand hil`: the simulated world in a process of its own, on the real clock, with
// every device of the study's robot served on its real wire (EGM for R1 and R2, the
// Robotous RFT on a CAN bus, Modbus TCP for the two OnRobot grippers, MJPEG for the
// wrist camera, the MiR REST API) and the instruments on the HIL instrument interface.
// A controller whose robot.yaml points its drivers there (write_robot_yaml) drives this
// world across processes; the referee stays here and judges each placement from the
// world's truth. A fault script injects wire faults by time or by instrument call.
//
// Threads: the world thread (rt::RtLoopThread, the rt: settings, 1 ms) advances the cell
// and polls every device side that touches it; the main thread (tick()) owns the
// simulated base and the MiR and runs the fault script; the HTTP servers run their own.
// Non-RT apart from the world thread's cycle.
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "rt/clock.hpp"
#include "rt/loop_thread.hpp"

namespace platehand::drivers::sim {
class SimWorld;
class SimEgmRobot;
class SimRftDevice;
class SimOnRobotComputeBox;
class SimMobileBase;
class SimMir;
class SimInstrumentServer;
}  // namespace platehand::drivers::sim
namespace platehand::drivers::sim_camera {
class MjpegServer;
}

namespace platehand::app {

// robot.yaml `sim.hil:` (every key optional). TCP ports 0: the OS picks one (the written
// robot.yaml says which). EGM goes the other way: the robot controller sends to the
// PC's port, so the controller's EGM ports must be known here.
struct HilEndpoints {
  std::string bind_address = "127.0.0.1";      // every server listens here
  std::string controller_address = "127.0.0.1"; // where the controller's EGM drivers listen
  int egm_r1_port = 6510, egm_r2_port = 6511;    // ... and on which UDP ports
  std::string ft_bus = "udp:239.74.163.2:43113"; // R1's RFT: a CAN bus spec (udp: or socketcan:)
  int r1_gripper_port = 0, r2_gripper_port = 0;  // Modbus TCP of each Compute Box
  // R2's gripper: "onrobot" (an RG2 behind a Compute Box, Modbus TCP, as in the study) or
  // "canopen_402" (a CiA 402 drive on ft_bus, node 1, the canopen_402 driver's defaults).
  std::string r2_gripper = "onrobot";
  int camera_port = 0;
  double camera_fps = 15.0;
  int mir_port = 0;
  int instruments_port = 0;
  std::string mir_user = "platehand", mir_password = "platehand";
  // The stale limit the written robot.yaml gives the controller's streams (EGM, RFT).
  // Both processes share this machine's cores, and the world's thread has scheduling gaps
  // (up to 30 ms measured on a 2-core VM) that a robot controller's own computer does not.
  double controller_stale_after_ms = 50.0;
  // The world's truth against the lab file: each instrument stands off its lab-file pose by
  // a seeded draw, uniform within these bounds in x, y and yaw, as a real lab map is only
  // approximate (sim.hil.map_error_mm / map_error_deg; 0 makes the lab file the truth).
  double map_error_mm = 3.0;
  double map_error_deg = 1.0;
};
// Throws config::ConfigError naming the key.
HilEndpoints parse_hil_endpoints(const config::RobotConfig& robot);

// One scripted fault. Triggers: `at_s` seconds after R1's EGM session began (the
// controller's first answer), or `on: INSTRUMENT.CALL` (the nth such call, from 1).
struct HilFault {
  enum class Kind : std::uint8_t { kEgmDrop, kFtStop, kCanBusOff, kGripperTimeout, kCameraFreeze, kInstrumentMoved, kMirAbort };
  Kind kind = Kind::kEgmDrop;
  double at_s = -1.0;
  std::string on_instrument, on_call;  // on_call "docked": the MiR's dock at the instrument's station ended Done
  int nth = 1;
  double after_s = 0.0;                 // with `on`: fire this long after the call
  std::int64_t due_ns = -1;             // the trigger came; fire at this CLOCK_MONOTONIC time
  std::string arm = "r1";      // egm_drop; gripper_timeout: r1 or r2
  double ms = 0.0;             // egm_drop, ft_stop (0: for good), can_bus_off, gripper_timeout, camera_freeze
  std::string instrument;      // instrument_moved
  double dx_mm = 0, dy_mm = 0, dyaw_deg = 0;
  std::string label;           // as written, for the report
  bool fired = false;
};
// A YAML file `faults: [{at_s: 20, egm_drop: {arm: r1, ms: 100}}, ...]`; throws
// config::ConfigError naming the entry and key.
std::vector<HilFault> load_hil_faults(const std::string& path, const config::LabConfig& lab);

class HilWorld {
 public:
  HilWorld(const config::RobotConfig& robot, const config::LabConfig& lab, std::uint64_t seed, const HilEndpoints& endpoints,
           std::vector<HilFault> faults);
  ~HilWorld();
  HilWorld(const HilWorld&) = delete;
  HilWorld& operator=(const HilWorld&) = delete;

  // Main thread, every few ms: the MiR's missions on the simulated base, the fault script.
  void tick();
  // Where each device is served, as "device  wire  address" lines.
  std::vector<std::string> endpoint_lines() const;
  // A robot.yaml for the controller: `base` (the user's robot.yaml, or the built-in one
  // for an empty path) without its sim: block, loop.clock real, every driver pointed here.
  std::string controller_robot_yaml(const std::string& base_robot_yaml) const;
  // The referee's report: every placement judged from the world's truth, and what each
  // device side counted.
  nlohmann::json report();
  bool controller_connected() const noexcept;
  void stop();  // the world thread stops; the servers close at destruction

 private:
  struct Devices;
  class WorldCycle;
  void fire(HilFault& fault);
  void on_instrument_call(const std::string& instrument, const std::string& call);

  config::RobotConfig robot_;
  config::LabConfig lab_;
  HilEndpoints endpoints_;
  rt::MonotonicClock clock_;
  std::unique_ptr<drivers::sim::SimWorld> world_;
  std::unique_ptr<Devices> devices_;
  std::unique_ptr<WorldCycle> cycle_;
  std::unique_ptr<rt::RtLoopThread> loop_;
  std::vector<HilFault> faults_;
  std::int64_t session_start_ns_ = -1;
  std::mutex calls_mutex_;                        // the instrument calls seen, for `on:` faults
  std::vector<std::pair<std::string, std::string>> pending_calls_;
  std::map<std::string, int> call_counts_;
  std::vector<std::string> fired_;
  nlohmann::json truth_error_ = nlohmann::json::object();  // per instrument: the truth against the lab file
};

}  // namespace platehand::app
