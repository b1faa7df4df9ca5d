#pragma once
// The lab, composed: the simulated world (drivers/sim) and the drivers robot.yaml's
// drivers: chooses (through tools/bringup's device table), the RT thread running the
// controller cycle from activation to shutdown, and the station executor (fsm/executor)
// on top. With a world in this process its referee (drivers/sim/referee) scores each
// placement and scripts faults; it only scores and never steers, and the executor sees
// none of it. With drivers.instruments: hil the world and its referee are another
// process's (platehand hil) and this one has neither: placements are not judged here
// (score -1). Non-RT.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/driver_entry.hpp"
#include "drivers/sim/in_process/in_process_world.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "drivers/sim/referee/session_referee.hpp"
#include "drivers/sim/world/device_thread.hpp"
#include "drivers/sim/world/sim_world.hpp"
#include "config/batch_config.hpp"
#include "fsm/batch/batch_runner.hpp"
#include "fsm/controller_cycle.hpp"
#include "fsm/executor/station_executor.hpp"
#include "rt/clock.hpp"
#include "rt/loop_thread.hpp"

namespace platehand::app {

using fsm::executor::PhaseTime;
using fsm::executor::ProgressFn;
using fsm::executor::RunRecord;
using fsm::executor::StepRecord;

using drivers::DriverReport;
using drivers::sim::FaultScript;

class LabSession {
 public:
  LabSession(const config::RobotConfig& robot, const config::LabConfig& lab, std::uint64_t seed, fsm::Strategy strategy);
  ~LabSession();  // stops the RT thread

  // The end of a session: the RT thread stops, the drivers are deactivated (their I/O
  // threads end), and what the network drivers counted is returned, per device (empty
  // for an all-sim session). Nothing may be run afterwards.
  nlohmann::json stop_and_report_drivers();

  // A run of the lab's protocol; each placement is scored by the referee (StepRecord::score,
  // judgement). The score never changes what the controller does: the run goes on or stops
  // as the controller senses it.
  RunRecord run_protocol(int run_index, const ProgressFn& progress = {});
  // Any list of the lab's steps; `after_step` sees each judged step before the next starts
  // (the service journals custody there).
  RunRecord run_steps(const std::vector<config::ProtocolStep>& steps, int run_index, const ProgressFn& progress,
                      const std::function<void(const StepRecord&)>& after_step);
  // A batch of plates, scheduled by `policy`. With the world in this process its referee
  // puts the batch's plates where the batch says they start (the lab emptied first;
  // `put_plates` false leaves the world as a test arranged it) and scores every
  // placement; with platehand hil's world they must be there already.
  // `after_step` sees each judged step before the next starts (the service journals custody).
  fsm::batch::BatchRecord run_batch(const config::BatchConfig& batch, fsm::scheduler::Policy policy, const ProgressFn& progress = {},
                                    bool put_plates = true, const std::function<void(const StepRecord&)>& after_step = {},
                                    const fsm::scheduler::ActionTimes& times = {});
  // Lets loop time pass with nothing requested (an idle service): under the virtual clock
  // it grants `seconds` of cycles, under the real clock it just waits.
  void idle(double seconds);
  // Non-RT, on the executor's thread: the base's link as its driver measures it (a
  // network base is asked for its status when it has been quiet).
  hal::BaseHealth base_health() { return base_->health(); }
  // Non-RT: the base's last battery report (any thread) and its pose estimate (the
  // executor's thread, between steps).
  hal::BaseBattery base_battery() { return base_->battery(); }
  hal::BasePoseEstimate base_pose() { return base_->pose_estimate(); }
  std::int64_t clock_now_ns() const noexcept { return clock_->now_ns(); }  // the drivers' clock (any thread)
  // Non-RT, between steps (the executor's thread or the service's idle one): the camera's
  // and the first unhealthy instrument's link ("" and ok when all are).
  hal::LinkHealth camera_health() { return camera_->health(); }
  std::pair<std::string, hal::LinkHealth> instrument_health();
  // Tests: a stuck driver (the simulated arm only).
  void block_r1_reads(bool blocked) noexcept {
    if (auto* sim = dynamic_cast<drivers::sim::SimArmDriver*>(r1_.get())) sim->set_read_blocked(blocked);
  }
  fsm::ControllerCycle& controller_cycle() noexcept { return *cycle_; }
  rt::RtLoopThread& loop_thread() noexcept { return *loop_; }
  StepRecord do_step(const config::ProtocolStep& step, int run_index, const ProgressFn& progress = {});

