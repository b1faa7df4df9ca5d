#include "fsm/executor/station_executor.hpp"

#include "geometry/marker/dictionary_names.hpp"

#include <csignal>

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "geometry/handover.hpp"
#include "geometry/pose_filter.hpp"

namespace platehand::fsm::executor {

namespace {
using geometry::Pose;
constexpr double kFrameRateHz = 30.0;
constexpr double kOpenWidthM = 0.105;
constexpr double kCloseWidthM = 0.075;
constexpr double kGripForceN = 20.0;

Eigen::Matrix3d down() { return Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix(); }
hal::GripperCommand open_command() {
  hal::GripperCommand c;
  c.width_m = kOpenWidthM;
  return c;
}
hal::GripperCommand grip_command() {
  hal::GripperCommand c;
  c.width_m = kCloseWidthM;
  c.force_n = kGripForceN;
  return c;
}
std::string fmt(double v, int digits = 1) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}
}  // namespace

struct StationExecutor::Visit {
  const config::StationConfig* station = nullptr;
  const config::InstrumentConfig* inst = nullptr;
  StationAction action = StationAction::kPlace;
  std::optional<Pose> T_R1_0_marker;     // vision estimate
  std::optional<Pose> T_R1_0_inst;       // touch estimate
  Pose T_world_handover = Pose::Identity();
  TouchLocalizeOutcome touch;
  bool touched = false;
  std::array<bool, 3> retouch_faces{};
  std::array<int, 3> face_retries{};
  std::string error;
  std::string last_fault;  // the last recoverable failure, for the cause of a safe stop after retries
};

StationExecutor::StationExecutor(const config::RobotConfig& robot, const config::LabConfig& lab,
                                 const ExecutorDevices& devices, Strategy strategy)
    : robot_(robot), lab_(lab), link_(*devices.link), camera_(*devices.camera), base_(*devices.base),
      instruments_(devices.instruments), strategy_(strategy) {
  for (const auto& i : lab_.instruments)
    if (!instruments_.count(i.name) || !instruments_.at(i.name))
      throw std::invalid_argument("station executor: no driver for instrument '" + i.name + "'");
  // One detector per marker family the lab prints (an instrument's own, else the robot's).
  for (const auto& i : lab_.instruments) {
    const std::string family = i.marker_family.empty() ? robot_.vision.dictionary : i.marker_family;
    if (i.marker_id >= geometry::marker::dictionary_size(family))
      throw std::invalid_argument("instrument '" + i.name + "': marker id " + std::to_string(i.marker_id) + " is not in " + family +
                                  " (ids 0 to " + std::to_string(geometry::marker::dictionary_size(family) - 1) +
                                  "); set its marker.family or vision.dictionary");
    if (detectors_.count(family)) continue;
    geometry::marker::DetectorOptions det;
    det.dictionary = family;
    det.refinement = geometry::marker::parse_corner_refinement(robot_.vision.refinement);
    detectors_.emplace(family, std::make_shared<const geometry::marker::MarkerDetector>(det));
  }
  camera_model_ = geometry::marker::CameraModel::from_intrinsics(robot_.vision.camera);
  // R2's gripper is not commanded here: it may hold a plate (check_gripper_against_custody).
}

StationExecutor::~StationExecutor() = default;

void StationExecutor::log(const std::string& line) { trace_.push_back(fmt(now_s(), 3) + " " + line); }

hal::InstrumentInterface& StationExecutor::instrument(const std::string& name) { return *instruments_.at(name); }

void StationExecutor::teach_vl_handover(const std::string& name, const Pose& T_map_inst) {
  (void)lab_.instrument(name);  // throws on an unknown name
  T_map_inst_taught_[name] = T_map_inst;
}

void StationExecutor::assume_plate_in(const std::string& name) {
  (void)lab_.instrument(name);
  plate_held_ = false;
  plate_location_ = name;
}

void StationExecutor::assume_no_plate() {
  plate_held_ = false;
  plate_location_.clear();
}

bool StationExecutor::assume_plate_in_gripper() {
  link_.command_gripper(grip_command());
  link_.hold_for(0.6);
  plate_held_ = link_.status().gripper.grip_detected;
  plate_location_.clear();
  return plate_held_;
}

void StationExecutor::assume_plate_held_by_r2() {
  plate_held_ = true;
  plate_location_.clear();
}

std::string StationExecutor::check_gripper_against_custody(double settle_s) {
  constexpr double kPollS = 0.05;
  // Fresh states only: a network gripper reports a timeout until its first status arrives,
  // and fingers that lost their plate close on to their target before they say so.
  link_.hold_for(kPollS);
  hal::GripperState gs = link_.status().gripper;
  for (double waited = kPollS; (gs.fault || gs.busy) && waited < settle_s; waited += kPollS) {
    link_.hold_for(kPollS);
    gs = link_.status().gripper;
  }
  const std::string width = fmt(gs.width_m * 1e3) + " mm";
  const std::string custody =
      plate_held_ ? "custody says R2 holds the plate"
                  : "custody says R2 holds none (the plate is " +
                        (plate_location_.empty() ? std::string("nowhere known") : "in " + plate_location_) + ")";
  std::string m;
  if (gs.fault)
    m = std::string("R2's gripper reports a fault (") + hal::to_string(gs.fault_cause) + "), so what it holds is unknown; " + custody;
  else if (gs.grip_detected && !plate_held_)
    m = "R2's gripper reports a plate gripped (width " + width + ") but " + custody;
  else if (!gs.grip_detected && plate_held_)
    m = custody + " but R2's gripper reports no grip (width " + width + ")";
  custody_mismatch_ = m;
  log(m.empty() ? "custody agrees with R2's gripper (" + std::string(gs.grip_detected ? "gripped" : "no grip") + ", " + width + ")"
                : "custody mismatch: " + m);
  return m;
}

Pose StationExecutor::T_world_map_believed() { return base_.pose_estimate().T_map_base.inverse(); }

// A stream that went stale for a moment (a late packet burst on a network arm) stops the
// move where it is; the arm holds. Once the stream is back the move is planned again from
// where the arm stands. A stream that stays dead fails the move after the retries.
constexpr int kStaleMoveRetries = 2;
constexpr double kStaleRetryHoldS = 0.1;

