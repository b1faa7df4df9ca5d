#include "drivers/sim/referee/session_referee.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <string>

#include "geometry/se3.hpp"

namespace platehand::drivers::sim {

namespace {
std::string fmt(double v, int digits) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

void need(bool present, const char* what) {
  if (!present) throw std::logic_error(std::string("fault script: ") + what + " needs that device's simulated side in this process (peer: sim)");
}
}  // namespace

void SessionReferee::apply(FaultScript& f) {
  if (f.abort_next_base_mission) {
    need(static_cast<bool>(wire_.abort_next_base_mission), "abort_next_base_mission (drivers.base: mir)");
    wire_.abort_next_base_mission();
    f.abort_next_base_mission = false;
  }
  if (f.drop_r1_egm_ms > 0.0) {
    need(static_cast<bool>(wire_.drop_r1_egm_until), "drop_r1_egm_ms (drivers.r1: abb_egm)");
    wire_.drop_r1_egm_until(clock_.now_ns() + static_cast<std::int64_t>(f.drop_r1_egm_ms * 1e6));
    f.drop_r1_egm_ms = 0.0;
  }
  if (f.stall_r2_gripper_ms > 0) {
    need(static_cast<bool>(wire_.stall_r2_gripper_ms), "stall_r2_gripper_ms (drivers.r2_gripper: onrobot)");
    wire_.stall_r2_gripper_ms(f.stall_r2_gripper_ms);
    f.stall_r2_gripper_ms = 0;
  }
  world_.faults().hide_marker_frames += f.hide_marker_frames;
  f.hide_marker_frames = 0;
  world_.faults().lost_frames += f.lost_frames;
  f.lost_frames = 0;
  world_.faults().marker_never_visible = f.marker_never_visible;
  world_.faults().camera_clock_offset_ns = static_cast<std::int64_t>(f.camera_clock_offset_s * 1e9);
}

void SessionReferee::before_touch(FaultScript& f, const Eigen::Vector3d& point_ref, const Eigen::Vector3d& outward_normal_ref) {
  world_.clear_debris();
  const int touch_index = touches_seen_++;
  const auto& listed = f.false_contact_touches;
  const bool scripted = std::find(listed.begin(), listed.end(), touch_index) != listed.end();
  if (!scripted && f.false_contacts <= 0) return;
  if (!scripted) --f.false_contacts;
  world_.place_debris_before(point_ref, outward_normal_ref);
}

void SessionReferee::judge(fsm::executor::StepRecord& rec) {
  const auto placements = world_.placements();
  if (rec.action != config::StepAction::kPlace) {
    placements_judged_ = placements.size();
    return;
  }
  if (placements.size() <= placements_judged_) {  // nothing was released
    if (rec.ok) {  // the controller believes it placed: the referee says it did not
      rec.score = 0.0;
      rec.judgement = "the referee saw no release at " + rec.instrument;
    }
    return;
  }
  const PlacementRecord& p = placements.back();
  placements_judged_ = placements.size();
  const PlacementOutcome& o = p.outcome;
  rec.released = true;
  rec.score = o.score;
  rec.outcome = fsm::executor::placement_outcome(o.score);
  rec.dx_mm = o.dx_m * 1e3;
  rec.dy_mm = o.dy_m * 1e3;
  rec.dyaw_deg = geometry::rad_to_deg(o.dyaw_rad);
  // Custody's plate against the one the world saw released: another plate is no placement of it.
  if (!rec.plate.empty() && !p.plate.empty() && p.plate != rec.plate) {
    rec.score = 0.0;
    rec.outcome = fsm::executor::StepOutcome::kFailure;
    rec.judgement = "the plate released at " + p.instrument + " was " + p.plate + ", but custody says " + rec.plate;
  } else if (o.score < 1.0)
    rec.judgement = std::string(o.reason) + " (" + fmt(o.footprint_excursion_m * 1e3, 2) + " mm past the edge, corners " +
                    fmt(o.lowest_corner_m * 1e3, 1) + " to " + fmt(o.highest_corner_m * 1e3, 1) + " mm above the seat, tilt " +
                    fmt(geometry::rad_to_deg(o.tilt_rad), 1) + " deg)";
}

}  // namespace platehand::drivers::sim
