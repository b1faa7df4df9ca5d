#pragma once
// Touch probing in the simulated cell, for `platehand probe`, `eval localize` and the
// tests: the real RT pieces (sim arm driver, the configured wrist F/T driver, stream
// monitors, touch routine, contact detector) on the RT thread, from construction to
// destruction, on robot.yaml's loop.clock. Between touches the harness moves the probe
// and the boxes through the cell's edit ring, so this works on the real clock as well.
// It is an evaluation harness: it reads the world's truth to judge each touch.
#include <cstdint>
#include <functional>
#include <memory>

#include "config/robot_config.hpp"
#include "drivers/sim/in_process/in_process_world.hpp"
#include "drivers/sim/world/sim_cell.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "fsm/touch_cycle.hpp"
#include "rt/clock.hpp"
#include "rt/handoff.hpp"
#include "rt/loop.hpp"
#include "rt/loop_thread.hpp"

namespace platehand::app {

// The synchronous pieces: a cell, R1's drivers and its touch cycle, with the loop stepped
// by the caller (allocation tests and benchmarks step it themselves).
struct TouchRig {
  TouchRig(const config::RobotConfig& config, std::uint64_t seed, rt::Clock& clock);
  std::unique_ptr<drivers::sim::SimCell> cell;
  std::unique_ptr<drivers::sim::InProcessWorld> in_process;  // the cell as the device table sees it
  std::unique_ptr<drivers::sim::SimArmDriver> arm;
  std::unique_ptr<hal::ForceTorqueInterface> force_torque;  // chosen by drivers.r1_ft
  std::unique_ptr<fsm::TouchCycle> touch_cycle;
  std::unique_ptr<rt::FixedRateLoop> loop;
};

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
  ~SimTouchSession();

  // Touch the point `face_point_world` on a face with outward unit normal `normal_world`.
  // The probe starts `standoff_m` (sphere surface to face) out along the normal.
  // `pre_position`: place R1 a little further out first (harness move between touches).
  SimTouchOutcome touch(const Eigen::Vector3d& face_point_world, const Eigen::Vector3d& normal_world,
                        double standoff_m, double approach_speed_mps, bool pre_position = true);

  // Harness edits between touches, through the cell's edit ring.
  void set_box_pose(std::size_t index, const Eigen::Isometry3d& T_world_box);
  void set_obstacle(const drivers::sim::OrientedBox& obstacle);
  void clear_obstacle();
  // The boxes as the harness last set them (the world's truth).
  const drivers::sim::OrientedBox& box(std::size_t i) const { return boxes_.at(i); }
  std::size_t box_count() const noexcept { return boxes_.size(); }
  double probe_radius_m() const noexcept { return rig_.cell->arm_params(drivers::sim::ArmId::kR1).probe_sphere_radius_m; }

  // Under the virtual clock the RT thread is parked between touches, so tests may also
  // look at these directly then; never under the real clock.
  drivers::sim::SimCell& cell() noexcept { return *rig_.cell; }
  fsm::TouchCycle& touch_cycle() noexcept { return *rig_.touch_cycle; }

  const config::RobotConfig& config() const noexcept { return config_; }
  rt::Clock& clock() noexcept { return *clock_; }
  double sim_time_s() const noexcept { return static_cast<double>(clock_->now_ns() - start_ns_) * 1e-9; }
  // The tool orientation used for every touch: probe pointing down (world -z).
  static Eigen::Matrix3d probe_orientation_world();
  // Optional observer of every streamed R1 state and F/T sample, in cycle order (tests
  // hash these for determinism). Delivered on the caller's thread during touch().
  std::function<void(const hal::ArmState&, const hal::ForceTorqueState&)> on_cycle;

 private:
  struct ProbeCommand {
    std::uint64_t sequence = 0;
    fsm::TouchRequest request;
  };
  struct ProbeStatus {
    std::uint64_t sequence = 0;
    bool finished = false;
    fsm::TouchResult result;
    std::uint64_t cycles = 0;
  };
  struct ProbeSample {
    hal::ArmState arm;
    hal::ForceTorqueState ft;
  };
  // The RT participant: starts a requested touch, runs it, reports it.
  class ProbeCycle final : public rt::LockstepParticipant {
   public:
    explicit ProbeCycle(fsm::TouchCycle& touch) : touch_(touch) {}
    hal::ReturnType read(const rt::CycleTime& time) noexcept override;
    hal::ReturnType update(const rt::CycleTime& time) noexcept override;
    hal::ReturnType write(const rt::CycleTime& time) noexcept override;
    std::uint32_t last_cycle_events() const noexcept override { return events_; }
    rt::CommandBuffer<ProbeCommand> commands;
    rt::StateBuffer<ProbeStatus> status;
    rt::EventsFromRt<ProbeSample, 1024> samples;
    std::atomic<bool> recording{false};

   private:
    fsm::TouchCycle& touch_;
    ProbeStatus status_;
    hal::ReturnType cycle_result_ = hal::ReturnType::kOk;
    std::uint32_t events_ = 0;
  };
  void push(const drivers::sim::SceneEdit& edit);
  void drain_samples();

  config::RobotConfig config_;
  std::unique_ptr<rt::Clock> clock_;
  std::int64_t start_ns_ = 0;
  TouchRig rig_;
  std::vector<drivers::sim::OrientedBox> boxes_;
  std::unique_ptr<ProbeCycle> probe_;
  std::unique_ptr<rt::RtLoopThread> loop_;
  std::uint64_t sequence_ = 0;
  drivers::sim::CellTruth truth_;  // the newest the RT side published
};

}  // namespace platehand::app