bool StationExecutor::move_with_retries(const char* arm, const Pose& goal, const std::function<MoveStatus()>& move) {
  for (int attempt = 0;; ++attempt) {
    const MoveStatus s = move();
    if (s == MoveStatus::kArrived) return true;
    const bool retry = s == MoveStatus::kStaleStream && attempt < kStaleMoveRetries;
    log(std::string(arm) + " move ended " + to_string(s) + (retry ? ", trying it again" : ""));
    if (!retry) {
      last_move_failure_ = std::string(arm) + " move ended " + to_string(s);
      const ControllerStatus& st = link_.status();
      if (s == MoveStatus::kGripperFault)
        last_move_failure_ = std::string(arm) + " stopped where it was: its gripper faulted (" +
                             hal::to_string(st.gripper.fault_cause) + ") while it carried the plate";
      if (s == MoveStatus::kUnexpectedContact) {
        const bool r1 = std::string(arm) == "R1";
        const double left_m = ((r1 ? st.r1_state : st.r2_state).T_base_tcp.translation() - goal.translation()).norm();
        last_move_failure_ = std::string(arm) + " stopped on an unexpected contact, " + fmt(r1 ? st.r1_stop_force_n : st.r2_stop_force_n) +
                             " N, " + fmt(left_m * 1e3, 0) + " mm before its goal";
      }
      return false;
    }
    link_.hold_for(kStaleRetryHoldS);
  }
}

bool StationExecutor::move_r1(const Pose& goal, double tolerance_m) {
  return move_with_retries("R1", goal, [&] { return link_.move_r1(goal, tolerance_m); });
}

bool StationExecutor::move_r2(const Pose& goal, double tolerance_m) {
  return move_with_retries("R2", goal, [&] { return link_.move_r2(goal, tolerance_m); });
}

// What each arm carries through space, in its TCP frame (tool z points down, so "up" is -z).
geometry::ArmBody StationExecutor::r1_body() const {
  const double r = robot_.robot.probe_radius_m;
  geometry::ArmBody b;
  b.parts.push_back({Pose(Eigen::Translation3d(0, 0, -0.025)), Eigen::Vector3d(r, r, 0.025)});    // the probe below the fingers
  b.parts.push_back({Pose(Eigen::Translation3d(0, 0, -0.12)), Eigen::Vector3d(0.045, 0.045, 0.07)});  // fingers, wrist, camera
  return b;
}

geometry::ArmBody StationExecutor::r2_body(bool with_plate) const {
  const double h = robot_.robot.plate_height_m;
  geometry::ArmBody b;
  b.parts.push_back({Pose(Eigen::Translation3d(0, 0, -(0.5 * h + 0.05))), Eigen::Vector3d(0.03, 0.07, 0.05)});  // the gripper
  if (with_plate)
    b.parts.push_back({Pose::Identity(), Eigen::Vector3d(0.5 * robot_.robot.plate_length_m, 0.5 * robot_.robot.plate_width_m, 0.5 * h)});
  else
    b.parts.push_back({Pose::Identity(), Eigen::Vector3d(0.015, 0.055, 0.02)});  // the fingers
  return b;
}

geometry::CellPlanner StationExecutor::instrument_cell() {
  geometry::CellPlanner cell;
  if (current_station_.empty()) return cell;
  const auto& inst = lab_.instrument(lab_.station(current_station_).instrument);
  // The newest estimate: the touches', else the marker's (the touch targets come from it),
  // else where the robot believes the instrument stands.
  const Pose T_world_inst = T_world_inst_localised_ ? *T_world_inst_localised_ : T_world_map_believed() * inst.T_map_inst;
  for (std::size_t i = 0; i < inst.boxes.size(); ++i) {
    const auto& b = inst.boxes[i];
    cell.add_box({inst.name + " box " + std::to_string(i), T_world_inst * b.T_inst_box, 0.5 * b.size_m});
  }
  return cell;
}

bool StationExecutor::move_planned(const char* arm, const Pose& T_world_tcp) {
  // Every segment is checked before it is sent: up to a transfer height over the
  // instrument, across, then down, never through it nor through the other arm; a blocked
  // path goes higher, and with no height clear the motion is refused naming the obstacle.
  const bool r1 = std::string(arm) == "R1";
  last_move_failure_.clear();
  last_blocked_by_.clear();
  const auto t0 = std::chrono::steady_clock::now();
  geometry::CellPlanner cell = instrument_cell();
  const double instrument_top = cell.top_z();  // before the other arm joins the obstacles
  const ControllerStatus& st = link_.status();
  if (r1) cell.add_arm("R2", r2_body(plate_held_), robot_.robot.T_world_R2base * st.r2_state.T_base_tcp);
  else cell.add_arm("R1", r1_body(), robot_.robot.T_world_R1base * st.r1_state.T_base_tcp);
  const Pose T_world_base = r1 ? robot_.robot.T_world_R1base : robot_.robot.T_world_R2base;
  const Pose start = T_world_base * (r1 ? st.r1_state : st.r2_state).T_base_tcp;
  const double low = std::min(start.translation().z(), T_world_tcp.translation().z());
  const double transfer_z = std::isfinite(instrument_top) ? instrument_top + 0.05 : low;
  const double max_z = std::max(transfer_z, std::max(start.translation().z(), T_world_tcp.translation().z())) + 0.20;
  const geometry::ArmBody body = r1 ? r1_body() : r2_body(plate_held_);
  const geometry::PlannedPath path = cell.plan(body, start, T_world_tcp, transfer_z, max_z);
  const double plan_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  log(std::string("plan ") + arm + ": " + (path.ok ? std::to_string(path.waypoints.size()) + " legs" : "refused") + ", " +
      std::to_string(path.checks) + " checks, " + fmt(plan_ms, 3) + " ms" +
      (path.ok && path.transfer_z_m > transfer_z + 1e-9 ? ", over at " + fmt(path.transfer_z_m * 1e3, 0) + " mm" : ""));
  if (!path.ok) {
    auto mm = [](const Eigen::Vector3d& p) { return "(" + fmt(p.x() * 1e3, 0) + ", " + fmt(p.y() * 1e3, 0) + ", " + fmt(p.z() * 1e3, 0) + ") mm"; };
    last_move_failure_ = std::string(arm) + "'s path from " + mm(start.translation()) + " to " + mm(T_world_tcp.translation()) +
                         " (world) is blocked by " + path.blocked_by + " at every transfer height up to " + fmt(max_z * 1e3, 0) +
                         " mm: the motion was refused";
    last_blocked_by_ = path.blocked_by;
    log(last_move_failure_);
    return false;
  }
  const Pose T_base_world = T_world_base.inverse();
  for (std::size_t i = 0; i < path.waypoints.size(); ++i) {
    const bool last = i + 1 == path.waypoints.size();
    const Pose goal = T_base_world * path.waypoints[i];
    if (!(r1 ? move_r1(goal, last ? 0.0005 : 0.002) : move_r2(goal, last ? 0.001 : 0.002))) return false;
  }
  return true;
}