  // Experiments and tests (the referee's fixtures).
  void set_instrument_pose(const std::string& instrument, const Eigen::Isometry3d& T_map_inst);
  void teach_vl_handover(const std::string& instrument);  // the operator teaches it where it really stands
  Eigen::Isometry3d instrument_pose(const std::string& instrument) { return need_world("instrument_pose").T_map_instrument(instrument); }
  void put_plate_in(const std::string& instrument);
  void give_plate_to_r2();
  void remove_plate();
  // Custody from a journal, adopted without touching the world (platehand hil's, or the
  // real cell): "R2", "none" or an instrument. Check it against R2's gripper afterwards.
  void adopt_custody(const std::string& plate_at);
  // R2's gripper against custody (StationExecutor::check_gripper_against_custody): "" when
  // they agree, else both facts; until then every step is refused. The constructor checks
  // it against the lab file's start (the plate in storage, R2 empty).
  std::string check_custody() { return executor_->check_gripper_against_custody(); }
  const std::string& custody_mismatch() const noexcept { return executor_->custody_mismatch(); }
  FaultScript& faults() noexcept { return faults_; }
  // Applies what faults() holds now (run_protocol does it at each run's start).
  void apply_fault_script();
  void forget_instrument_memory() { executor_->forget_instrument_memory(); }
  void set_stop_request(const std::atomic<int>* stop, std::string operator_abort_cause = {}) {
    executor_->set_stop_request(stop, std::move(operator_abort_cause));
  }
  double sim_time_s() const noexcept { return link_->now_s(); }  // loop time since the session began
  const std::vector<std::string>& trace() const noexcept { return executor_->trace(); }
  std::uint64_t failed_cycles() const noexcept { return loop_->failed_cycles(); }
  fsm::Strategy strategy() const noexcept { return executor_->strategy(); }
  void set_strategy(fsm::Strategy s) noexcept { executor_->set_strategy(s); }
  bool plate_in_gripper() const noexcept { return executor_->plate_in_gripper(); }
  const std::vector<fsm::executor::PlateCustody>& custody() const noexcept { return executor_->custody(); }
  const config::LabConfig& lab() const noexcept { return lab_; }
  // The referee's world; a std::logic_error when it is platehand hil's (drivers.instruments: hil).
  drivers::sim::SimWorld& world() { return need_world("world"); }
  bool has_world() const noexcept { return world_ != nullptr; }
  // The RT thread's statistics so far, and whether it ran on the real clock.
  rt::CycleStatsSummary loop_stats() { return loop_->stats_summary(); }
  bool real_clock() const noexcept { return !clock_->is_virtual(); }
  const rt::RtSetupReport& rt_setup_report() const noexcept { return loop_->setup_report(); }

 private:
  void judge(StepRecord& rec);
  void install_referee();
  drivers::sim::SimWorld& need_world(const char* what);
  void keep_alive_for_stuck_thread() noexcept;

  config::RobotConfig robot_;
  config::LabConfig lab_;
  std::unique_ptr<rt::Clock> clock_;
  std::unique_ptr<drivers::sim::SimWorld> world_;  // none when the world is platehand hil's
  // The world as the device table sees it; it outlives the drivers, whose simulated ends
  // stand on what it holds.
  std::unique_ptr<drivers::sim::InProcessWorld> in_process_;
  std::unique_ptr<hal::ArmInterface> r1_, r2_;
  std::unique_ptr<hal::ForceTorqueInterface> r1_ft_;
  std::unique_ptr<hal::GripperInterface> r1_gripper_;  // holds the probe tool
  std::unique_ptr<hal::GripperInterface> gripper_;
  std::unique_ptr<hal::CameraInterface> camera_;
  std::unique_ptr<hal::MobileBaseInterface> base_;
  std::map<std::string, std::unique_ptr<hal::InstrumentInterface>> instruments_;
  // The world's own thread (a simulated peer on the real clock), stopped before the drivers
  // whose device sides it steps are destroyed.
  std::unique_ptr<drivers::sim::SimDeviceThread> world_thread_;
  std::unique_ptr<fsm::ControllerCycle> cycle_;
  std::unique_ptr<rt::RtLoopThread> loop_;
  std::unique_ptr<fsm::executor::ControllerLink> link_;
  std::unique_ptr<fsm::executor::StationExecutor> executor_;
  DriverReport driver_report_;  // after the drivers, so destroyed first: its entries point at them
  FaultScript faults_;
  std::unique_ptr<drivers::sim::SessionReferee> referee_;  // with a world in this process
};

}  // namespace platehand::app
