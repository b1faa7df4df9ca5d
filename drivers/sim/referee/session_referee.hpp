#pragma once
// The referee of a lab session whose world is in this process (run, experiments, tests):
// it scores each placement from the world's truth and scripts the faults of the world
// and of the wires whose simulated ends run here. It only scores and never steers: what
// it finds goes into a step's record beside the controller's own view, never into it.
// The controller sees none of it. Non-RT, on the executor's thread.
#include <cstddef>
#include <vector>

#include <Eigen/Geometry>

#include "drivers/sim/in_process/in_process_world.hpp"
#include "drivers/sim/world/sim_world.hpp"
#include "fsm/executor/records.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::sim {

// Scripted faults, to drive each recovery path in tests.
struct FaultScript {
  int hide_marker_frames = 0;        // the next N captured frames do not show the marker
  int lost_frames = 0;               // the next N captures deliver no frame (a frozen camera)
  int false_contacts = 0;            // the next N touches hit debris 3 mm before the face
  std::vector<int> false_contact_touches;  // ...or these touches (counted from 0 over the session)
  bool marker_never_visible = false; // unrecoverable
  double camera_clock_offset_s = 0.0; // the camera stamps frames on a clock this far off the controller's
  // Faults on the wires, for devices whose simulated side runs in this process (peer: sim);
  // a fault whose device is not one is a std::logic_error at the next step.
  bool abort_next_base_mission = false;  // MiR: the next mission is aborted
  double drop_r1_egm_ms = 0.0;           // EGM: R1's controller sends nothing for this long (real clock)
  int stall_r2_gripper_ms = 0;           // Modbus: R2's Compute Box answers nothing for this long (real clock)

  bool has_world_faults() const noexcept {
    return hide_marker_frames > 0 || lost_frames > 0 || marker_never_visible || false_contacts > 0 ||
           !false_contact_touches.empty() || camera_clock_offset_s != 0.0;
  }
};

class SessionReferee {
 public:
  SessionReferee(SimWorld& world, const PeerFaults& wire_faults, const rt::Clock& clock)
      : world_(world), wire_(wire_faults), clock_(clock) {}

  // Applies what `script` holds now and clears what it consumed (one-shot faults).
  void apply(FaultScript& script);
  // Before each touch: debris in front of the face when the script asks for a false contact.
  void before_touch(FaultScript& script, const Eigen::Vector3d& point_ref, const Eigen::Vector3d& outward_normal_ref);
  void after_touches() { world_.clear_debris(); }
  // Scores the step just done from the placements the world saw (record.score, outcome,
  // dx/dy/dyaw, judgement); a step that was not a placement only advances the count.
  void judge(fsm::executor::StepRecord& record);

 private:
  SimWorld& world_;
  const PeerFaults& wire_;
  const rt::Clock& clock_;
  std::size_t placements_judged_ = 0;
  int touches_seen_ = 0;
};

}  // namespace platehand::drivers::sim