bool StationExecutor::move_r1_safely(const Pose& T_world_tcp) { return move_planned("R1", T_world_tcp); }

bool StationExecutor::move_r2_safely(const Pose& T_R2_0_goal, const Visit& v, const std::vector<Pose>& then) {
  // R2's whole handover (the approach, into the nest, the retreat) must stay clear of R1,
  // which may still stand by the instrument after its touches: if not, R1 parks first.
  {
    geometry::CellPlanner r1_only;
    r1_only.add_arm("R1", r1_body(), robot_.robot.T_world_R1base * link_.status().r1_state.T_base_tcp);
    const Pose& T_world_R2_0 = robot_.robot.T_world_R2base;
    Pose from = T_world_R2_0 * link_.status().r2_state.T_base_tcp;
    std::vector<Pose> legs{T_R2_0_goal};
    legs.insert(legs.end(), then.begin(), then.end());
    for (const Pose& leg : legs) {
      // With the plate on every leg: a pick's retreat carries it, a place's approach does.
      const geometry::SegmentCheck c = r1_only.check_segment(r2_body(true), from, T_world_R2_0 * leg);
      from = T_world_R2_0 * leg;
      if (c.clear) continue;
      log("R1 is in the way of R2's handover at " + v.inst->name + ": R1 parks first");
      if (!move_r1_safely(robot_.robot.T_world_R1base * geometry::make_pose(down(), kHomeTcp))) return false;
      break;
    }
  }
  return move_planned("R2", robot_.robot.T_world_R2base * T_R2_0_goal);
}

bool StationExecutor::park_arms(bool keep_r2_high) {
  const Pose home1 = robot_.robot.T_world_R1base * geometry::make_pose(down(), kHomeTcp);
  auto park_r2 = [&] {
    const Pose r2_now = link_.status().r2_state.T_base_tcp;
    Pose target = geometry::make_pose(down(), kHomeTcp);
    if (keep_r2_high) {
      target = r2_now;
      target.translation().z() = std::max(target.translation().z(), 0.40);
    } else if ((r2_now.translation() - target.translation()).norm() <= 0.002) {
      return true;
    }
    return move_planned("R2", robot_.robot.T_world_R2base * target);
  };
  if (move_r1_safely(home1)) return park_r2();
  // R2 (with the plate, over the instrument R1 touched) in R1's way: R2 goes first.
  if (last_blocked_by_ != "R2") {
    (void)park_r2();
    return false;
  }
  log("R2 is in R1's way: R2 parks first");
  const bool r2_ok = park_r2();
  return move_r1_safely(home1) && r2_ok;
}

std::string StationExecutor::stop_cause() const {
  const int s = stop_requested();
  if (s == kStopByOperator) return operator_abort_cause_.empty() ? std::string("aborted by the operator") : operator_abort_cause_;
  const std::string name = s == SIGINT ? "SIGINT" : s == SIGTERM ? "SIGTERM" : s == SIGHUP ? "SIGHUP" : "signal " + std::to_string(s);
  return "interrupted (" + name + ")";
}

bool StationExecutor::wait_for_base(std::string& error) {
  for (;;) {
    if (stop_requested()) {
      error = stop_cause() + " while the base drove";
      return false;
    }
    const hal::BaseMotion m = base_.motion();
    if (m.state == hal::BaseMotionState::kArrived) return true;
    if (m.state != hal::BaseMotionState::kMoving) {
      error = std::string("the base's motion ended ") + hal::to_string(m.state);
      if (m.failure_text()[0] != '\0') error += std::string(": ") + m.failure_text();
      return false;
    }
    // The arms hold while it drives; look again when the base expects to be there, and
    // at least every 0.1 s while R2 carries a plate: its gripper is watched all the way.
    const double left_s = static_cast<double>(m.expected_end_ns - link_.now_ns()) * 1e-9;
    link_.hold_for(std::clamp(left_s, 0.0, plate_held_ ? 0.1 : 1.0));
    if (const hal::GripperState gs = link_.status().gripper; plate_held_ && gs.fault) {
      error = std::string("R2's gripper faulted (") + hal::to_string(gs.fault_cause) +
              ") while the base drove with the plate: the plate is taken to be still in R2";
      return false;
    }
  }
}

StationEvent StationExecutor::job_navigate(Visit& v) {
  if (!park_arms(false)) {
    v.error = "the arms could not park before driving";
    return StationEvent::kStepFailed;
  }
  const hal::BaseRequestStatus r = base_.navigate_to(v.station->name);
  if (r != hal::BaseRequestStatus::kAccepted) {
    v.error = "the base refused to drive to " + v.station->name + ": " + hal::to_string(r);
    return StationEvent::kStepFailed;
  }
  T_world_inst_localised_.reset();  // the base moved: what the touches found no longer holds
  if (!wait_for_base(v.error)) return StationEvent::kStepFailed;
  current_station_ = v.station->name;
  return StationEvent::kStepDone;
}

StationEvent StationExecutor::job_dock(Visit& v) {
  const std::string marker = v.station->vl_marker.empty() ? v.station->name : v.station->vl_marker;
  const hal::BaseRequestStatus r = base_.dock_at(marker);
  if (r != hal::BaseRequestStatus::kAccepted) {
    v.error = "the base refused to dock at " + marker + ": " + hal::to_string(r);
    return StationEvent::kStepFailed;
  }
  T_world_inst_localised_.reset();
  if (!wait_for_base(v.error)) return StationEvent::kStepFailed;
  current_station_ = v.station->name;
  return StationEvent::kStepDone;
}

