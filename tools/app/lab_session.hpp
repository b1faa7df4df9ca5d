#pragma once
// The simulated lab and the controller's main job: a mobile base, two arms, a wrist
// camera, instruments and a plate. The station state machine (fsm/station_fsm.hpp)
// decides; this executor runs each job it asks for: base moves, R1/R2 motions through
// the RT loop, rendered camera frames, vision and pose solving on the job thread.
// Placement outcomes are judged by the simulated cell, never by the controller.
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim/placement_judge.hpp"
#include "drivers/sim/sim_instrument.hpp"
#include "drivers/sim_camera/sim_camera.hpp"
#include "fsm/arm_move_cycle.hpp"
#include "fsm/station_fsm.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "tools/app/job_runner.hpp"
#include "tools/app/sim_touch_session.hpp"
#include "tools/app/touch_localizer.hpp"

namespace platehand::app {

// Scripted faults, to drive each recovery path in tests.
struct FaultScript {
  int hide_marker_frames = 0;        // the next N captured frames do not show the marker
  int false_contacts = 0;            // the next N touches hit debris 3 mm before the face
  std::vector<int> false_contact_touches;  // ...or these touches (counted from 0 over the session)
  bool marker_never_visible = false; // unrecoverable
};

struct PhaseTime {
  std::string state;
  double seconds = 0.0;
};

struct StepRecord {
  int run = 0;
  std::string station, instrument, action, strategy;
  double start_s = 0.0, duration_s = 0.0;
  std::vector<PhaseTime> phases;
  std::vector<std::string> recoveries;
  bool ok = false;
  double score = -1.0;              // placements only
  std::string outcome;              // success / minor_misalignment / failure / picked / ran / safe_stop
  std::string error;                // the cause, when not ok
  double dx_mm = 0, dy_mm = 0, dyaw_deg = 0;  // plate vs nest (placements)
};

struct RunRecord {
  int index = 0;
  bool completed = false;
  std::vector<StepRecord> steps;
  double sim_time_s = 0.0;
  std::string failure;
};

using ProgressFn = std::function<void(const std::string& line)>;

class LabSession {
 public:
  LabSession(const config::RobotConfig& robot, const config::LabConfig& lab, std::uint64_t seed, fsm::Strategy strategy);
  ~LabSession();

  RunRecord run_protocol(int run_index, const ProgressFn& progress = {});
  StepRecord do_step(const config::ProtocolStep& step, int run_index, const ProgressFn& progress = {});

  // Experiments and tests.
  void set_instrument_pose(const std::string& instrument, const Eigen::Isometry3d& T_map_inst);
  // The operator teaches VL's handover for the instrument as it stands now (the study
  // hard-codes it before each test, section 2.5), so VL measures only its docking error.
  // Without a teach, VL uses the lab file's instrument pose.
  void teach_vl_handover(const std::string& instrument);
  const Eigen::Isometry3d& instrument_pose(const std::string& instrument) const;
  void put_plate_in(const std::string& instrument);  // a plate seated in that instrument's nest
  void give_plate_to_r2();                            // experiment fixture: R2 starts holding a plate
  void remove_plate();                                // experiment fixture: clear the nest between trials
  FaultScript& faults() noexcept { return faults_; }
  void forget_marker_memory() { marker_memory_.clear(); }
  double sim_time_s() const noexcept { return session_->sim_time_s(); }
  const std::vector<std::string>& trace() const noexcept { return trace_; }
  std::uint64_t failed_cycles() const noexcept { return failed_cycles_; }
  fsm::Strategy strategy() const noexcept { return strategy_; }
  void set_strategy(fsm::Strategy s) noexcept { strategy_ = s; }
  bool plate_in_gripper() const noexcept { return plate_held_; }
  const config::LabConfig& lab() const noexcept { return lab_; }

 private:
  struct Visit;  // per-station working state
  fsm::StationEvent run_job(fsm::StationJob job, Visit& v, StepRecord& rec);
  fsm::StationEvent job_navigate(Visit& v);
  fsm::StationEvent job_dock(Visit& v);
  fsm::StationEvent job_localize_marker(Visit& v, bool search);
  fsm::StationEvent job_touch(Visit& v, bool retry);
  fsm::StationEvent job_solve(Visit& v);
  fsm::StationEvent job_place(Visit& v, StepRecord& rec);
  fsm::StationEvent job_pick(Visit& v, StepRecord& rec);
  fsm::StationEvent job_retract(Visit& v);
  void job_safe_stop(Visit& v, StepRecord& rec);

  void enter_station_scene(const config::StationConfig& station);
  bool move_arm(fsm::ArmMoveCycle& mover, const Eigen::Isometry3d& goal, double tolerance_m = 0.0005);
  void move_r1_safely(const Eigen::Isometry3d& T_world_tcp);
  void idle_cycles(double seconds);
  void advance_virtual(double seconds);  // time passing with the arms holding (base travel, instrument runs)
  Eigen::Isometry3d T_world_map_true() const;
  Eigen::Isometry3d T_world_map_believed() const;
  void log(const std::string& line);
  SimTouchSession& session_ref() noexcept { return *session_; }

  config::RobotConfig robot_;
  config::LabConfig lab_;
  fsm::Strategy strategy_;
  std::mt19937_64 rng_;
  std::unique_ptr<SimTouchSession> session_;  // R1, the cell, the virtual clock, the loop
  std::unique_ptr<drivers::sim::SimArmDriver> r2_;
  std::map<std::string, Eigen::Isometry3d> T_map_inst_taught_;  // VL's taught instrument poses
  std::unique_ptr<hal::GripperInterface> gripper_;  // chosen by drivers.r2_gripper
  hal::GripperCommand gripper_command_;             // written every cycle
  hal::GripperState gripper_state_;                 // read every cycle
  std::uint64_t failed_cycles_ = 0;
  fsm::StationLimits limits_;  // every retry bound of a visit                 // idle cycles a participant reported an error in
  std::unique_ptr<fsm::ArmMoveCycle> r1_mover_, r2_mover_;
  std::unique_ptr<drivers::sim_camera::SimCameraRenderer> renderer_;
  std::unique_ptr<geometry::marker::MarkerDetector> detector_;
  geometry::marker::CameraModel camera_;
  Eigen::Isometry3d T_tool_cam_true_ = Eigen::Isometry3d::Identity();
  JobRunner jobs_;
  FaultScript faults_;
  // World state.
  Eigen::Isometry3d T_map_base_true_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_map_base_believed_ = Eigen::Isometry3d::Identity();
  std::map<std::string, Eigen::Isometry3d> T_map_inst_;   // truth
  std::map<std::string, drivers::sim::SimInstrument> instruments_;
  std::map<std::string, Eigen::Isometry3d> marker_memory_;  // last T_map_marker estimate per station
  bool plate_held_ = false;
  Eigen::Isometry3d T_tcp_plate_ = Eigen::Isometry3d::Identity();
  std::string plate_location_;                              // instrument holding it (when not held)
  Eigen::Isometry3d T_map_plate_ = Eigen::Isometry3d::Identity();
  std::string current_station_;
  std::vector<std::string> trace_;
  int touches_seen_ = 0;
  ProgressFn progress_;
  std::string progress_prefix_;
};

}  // namespace platehand::app
