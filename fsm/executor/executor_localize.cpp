#include "fsm/executor/station_executor.hpp"

#include <opencv2/core.hpp>

#include "geometry/pose_filter.hpp"
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "fsm/executor/station_visit.hpp"

namespace platehand::fsm::executor {

using namespace detail;  // the parts' shared helpers (station_visit.hpp)
using geometry::Pose;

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
  if (!wait_while_running(v)) return StationEvent::kStepFailed;  // a running instrument is not touched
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

}  // namespace platehand::fsm::executor