StationEvent StationExecutor::job_localize_marker(Visit& v, bool search) {
  const auto& inst = *v.inst;
  const Pose T_world_R1_0 = robot_.robot.T_world_R1base;
  const Pose T_R1_0_world = T_world_R1_0.inverse();
  const auto memory = marker_memory_.find(v.station->name);
  const Pose T_map_marker_prior = memory != marker_memory_.end() ? memory->second : inst.T_map_inst * inst.T_inst_marker;
  const Pose prior = T_R1_0_world * T_world_map_believed() * T_map_marker_prior;
  const Eigen::Vector3d level_axis = T_R1_0_world.linear() * Eigen::Vector3d::UnitZ();
  const Pose X = robot_.robot.T_R1tool_cam;

  // One look from above `aim` (+ offset): capture n frames, detect and filter on the job thread.
  auto look = [&](const Pose& aim, const Eigen::Vector3d& offset, int n) -> std::optional<Pose> {
    Pose T_R1_0_cam = aim * geometry::make_pose(down(), Eigen::Vector3d(0, 0, robot_.vision.standoff_m));
    T_R1_0_cam.translation() += offset;
    if (!move_r1_safely(T_world_R1_0 * T_R1_0_cam * X.inverse())) return std::nullopt;
    std::vector<cv::Mat> frames;
    std::vector<Pose> tool_poses;
    for (int k = 0; k < n; ++k) {
      link_.hold_for(1.0 / kFrameRateHz);
      hal::CameraFrame frame;
      if (camera_.capture(frame, 200'000'000) != hal::ReturnType::kOk) continue;  // a lost frame: the filter copes
      if (frame.width_px != camera_model_.size.width || frame.height_px != camera_model_.size.height) {
        v.error = "camera frames are " + std::to_string(frame.width_px) + "x" + std::to_string(frame.height_px) +
                  " px but vision.camera (or vision.calibration_file) is for " + std::to_string(camera_model_.size.width) +
                  "x" + std::to_string(camera_model_.size.height);
        return std::nullopt;
      }
      const cv::Mat view(frame.height_px, frame.width_px, CV_8UC1, const_cast<std::uint8_t*>(frame.pixels.data()),
                         static_cast<std::size_t>(frame.stride_bytes));
      // R1's pose when the frame was exposed, not when it reached us: a stream camera's
      // frame is tens of ms old on arrival.
      std::string why;
      const std::optional<Pose> T_R1_0_tool = link_.r1_tcp_at(frame.header.stamp_ns, why);
      if (!T_R1_0_tool) {
        v.error = "camera frame " + std::to_string(frame.header.sequence) + " has no R1 pose at its exposure: " + why +
                  " (does the camera stamp on the controller's clock?)";
        return std::nullopt;
      }
      frames.push_back(view.clone());
      tool_poses.push_back(*T_R1_0_tool);
    }
    // The filter's consensus needs a majority of the view's frames: an estimate from the
    // one frame a freezing camera let through is not one (the search looks again).
    const int min_frames = std::max(1, n / 2 + 1);
    if (static_cast<int>(frames.size()) < min_frames) {
      log("marker view: " + std::to_string(frames.size()) + " of " + std::to_string(n) + " frames came");
      return std::nullopt;
    }
    // The job owns everything it reads (a job that outlives its wait must not reach this frame).
    std::optional<std::optional<Pose>> estimate = link_.run_job(
        jobs_,
        [frames = std::move(frames), tool_poses = std::move(tool_poses), X, prior, level_axis, min_frames,
         marker_id = inst.marker_id, marker_size_m = inst.marker_size_m,
         detector = detectors_.at(inst.marker_family.empty() ? robot_.vision.dictionary : inst.marker_family),
         camera_model = camera_model_]() -> std::optional<Pose> {
          geometry::PoseFilterOptions fo;
          fo.level_z = true;
          fo.level_axis = level_axis;
          fo.min_inliers = min_frames;
          geometry::PoseFilter filter(fo);
          std::vector<geometry::marker::MarkerObservation> track;
          const std::map<int, double> sizes{{marker_id, marker_size_m}};
          for (std::size_t k = 0; k < frames.size(); ++k) {
            const std::map<int, Pose> priors{{marker_id, (tool_poses[k] * X).inverse() * prior}};
            auto obs = track.empty() ? std::vector<geometry::marker::MarkerObservation>{}
                                     : detector->track(frames[k], camera_model, sizes, track, priors);
            if (obs.empty()) obs = detector->detect(frames[k], camera_model, sizes, cv::Rect(), priors);
            for (const auto& o : obs)
              if (o.id == marker_id && o.has_pose) {
                filter.add(tool_poses[k] * X * o.T_cam_marker);
                track = {o};
              }
          }
          const geometry::PoseFilterResult r = filter.estimate();
          if (r.status != geometry::PoseFilterStatus::kOk) return std::nullopt;
          return r.mean;
        },
        robot_.jobs.detect_per_frame_s * n);
    if (!estimate) {
      v.error = "the marker detection job did not finish within " + fmt(ControllerLink::kJobWallTimeoutS, 0) +
                " s (the job thread is stuck)";
      return std::nullopt;
    }
    return *estimate;
  };

  std::optional<Pose> found;
  if (!search) {
    found = look(prior, Eigen::Vector3d::Zero(), robot_.vision.frames_per_estimate);
    if (!v.error.empty()) return StationEvent::kStepFailed;
    if (!found) {
      log("marker " + std::to_string(inst.marker_id) + " not found");
      return StationEvent::kMarkerNotFound;
    }
  } else {
    for (std::size_t i = 0; i < robot_.vision.search_offsets_m.size() && !found; ++i) {
      log("marker search view " + std::to_string(i + 1));
      if (look(prior, robot_.vision.search_offsets_m[i], 1))
        found = look(prior, robot_.vision.search_offsets_m[i], robot_.vision.frames_per_estimate);
      if (!v.error.empty()) return StationEvent::kStepFailed;
    }
    if (!found) return StationEvent::kSearchExhausted;
  }
  v.T_R1_0_marker = found;
  // The planner's instrument from here on (the touch targets come from this estimate).
  T_world_inst_localised_ = robot_.robot.T_world_R1base * *found * inst.T_inst_marker.inverse();
  const Pose T_map_marker = T_world_map_believed().inverse() * T_world_R1_0 * *found;
  const bool docked = strategy_ != Strategy::kCv;
  // Before the memory takes this look (`memory` points into the map).
  const double from_memory_m = memory != marker_memory_.end() ? geometry::translation_error(T_map_marker, memory->second) : 0.0;
  const bool moved = docked && memory != marker_memory_.end() && from_memory_m > lab_.marker_moved_threshold_m;
  marker_memory_[v.station->name] = T_map_marker;
  if (moved) {
    touch_memory_.erase(v.station->name);  // the touch pose is stale: touch again
    log("instrument moved: marker " + fmt(from_memory_m * 1e3) + " mm from memory");
    return StationEvent::kInstrumentMoved;
  }
  // Touched before and the marker agrees with memory: the touch pose, held relative to the
  // marker, goes on this look, so a base that docked a little differently (or an
  // instrument nudged by less than the threshold) is followed by the camera.
  const auto touched = touch_memory_.find(v.station->name);
  if (strategy_ == Strategy::kCvTf && lab_.localize == config::LocalizeMode::kOnChange && memory != marker_memory_.end() &&
      touched != touch_memory_.end()) {
    v.T_R1_0_inst = *found * touched->second;
    T_world_inst_localised_ = robot_.robot.T_world_R1base * *v.T_R1_0_inst;
    log("instrument known: marker " + fmt(from_memory_m * 1e3) + " mm from memory, the touch pose is placed on this look");
    return StationEvent::kPoseConfirmed;
  }
  return StationEvent::kStepDone;
}

