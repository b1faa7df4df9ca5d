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
#include "drivers/sim/hil/hil_endpoints.hpp"
#include "drivers/sim/hil/hil_faults.hpp"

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

namespace platehand::drivers::sim {

// A plate the world starts with: its id and where it stands (a store's slot, or -1 at a
// processor's site).
struct HilPlate {
  std::string id;
  std::string instrument;
  int slot = -1;
};

class HilWorld {
 public:
  // `plates`: the world's plates at its start; empty is one plate (P001) in storage's slot 0.
  HilWorld(const config::RobotConfig& robot, const config::LabConfig& lab, std::uint64_t seed, const HilEndpoints& endpoints,
           std::vector<HilFault> faults, const std::vector<HilPlate>& plates = {});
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

}  // namespace platehand::drivers::sim
