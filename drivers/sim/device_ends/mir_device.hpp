#pragma once
// The device side of the MiR REST API: a simulated MiR 250 serving the subset the driver
// uses (drivers/mir/mir_protocol.hpp), driving the simulated base (SimMobileBase: its
// travel time and SLAM / VL docking error). Missions come from the lab's stations: one
// to drive to each station and one to dock at its marker, named as lab.yaml names them.
//
// An HTTP server thread answers from state under a mutex; poll(), called by the thread
// that owns the simulated base, starts queued missions on it and marks them Done or
// Aborted. Requests without the right Basic credentials get 401.
#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "config/lab_config.hpp"
#include "drivers/mir/mir_json.hpp"
#include "hal/mobile_base.hpp"

namespace platehand::drivers::sim {

struct SimMirParams {
  std::string bind_address = "127.0.0.1";
  int port = 0;  // 0: the OS picks (bound_port() says which)
  std::string user = "platehand";
  std::string password = "platehand";
  double battery_percentage = 87.0;  // until the simulated base reports its own
};

class SimMir {
 public:
  SimMir(hal::MobileBaseInterface& base, const std::vector<config::StationConfig>& stations, const SimMirParams& params);
  ~SimMir();
  SimMir(const SimMir&) = delete;
  SimMir& operator=(const SimMir&) = delete;

  void poll();  // the base's owner
  // The stations whose dock mission ended Done since the last call (the base's owner).
  std::vector<std::string> take_docked_stations();
  int bound_port() const noexcept { return bound_port_; }

  // Faults (tests, HIL): the next mission that starts is aborted as a blocked path is.
  void abort_next_mission() noexcept { abort_next_.store(true); }
  std::uint64_t requests() const noexcept { return requests_.load(); }

 private:
  struct Mission {
    std::string guid, name, station;
    bool dock = false;
  };
  struct Queued {
    long id = 0;
    std::size_t mission = 0;
    mir::MissionState state = mir::MissionState::kPending;
    std::string message;
  };
  struct Server;
  void route();

  hal::MobileBaseInterface& base_;
  SimMirParams params_;
  std::string expected_auth_;
  std::vector<Mission> missions_;
  std::vector<config::StationConfig> stations_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  int bound_port_ = 0;
  std::mutex mutex_;  // everything below
  std::deque<Queued> queue_;
  std::vector<std::string> docked_stations_;
  long next_id_ = 1;
  int state_id_ = 3;  // Ready
  mir::MirStatus status_;
  std::atomic<bool> abort_next_{false};
  std::atomic<std::uint64_t> requests_{0};
};

}  // namespace platehand::drivers::sim