StationEvent StationExecutor::job_touch(Visit& v, bool retry) {
  const auto& inst = *v.inst;
  // Touching without the probe tool firmly in R1's gripper would put the arm itself on the instrument.
  if (const hal::GripperState tool = link_.status().r1_gripper; tool.fault || !tool.grip_detected) {
    v.error = tool.fault ? std::string("R1's gripper is faulted (") + hal::to_string(tool.fault_cause) + ")"
                         : "R1's gripper does not hold the probe tool (width " + fmt(tool.width_m * 1e3, 1) + " mm)";
    return StationEvent::kStepFailed;
  }
  const Pose T_R1_0_world = robot_.robot.T_world_R1base.inverse();
  TouchLocalizerOptions o;
  o.plan = inst.touch;
  o.standoff_m = robot_.touch.standoff_m;
  o.approach_speed_mps = robot_.touch.approach_speed_mps;
  o.max_retouch_rounds = 0;  // the station machine drives re-touches
  o.touch_attempts = limits_.touch_attempts;
  o.solve = false;           // the solve runs below, as a non-RT job
  o.probe_radius_m = robot_.robot.probe_radius_m;
  // One touch through the RT thread: the plan is in the robot's world frame, the routine
  // works in R1's base frame.
  auto touch = [&](const Eigen::Vector3d& point_world, const Eigen::Vector3d& normal_world, double standoff_m,
                   double speed_mps, bool) {
    const Eigen::Vector3d n = normal_world.normalized();
    Pose T_world_standoff = Pose::Identity();
    T_world_standoff.linear() = down();
    T_world_standoff.translation() = point_world + n * (robot_.robot.probe_radius_m + standoff_m);
    TouchRequest request;
    request.T_base_standoff = T_R1_0_world * T_world_standoff;
    request.approach_direction_base = T_R1_0_world.linear() * (-n);
    request.approach_speed_mps = speed_mps;
    request.max_travel_m = robot_.touch.max_travel_m;
    request.retract_distance_m = robot_.touch.retract_m;
    return link_.touch_r1(request);
  };
  TouchLocalizer localizer(touch, [this] { return now_s(); }, o);
  localizer.transfer = [this](const Pose& T_world_tcp) { (void)move_r1_safely(T_world_tcp); };
  auto planned_face = std::make_shared<int>(0);
  localizer.after_touch = [this, planned_face](int index, const TouchResult& r) {
    if (r.failure != TouchFailure::kNone) {
      log("touch " + std::to_string(index) + " failed: " + to_string(r.failure) + ", trying it again");
      return;
    }
    const Eigen::Vector3d p = r.contact_point_base * 1e3;
    log("contact " + std::to_string(index) + " face " + std::to_string(*planned_face) + ": probe centre (" + fmt(p.x(), 3) +
        ", " + fmt(p.y(), 3) + ", " + fmt(p.z(), 3) + ") mm in R1's base at t=" +
        fmt(static_cast<double>(r.contact_stamp_ns) * 1e-9, 3) + " s, peak force " + fmt(r.peak_force_n, 2) + " N");
  };
  localizer.before_touch = [this, planned_face](int, const geometry::PlannedTouch& t, bool) {
    *planned_face = t.face;
    if (hooks_.before_touch) hooks_.before_touch(t);
  };
  if (!retry || !v.touched) {
    const Pose T_world_corner_prior = robot_.robot.T_world_R1base * *v.T_R1_0_marker * inst.T_inst_marker.inverse();
    v.touch = localizer.localize(T_world_corner_prior);
    v.touched = true;
    v.face_retries = {};
  } else {
    localizer.adopt_plan(v.touch);
    localizer.retouch(v.touch, v.retouch_faces);
  }
  if (hooks_.after_touches) hooks_.after_touches();
  v.retouch_faces = {};
  if (v.touch.touch_failure == TouchFailure::kNone) {
    auto solved = link_.run_job(
        jobs_, [contacts = v.touch.contacts, solver = o.solver] { return geometry::solve_touch_localization(contacts, solver); },
        robot_.jobs.solve_s);
    if (!solved) {
      v.error = "the pose solving job did not finish within " + fmt(ControllerLink::kJobWallTimeoutS, 0) +
                " s (the job thread is stuck)";
      return StationEvent::kStepFailed;
    }
    v.touch.result = std::move(*solved);
    v.touch.ok = v.touch.result.ok();
    const geometry::LocalizationResult& sr = v.touch.result;
    double worst_mm = 0.0;
    for (int i = 0; i < v.touch.contacts.count; ++i)
      worst_mm = std::max(worst_mm, std::abs(sr.residuals_m[static_cast<std::size_t>(i)]) * 1e3);
    const Eigen::Vector3d c = sr.T_ref_inst.translation() * 1e3;
    const double yaw_deg = std::atan2(sr.T_ref_inst.linear()(1, 0), sr.T_ref_inst.linear()(0, 0)) * 180.0 / 3.14159265358979323846;
    log("solve: " + std::string(sr.ok() ? "ok" : geometry::error_code(sr.error)) + ", " + std::to_string(v.touch.contacts.count) +
        " contacts, residual rms " + fmt(sr.rms_residual_m * 1e3, 4) + " mm, max " + fmt(worst_mm, 4) + " mm, outliers " +
        std::to_string(sr.outlier_count) + "; corner (" + fmt(c.x(), 3) + ", " + fmt(c.y(), 3) + ", " + fmt(c.z(), 3) +
        ") mm, yaw " + fmt(yaw_deg, 3) + " deg, tilt " + fmt(sr.tilt_rad * 180.0 / 3.14159265358979323846, 3) +
        " deg in R1's base");
  }
  const geometry::LocalizationResult& r = v.touch.result;
  if (v.touch.touch_failure != TouchFailure::kNone) {
    v.last_fault = std::string("touch failed: ") + to_string(v.touch.touch_failure) + " on face " + std::to_string(v.touch.failed_face);
    log(v.last_fault);
    v.retouch_faces[static_cast<std::size_t>(std::max(1, v.touch.failed_face) - 1)] = true;
    v.touch.touch_failure = TouchFailure::kNone;
    return StationEvent::kTouchRetry;
  }
  if (r.ok() && r.outlier_count > 0) {
    v.retouch_faces = r.retouch_face;
    log("touch outliers: " + std::to_string(r.outlier_count));
    return StationEvent::kTouchRetry;
  }
  if (!r.ok()) {
    const int face = r.error_face;
    log(std::string("touch solve: ") + geometry::error_code(r.error));
    if (face >= 1 && face <= 3 && v.face_retries[static_cast<std::size_t>(face - 1)]++ < limits_.solve_face_retries) {
      // An ambiguous outlier names every face that could hold it; other errors name one.
      v.retouch_faces = r.retouch_face;
      v.retouch_faces[static_cast<std::size_t>(face - 1)] = true;
      return StationEvent::kTouchRetry;
    }
    v.touched = false;
    return StationEvent::kResidualHigh;
  }
  if (r.rms_residual_m > lab_.residual_threshold_m) {
    log("touch residual " + fmt(r.rms_residual_m * 1e3, 3) + " mm too high");
    v.touched = false;
    return StationEvent::kResidualHigh;
  }
  v.T_R1_0_inst = r.T_ref_inst;
  T_world_inst_localised_ = robot_.robot.T_world_R1base * r.T_ref_inst;
  if (v.T_R1_0_marker) touch_memory_[v.station->name] = v.T_R1_0_marker->inverse() * r.T_ref_inst;
  return StationEvent::kStepDone;
}

