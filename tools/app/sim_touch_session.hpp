#pragma once
// A touch-probing session in the simulated cell: the real RT pieces (fixed-rate loop on
// robot.yaml's loop.clock, sim arm driver, the configured wrist F/T driver, stream monitors,
// touch routine, contact detector)
// driven to touch a given face point. Used by `platehand probe`, the localisation eval
// and the tests. Non-RT set-up; the cycles it runs are the RT path.
#include <cstdint>
#include <functional>
#include <memory>

#include "config/robot_config.hpp"
#include "drivers/sim/sim_cell.hpp"
#include "drivers/sim/sim_drivers.hpp"
#include "fsm/touch_cycle.hpp"
#include "rt/clock.hpp"
#include "rt/loop.hpp"

namespace platehand::app {

struct SimTouchOutcome {
  fsm::TouchResult result;                                     // in R1's base frame
  Eigen::Vector3d contact_centre_world = Eigen::Vector3d::Zero();  // probe-sphere centre at contact
  Eigen::Vector3d approach_world = Eigen::Vector3d::Zero();
  std::int64_t first_true_contact_ns = -1;
  double true_peak_force_n = 0.0;
  std::uint64_t cycles = 0;
};

class SimTouchSession {
 public:
  SimTouchSession(const config::RobotConfig& config, std::uint64_t seed);

  // Touch the point `face_point_world` on a face with outward unit normal `normal_world`.
  // The probe starts `standoff_m` (sphere surface to face) out along the normal.
  // `pre_position`: place R1 a little further out first (harness move between touches).
  SimTouchOutcome touch(const Eigen::Vector3d& face_point_world, const Eigen::Vector3d& normal_world,
                        double standoff_m, double approach_speed_mps, bool pre_position = true);

  drivers::sim::SimCell& cell() noexcept { return *cell_; }
  rt::FixedRateLoop& loop() noexcept { return *loop_; }
  fsm::TouchCycle& touch_cycle() noexcept { return *touch_cycle_; }
  drivers::sim::SimArmDriver& arm() noexcept { return *arm_; }
  hal::ForceTorqueInterface& force_torque() noexcept { return *force_torque_; }
  const config::RobotConfig& config() const noexcept { return config_; }
  rt::Clock& clock() noexcept { return *clock_; }
  double sim_time_s() const noexcept { return static_cast<double>(clock_->now_ns() - start_ns_) * 1e-9; }
  // The tool orientation used for every touch: probe pointing down (world -z).
  static Eigen::Matrix3d probe_orientation_world();
  // Optional observer of every streamed R1 state (tests hash these for determinism).
  std::function<void(const hal::ArmState&)> on_cycle;

 private:
  config::RobotConfig config_;
  std::unique_ptr<rt::Clock> clock_;  // loop.clock: virtual (default) or real
  std::int64_t start_ns_ = 0;
  std::unique_ptr<drivers::sim::SimCell> cell_;
  std::unique_ptr<drivers::sim::SimArmDriver> arm_;
  std::unique_ptr<hal::ForceTorqueInterface> force_torque_;  // chosen by drivers.r1_ft
  std::unique_ptr<fsm::TouchCycle> touch_cycle_;
  std::unique_ptr<rt::FixedRateLoop> loop_;
};

}  // namespace platehand::app