StationEvent StationExecutor::job_solve(Visit& v) {
  const auto& inst = *v.inst;
  const Pose T_world_map = T_world_map_believed();
  const Pose T_world_R1_0 = robot_.robot.T_world_R1base;
  const auto taught = T_map_inst_taught_.find(inst.name);
  const Pose T_map_inst_vl = taught != T_map_inst_taught_.end() ? taught->second : inst.T_map_inst;
  const std::optional<Pose> T_R1_0_marker = v.T_R1_0_marker, T_R1_0_inst = v.T_R1_0_inst;
  const std::optional<Pose> handover = link_.run_job(
      jobs_,
      [strategy = strategy_, T_world_map, T_world_R1_0, T_map_inst_vl, T_R1_0_marker, T_R1_0_inst,
       T_inst_marker = inst.T_inst_marker, T_inst_handover = inst.T_inst_handover]() -> Pose {
        switch (strategy) {
          case Strategy::kVl: return T_world_map * T_map_inst_vl * T_inst_handover;  // taught at commissioning
          case Strategy::kCv: return T_world_R1_0 * *T_R1_0_marker * T_inst_marker.inverse() * T_inst_handover;
          case Strategy::kCvTf: return T_world_R1_0 * *T_R1_0_inst * T_inst_handover;
        }
        return Pose::Identity();
      },
      robot_.jobs.solve_s);
  if (!handover) {
    v.error = "the handover solving job did not finish within " + fmt(ControllerLink::kJobWallTimeoutS, 0) + " s";
    return StationEvent::kStepFailed;
  }
  v.T_world_handover = *handover;
  return StationEvent::kStepDone;
}

geometry::HandoverPoses StationExecutor::r2_handover_tcp_targets(const Visit& v) const {
  geometry::HandoverPoses seats;
  geometry::plan_handover(robot_.robot.T_world_R2base.inverse() * v.T_world_handover, v.inst->approach, seats);
  // TCP target: the plate centre above each seat pose, gripper pointing down.
  const double half_height = 0.5 * robot_.robot.plate_height_m;
  auto tcp_for = [&](const Pose& seat) { return seat * Eigen::Translation3d(0, 0, half_height) * Pose(down()); };
  geometry::HandoverPoses tcp;
  tcp.T_R2_0_approach = tcp_for(seats.T_R2_0_approach);
  tcp.T_R2_0_insertion = tcp_for(seats.T_R2_0_insertion);
  tcp.T_R2_0_handover = tcp_for(seats.T_R2_0_handover);
  tcp.T_R2_0_retreat = tcp_for(seats.T_R2_0_retreat);
  return tcp;
}

bool StationExecutor::insert_plate(Visit& v, const geometry::HandoverPoses& tcp) {
  if (!link_.status().r2_state.has_measured_wrench) {
    // R2's robot reports no force: by position to the release height, as commissioned.
    if (move_r2(tcp.T_R2_0_insertion, 0.0005)) return true;
    v.error = "R2 could not reach the handover pose (" + last_move_failure_ + ")";
    return false;
  }
  const config::InsertionConfig& ins = robot_.insertion;
  const Eigen::Vector3d slide = (tcp.T_R2_0_handover.translation() - tcp.T_R2_0_approach.translation()).normalized();
  Pose past_the_seat = tcp.T_R2_0_handover;
  past_the_seat.translation() += slide * ins.search_m;
  const MoveStatus s = link_.insert_r2(past_the_seat, ins.seat_force_n, ins.speed_mps);
  const ControllerStatus& st = link_.status();
  // How far short of the expected seat R2 stopped (negative: past it).
  const double short_m = (tcp.T_R2_0_handover.translation() - st.r2_state.T_base_tcp.translation()).dot(slide);
  const double lip_m = v.inst->nest.lip_m;
  if (s == MoveStatus::kContact && short_m <= 0.5 * lip_m) {
    log("R2 felt the seat " + fmt(-short_m * 1e3, 2) + " mm from where it expected it (" + fmt(st.r2_stop_force_n, 1) + " N)");
    return true;
  }
  if (s == MoveStatus::kContact)
    v.error = "R2 blocked " + fmt(short_m * 1e3, 1) + " mm before the seat in " + v.inst->name + ", " + fmt(st.r2_stop_force_n, 1) +
              " N (the nest's lip is " + fmt(lip_m * 1e3, 1) + " mm high): the plate is kept";
  else if (s == MoveStatus::kArrived)
    v.error = "R2 felt no seat in " + v.inst->name + " down to " + fmt(ins.search_m * 1e3, 1) +
              " mm below where it expected it: the plate is kept";
  else
    v.error = std::string("R2's insertion into ") + v.inst->name + " ended " + to_string(s) + ": the plate is kept";
  log(v.error);
  if (s == MoveStatus::kContact || s == MoveStatus::kArrived) (void)move_r2(tcp.T_R2_0_approach, 0.002);
  return false;
}

StationEvent StationExecutor::job_place(Visit& v, StepRecord& rec) {
  auto& device = instrument(v.inst->name);
  if (!plate_held_) {
    v.error = "no plate in the gripper to place";
    return StationEvent::kStepFailed;
  }
  if (const auto e = device.prepare_for_input(); e != hal::InstrumentError::kNone) {
    v.error = std::string("instrument ") + v.inst->name + " refused PrepareForInput (" + hal::to_string(e) + ") in state " +
              hal::to_string(device.status().state);
    return StationEvent::kStepFailed;
  }
  const geometry::HandoverPoses tcp = r2_handover_tcp_targets(v);
  if (!move_r2_safely(tcp.T_R2_0_approach, v, {tcp.T_R2_0_insertion, tcp.T_R2_0_retreat})) {
    v.error = "R2 could not reach the handover pose (" + last_move_failure_ + ")";
    return StationEvent::kStepFailed;
  }
  if (!insert_plate(v, tcp)) return StationEvent::kStepFailed;  // the plate never left R2
  link_.command_gripper(open_command());
  link_.hold_for(0.4);
  // The plate is let go only when the gripper says it opened: a faulted or silent gripper
  // (a Modbus timeout, a lost link) still holds it, and custody stays with R2.
  if (const hal::GripperState gs = link_.status().gripper; gs.fault || gs.grip_detected) {
    v.error = gs.fault ? std::string("R2's gripper is faulted (") + hal::to_string(gs.fault_cause) + ") at the release in " +
                             v.inst->name + ": the plate is taken to be still in R2"
                       : "R2's gripper did not open at the release in " + v.inst->name + ": it still reports the plate gripped";
    (void)device.report_fault();
    return StationEvent::kStepFailed;
  }
  plate_held_ = false;
  plate_location_ = v.inst->name;
  rec.outcome = StepOutcome::kPlaced;
  (void)move_r2(tcp.T_R2_0_retreat, 0.002);
  // The instrument's own sensor says whether a plate sits in its nest.
  const hal::InstrumentError delivered = device.labware_delivered();
  if (delivered != hal::InstrumentError::kNone) {
    (void)device.report_fault();
    v.error = "instrument " + v.inst->name + " does not confirm the plate after the placement (" +
              hal::to_string(delivered) + ")";
    log("placed at " + v.inst->name + ": not confirmed");
    return StationEvent::kStepDone;  // R2 has retracted; the step is marked failed
  }
  log("placed at " + v.inst->name);
  if (v.inst->kind == config::InstrumentKind::kDiscard) plate_location_.clear();  // into the bin
  return StationEvent::kStepDone;
}

StationEvent StationExecutor::job_pick(Visit& v, StepRecord& rec) {
  auto& device = instrument(v.inst->name);
  if (plate_held_ || plate_location_ != v.inst->name) {
    v.error = "no plate in " + v.inst->name + " to pick";
    return StationEvent::kStepFailed;
  }
  if (const auto e = device.prepare_for_output(); e != hal::InstrumentError::kNone) {
    v.error = std::string("instrument ") + v.inst->name + " refused PrepareForOutput (" + hal::to_string(e) +
              ") in state " + hal::to_string(device.status().state);
    return StationEvent::kStepFailed;
  }
  // Opened only with custody empty and the gripper agreeing: a plate it reports is never let go.
  if (const hal::GripperState gs = link_.status().gripper; gs.grip_detected || gs.fault) {
    v.error = gs.fault ? std::string("R2's gripper is faulted (") + hal::to_string(gs.fault_cause) + ") before the pick in " +
                             v.inst->name + ": not opened"
                       : "R2's gripper reports a plate gripped (width " + fmt(gs.width_m * 1e3) +
                             " mm) though custody says it holds none: not opened before the pick in " + v.inst->name;
    return StationEvent::kStepFailed;
  }
  const geometry::HandoverPoses tcp = r2_handover_tcp_targets(v);
  link_.command_gripper(open_command());
  if (!move_r2_safely(tcp.T_R2_0_approach, v, {tcp.T_R2_0_handover, tcp.T_R2_0_retreat}) ||
      !move_r2(tcp.T_R2_0_handover, 0.0005)) {
    v.error = "R2 could not reach the plate (" + last_move_failure_ + ")";
    return StationEvent::kStepFailed;
  }
  link_.command_gripper(grip_command());
  link_.hold_for(0.6);
  const hal::GripperState gs = link_.status().gripper;
  if (gs.fault) {
    v.error = std::string("R2's gripper is faulted (") + hal::to_string(gs.fault_cause) + ")";
    return StationEvent::kStepFailed;
  }
  if (!gs.grip_detected) {
    v.error = "grip not detected on the plate in " + v.inst->name;
    return StationEvent::kStepFailed;
  }
  plate_held_ = true;
  plate_location_.clear();
  rec.outcome = StepOutcome::kPicked;
  (void)move_r2(tcp.T_R2_0_retreat, 0.002);
  if (const auto e = device.labware_removed(); e != hal::InstrumentError::kNone)
    log(std::string("instrument ") + v.inst->name + " refused LabwareRemoved (" + hal::to_string(e) + ")");
  log("picked from " + v.inst->name);
  return StationEvent::kStepDone;
}

StationEvent StationExecutor::job_retract(Visit&) {
  (void)park_arms(true);
  return StationEvent::kStepDone;
}

void StationExecutor::job_safe_stop(Visit& v, StepRecord& rec) {
  // R1 out of the way; R2 keeps the plate if it has one (held, parked above the base).
  (void)park_arms(true);
  rec.outcome = StepOutcome::kSafeStop;
  log("SAFE STOP at " + v.station->name + (plate_held_ ? " (plate held by R2)" : ""));
}

StationEvent StationExecutor::run_job(StationJob job, Visit& v, StepRecord& rec) {
  switch (job) {
    case StationJob::kNavigate: return job_navigate(v);
    case StationJob::kDockVl: return job_dock(v);
    case StationJob::kLocalizeMarker: return job_localize_marker(v, false);
    case StationJob::kMarkerSearch: return job_localize_marker(v, true);
    case StationJob::kTouch:  // a re-touch when the last touch job named faces
      return job_touch(v, v.retouch_faces[0] || v.retouch_faces[1] || v.retouch_faces[2]);
    case StationJob::kSolvePose: return job_solve(v);
    case StationJob::kPlacePlate: return job_place(v, rec);
    case StationJob::kPickPlate: return job_pick(v, rec);
    case StationJob::kRetract: return job_retract(v);
    case StationJob::kSafeStop:
    case StationJob::kNone: break;
  }
  return StationEvent::kStepDone;
}

StepRecord StationExecutor::run_instrument(const config::ProtocolStep&, Visit& v, StepRecord rec) {
  auto& device = instrument(v.inst->name);
  if (const auto e = device.start_run(); e != hal::InstrumentError::kNone) {
    rec.error = std::string("instrument ") + v.inst->name + " refused Run (" + hal::to_string(e) + ") in state " +
                hal::to_string(device.status().state);
    rec.duration_s = now_s() - rec.start_s;
    return rec;
  }
  // The arms hold while it runs; look again when it expects to be done.
  for (hal::InstrumentStatus s = device.status(); s.busy && !stop_requested(); s = device.status()) {
    const double left_s = s.busy_until_ns > 0 ? static_cast<double>(s.busy_until_ns - link_.now_ns()) * 1e-9 : 1.0;
    link_.hold_for(std::clamp(left_s, 0.0, 1.0));
  }
  rec.ok = device.status().state == hal::InstrumentState::kLoaded;
  if (stop_requested()) rec.error = stop_cause() + " while " + v.inst->name + " ran";
  else if (!rec.ok) rec.error = std::string("instrument ") + v.inst->name + " ended its run " + hal::to_string(device.status().state);
  rec.outcome = StepOutcome::kRan;
  rec.phases.push_back({"Run", now_s() - rec.start_s});
  rec.duration_s = now_s() - rec.start_s;
  log("ran " + v.inst->name);
  return rec;
}

std::string to_text(const Progress& p) {
  return "run " + std::to_string(p.run) + "  " + p.station + "  " + config::to_string(p.action) + "  " + p.state + "  t=" + fmt(p.t_s) + " s";
}

StepRecord StationExecutor::do_step(const config::ProtocolStep& step, int run_index, const ProgressFn& progress) {
  StepRecord rec;
  rec.run = run_index;
  rec.station = step.station;
  rec.action = step.action;
  rec.strategy = strategy_;
  rec.start_s = now_s();
  const config::StationConfig& station = lab_.station(step.station);
  rec.instrument = station.instrument;
  if (!custody_mismatch_.empty()) {  // nothing moves until the operator resolves it
    rec.ok = false;
    rec.outcome = StepOutcome::kRefused;
    rec.error = "refused to move: " + custody_mismatch_ + "; resolve the custody first";
    return rec;
  }
  Visit v;
  v.station = &station;
  v.inst = &lab_.instrument(station.instrument);
  auto report = [&](const std::string& state) {
    if (progress) progress(Progress{run_index + 1, step.station, rec.action, state, now_s()});
  };
  if (step.action == config::StepAction::kRun) {
    report("Run");
    return run_instrument(step, v, rec);
  }
  v.action = step.action == config::StepAction::kPlace ? StationAction::kPlace : StationAction::kPick;
  auto [memory, out] = station_start(strategy_, v.action, limits_, lab_.cv_tf_docks);
  StationJob job = out.job;
  while (memory.state != StationState::kDone && memory.state != StationState::kSafeStop) {
    if (stop_requested()) {  // between jobs: the last motion has ended
      v.error = stop_cause() + " in " + to_string(memory.state);
      memory.safe_stop_state = memory.state;
      memory.state = StationState::kSafeStop;
      break;
    }
    report(to_string(memory.state));
    const double t0 = now_s();
    const StationState state = memory.state;
    const StationEvent event = run_job(job, v, rec);
    // A failed placement still returns step_done so R2 retracts; v.error marks the step failed.
    rec.phases.push_back({to_string(state), now_s() - t0});
    log(std::string(to_string(state)) + " -> " + to_string(event));
    auto [next, o] = station_step(memory, event);
    if (o.recovery != Recovery::kNone) {
      rec.recoveries.push_back(to_string(o.recovery));
      log(std::string("recovery: ") + to_string(o.recovery) + " (after " + to_string(event) + " in " + to_string(state) + ")" +
          (v.last_fault.empty() ? "" : ": " + v.last_fault));
    }
    memory = next;
    job = o.job;
  }
  // A visit that failed forgets the instrument's touch pose: the next one touches.
  if (memory.state == StationState::kSafeStop || !v.error.empty()) touch_memory_.erase(v.station->name);
  if (memory.state == StationState::kSafeStop) {
    job_safe_stop(v, rec);
    rec.ok = false;
    if (v.error.empty())
      v.error = std::string("unrecoverable in ") + to_string(memory.safe_stop_state) + ": " + to_string(memory.safe_stop_cause) +
                (v.last_fault.empty() ? "" : " (last: " + v.last_fault + ")");
  } else {
    rec.ok = v.error.empty();
  }
  rec.error = v.error;
  rec.duration_s = now_s() - rec.start_s;
  return rec;
}

RunRecord StationExecutor::run_protocol(int run_index, const ProgressFn& progress, const StepJudge& judge) {
  return run_steps(lab_.protocol, run_index, progress, judge);
}

RunRecord StationExecutor::run_steps(const std::vector<config::ProtocolStep>& steps, int run_index,
                                     const ProgressFn& progress, const StepJudge& judge) {
  RunRecord run;
  run.index = run_index;
  const double t0 = now_s();
  if (!plate_held_ && plate_location_.empty() && lab_.storage())
    plate_location_ = lab_.storage()->name;  // a fresh plate waits in storage at the start of each run
  run.completed = true;
  for (const auto& step : steps) {
    if (stop_requested()) {
      run.completed = false;
      run.failure = stop_cause() + " before " + step.station + " " + config::to_string(step.action);
      break;
    }
    StepRecord rec = do_step(step, run_index, progress);
    if (judge) judge(rec);
    const bool ok = rec.ok;
    run.steps.push_back(std::move(rec));
    if (!ok) {
      run.completed = false;
      run.failure = run.steps.back().station + " " + config::to_string(run.steps.back().action) + ": " +
                    (run.steps.back().error.empty() ? std::string(to_string(run.steps.back().outcome)) : run.steps.back().error);
      break;
    }
  }
  run.sim_time_s = now_s() - t0;
  return run;
}

}  // namespace platehand::fsm::executor
