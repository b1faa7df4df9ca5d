#include "tools/app/lab_session.hpp"

#include "tools/app/driver_registry.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "geometry/handover.hpp"
#include "geometry/pose_filter.hpp"

namespace platehand::app {

namespace {
using geometry::Pose;
using drivers::sim::ArmId;
constexpr double kPlateHalfHeight = 0.5 * drivers::sim::kPlateHeightM;
constexpr double kFrameRateHz = 30.0;
constexpr double kDetectJobS = 0.015;  // nominal vision cost per frame on the job thread
constexpr double kSolveJobS = 0.005;

Eigen::Matrix3d down() { return Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix(); }
Pose planar_error(double bound_m, double bound_rad, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  return geometry::make_pose_rpy(bound_m * u(rng), bound_m * u(rng), 0, 0, 0, bound_rad * u(rng));
}
std::string fmt(double v, int digits = 1) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}
}  // namespace

// Both arms and the gripper stream every cycle: `a` follows its request, `b` holds.
// The gripper's command is written every cycle (a bus driver runs its handshakes and
// refreshes there) and its state read every cycle.
struct BothArms final : rt::CycleParticipant {
  fsm::ArmMoveCycle& a;
  fsm::ArmMoveCycle& b;
  hal::GripperInterface& g;
  const hal::GripperCommand& command;
  hal::GripperState& gs;
  BothArms(fsm::ArmMoveCycle& x, fsm::ArmMoveCycle& y, hal::GripperInterface& z, const hal::GripperCommand& c,
           hal::GripperState& s)
      : a(x), b(y), g(z), command(c), gs(s) {}
  hal::ReturnType read(const rt::CycleTime& t) noexcept override {
    (void)g.read(gs);  // a gripper fault shows in gs.fault and its cause, and the steps check it
    return hal::worst(b.read(t), a.read(t));
  }
  hal::ReturnType update(const rt::CycleTime& t) noexcept override { return hal::worst(b.update(t), a.update(t)); }
  hal::ReturnType write(const rt::CycleTime& t) noexcept override {
    (void)g.write(command);  // a rejected command is counted by the driver
    return hal::worst(b.write(t), a.write(t));
  }
};

struct LabSession::Visit {
  const config::StationConfig* station = nullptr;
  const config::InstrumentConfig* inst = nullptr;
  fsm::StationAction action = fsm::StationAction::kPlace;
  std::optional<Pose> T_R1_0_marker;     // vision estimate
  std::optional<Pose> T_R1_0_inst;       // touch estimate
  Pose T_world_handover = Pose::Identity();
  TouchLocalizeOutcome touch;
  bool touched = false;
  std::array<bool, 3> retouch_faces{};
  std::array<int, 3> face_retries{};
  std::string error;
};

LabSession::LabSession(const config::RobotConfig& robot, const config::LabConfig& lab, std::uint64_t seed,
                       fsm::Strategy strategy)
    : robot_(robot), lab_(lab), strategy_(strategy), rng_(seed * 6364136223846793005ULL + 1442695040888963407ULL) {
  config::RobotConfig cfg = robot_;
  cfg.sim.boxes.clear();
  session_ = std::make_unique<SimTouchSession>(cfg, seed);
  r2_ = std::make_unique<drivers::sim::SimArmDriver>(session_->cell(), ArmId::kR2, session_->clock());
  if (r2_->configure() != hal::CallbackReturn::kSuccess || r2_->activate() != hal::CallbackReturn::kSuccess)
    throw std::runtime_error("sim R2 failed to activate");
  gripper_ = make_r2_gripper(robot_, session_->cell(), session_->clock());
  r1_mover_ = std::make_unique<fsm::ArmMoveCycle>(session_->arm(), robot_.touch.params.transfer_limits, robot_.loop.stale_after_ns);
  geometry::MotionLimits plate_limits = robot_.touch.params.transfer_limits;
  plate_limits.max_speed_mps = 0.10;  // carrying a plate: gentle
  r2_mover_ = std::make_unique<fsm::ArmMoveCycle>(*r2_, plate_limits, robot_.loop.stale_after_ns);
  drivers::sim_camera::SimCameraParams cam;
  cam.camera = geometry::marker::CameraModel::from_intrinsics(robot_.vision.camera);
  camera_ = cam.camera;
  renderer_ = std::make_unique<drivers::sim_camera::SimCameraRenderer>(cam, seed);
  geometry::marker::DetectorOptions det;
  det.dictionary = robot_.vision.dictionary;
  det.refinement = geometry::marker::parse_corner_refinement(robot_.vision.refinement);
  detector_ = std::make_unique<geometry::marker::MarkerDetector>(det);
  T_tool_cam_true_ = robot_.vision.T_R1tool_cam * robot_.sim_camera_mount_error;
  for (const auto& i : lab_.instruments) {
    T_map_inst_[i.name] = i.T_map_inst;
    instruments_.emplace(i.name, drivers::sim::SimInstrument(i.run_s));
  }
  // Arms at home, gripper open, the base at the first station's waypoint, a plate in storage.
  session_->cell().set_arm_pose(ArmId::kR1, geometry::make_pose(down(), Eigen::Vector3d(0.30, 0.0, 0.45)), 0);
  session_->cell().set_arm_pose(ArmId::kR2, geometry::make_pose(down(), Eigen::Vector3d(0.30, 0.0, 0.45)), 0);
  hal::GripperCommand open;
  open.width_m = 0.105;
  gripper_command_ = open;
  if (!lab_.stations.empty()) T_map_base_true_ = T_map_base_believed_ = lab_.stations.front().T_map_waypoint;
  for (const auto& i : lab_.instruments)
    if (i.kind == config::InstrumentKind::kStorage) {
      put_plate_in(i.name);
      break;
    }
  idle_cycles(0.05);
}

LabSession::~LabSession() = default;

void LabSession::log(const std::string& line) { trace_.push_back(fmt(sim_time_s(), 3) + " " + line); }

void LabSession::set_instrument_pose(const std::string& name, const Pose& T_map_inst) {
  if (!T_map_inst_.count(name)) throw std::invalid_argument("no instrument '" + name + "'");
  T_map_inst_[name] = T_map_inst;
  if (!current_station_.empty() && lab_.station(current_station_).instrument == name)
    enter_station_scene(lab_.station(current_station_));
}
const Pose& LabSession::instrument_pose(const std::string& name) const { return T_map_inst_.at(name); }

void LabSession::teach_vl_handover(const std::string& name) {
  if (!T_map_inst_.count(name)) throw std::invalid_argument("no instrument '" + name + "'");
  T_map_inst_taught_[name] = T_map_inst_.at(name);
}

void LabSession::put_plate_in(const std::string& name) {
  const auto& inst = lab_.instrument(name);
  plate_held_ = false;
  plate_location_ = name;
  T_map_plate_ = T_map_inst_.at(name) * inst.T_inst_handover * Eigen::Translation3d(0, 0, kPlateHalfHeight);
  instruments_.at(name).set_state(drivers::sim::InstrumentState::kLoaded);
}

void LabSession::give_plate_to_r2() {
  std::normal_distribution<double> n(0.0, 1.0);
  const double e = lab_.plate_grip_error_m;
  T_tcp_plate_ = geometry::make_pose(
      (Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(geometry::deg_to_rad(0.1) * n(rng_), Eigen::Vector3d::UnitZ())).toRotationMatrix(),
      Eigen::Vector3d(e * n(rng_), e * n(rng_), 0.0));
  plate_held_ = true;
  plate_location_.clear();
  session_->cell().set_object_between_fingers(drivers::sim::kPlateWidthM);
}

void LabSession::remove_plate() {
  if (!plate_location_.empty()) instruments_.at(plate_location_).set_state(drivers::sim::InstrumentState::kIdle);
  plate_held_ = false;
  plate_location_.clear();
}

Pose LabSession::T_world_map_true() const { return T_map_base_true_.inverse(); }
Pose LabSession::T_world_map_believed() const { return T_map_base_believed_.inverse(); }

void LabSession::enter_station_scene(const config::StationConfig& station) {
  current_station_ = station.name;
  const auto& inst = lab_.instrument(station.instrument);
  std::vector<drivers::sim::SimBox> boxes;
  for (const auto& b : inst.boxes) {
    drivers::sim::SimBox sb;
    sb.name = inst.name;
    sb.size_m = b.size_m;
    sb.T_world_box = T_world_map_true() * T_map_inst_.at(inst.name) * b.T_inst_box;
    boxes.push_back(sb);
  }
  session_->cell().set_boxes(boxes);
}

bool LabSession::move_arm(fsm::ArmMoveCycle& mover, const Pose& goal, double tolerance_m) {
  mover.request_move(goal, tolerance_m);
  // Both arms stream every cycle: the one moving follows its segment, the other holds.
  fsm::ArmMoveCycle& other = &mover == r1_mover_.get() ? *r2_mover_ : *r1_mover_;
  BothArms both(mover, other, *gripper_, gripper_command_, gripper_state_);
  for (int i = 0; i < 60000; ++i) {
    if (session_->loop().run_one_cycle(both) != hal::ReturnType::kOk) return false;  // a cycle failed: the move did too
    if (mover.status() != fsm::MoveStatus::kMoving && i > 0) break;
  }
  return mover.status() == fsm::MoveStatus::kArrived;
}

void LabSession::move_r1_safely(const Pose& T_world_tcp) {
  // Up to a transfer height above the instrument, across, then down: never through it.
  const Pose T_R1_0_world = robot_.sim.r1.T_world_base.inverse();
  const Pose goal = T_R1_0_world * T_world_tcp;
  double top_z = -1e9;
  for (std::size_t i = 0; i < session_->cell().box_count(); ++i) {
    const auto& b = session_->cell().box(i);
    const Eigen::Vector3d c = b.T_world_box.translation();
    const Eigen::Matrix3d R = b.T_world_box.linear();
    top_z = std::max(top_z, c.z() + (R.cwiseAbs() * b.half_extents_m).z());
  }
  const double clear_z = (T_R1_0_world * Eigen::Vector3d(0, 0, top_z + 0.05)).z();
  const Pose now = r1_mover_->last_state().T_base_tcp;
  if (now.translation().z() < clear_z || goal.translation().z() < clear_z) {
    Pose up = now;
    up.translation().z() = std::max(now.translation().z(), clear_z);
    up.linear() = goal.linear();
    move_arm(*r1_mover_, up, 0.002);
    Pose over = goal;
    over.translation().z() = std::max(goal.translation().z(), clear_z);
    move_arm(*r1_mover_, over, 0.002);
  }
  move_arm(*r1_mover_, goal, 0.0005);
}

void LabSession::idle_cycles(double seconds) {
  BothArms hold(*r1_mover_, *r2_mover_, *gripper_, gripper_command_, gripper_state_);
  const auto cycles = static_cast<long>(seconds * 1e9 / static_cast<double>(session_->loop().period_ns()));
  for (long i = 0; i < std::max(1L, cycles); ++i)
    if (session_->loop().run_one_cycle(hold) != hal::ReturnType::kOk) ++failed_cycles_;
}

void LabSession::advance_virtual(double seconds) {
  // Long waits (base travel, instrument runs): the arms hold still, so time jumps; the loop
  // re-anchors its deadlines and every stream's next sample is fresh.
  session_->clock().advance(static_cast<std::int64_t>(seconds * 1e9));
  session_->loop().restart_deadlines();
  for (auto& [name, inst] : instruments_) inst.tick(sim_time_s());
  idle_cycles(0.005);
}

fsm::StationEvent LabSession::job_navigate(Visit& v) {
  // Arms home first (R2 keeps its plate), then drive.
  move_r1_safely(robot_.sim.r1.T_world_base * geometry::make_pose(down(), Eigen::Vector3d(0.30, 0.0, 0.45)));
  const Pose home2 = geometry::make_pose(down(), Eigen::Vector3d(0.30, 0.0, 0.45));
  if ((r2_mover_->last_state().T_base_tcp.translation() - home2.translation()).norm() > 0.002) {
    Pose up = r2_mover_->last_state().T_base_tcp;
    up.translation().z() = 0.45;
    move_arm(*r2_mover_, up, 0.002);
    move_arm(*r2_mover_, home2, 0.002);
  }
  const Pose target = v.station->T_map_waypoint;
  const double distance = (target.translation() - T_map_base_believed_.translation()).norm();
  const double turn = std::abs(geometry::rotation_error_rad(target, T_map_base_believed_));
  advance_virtual(distance / lab_.base.speed_mps + turn / 0.5 + 1.0);
  T_map_base_true_ = target * planar_error(lab_.base.slam_error_m, lab_.base.slam_error_rad, rng_);
  T_map_base_believed_ = target;
  enter_station_scene(*v.station);
  return fsm::StationEvent::kStepDone;
}

fsm::StationEvent LabSession::job_dock(Visit& v) {
  advance_virtual(lab_.base.dock_time_s);
  T_map_base_true_ = v.station->T_map_waypoint * planar_error(lab_.base.vl_error_m, lab_.base.vl_error_rad, rng_);
  T_map_base_believed_ = v.station->T_map_waypoint;
  enter_station_scene(*v.station);
  return fsm::StationEvent::kStepDone;
}

fsm::StationEvent LabSession::job_localize_marker(Visit& v, bool search) {
  const auto& inst = *v.inst;
  const Pose T_world_R1_0 = robot_.sim.r1.T_world_base;
  const Pose T_R1_0_world = T_world_R1_0.inverse();
  const auto memory = marker_memory_.find(v.station->name);
  const Pose T_map_marker_prior = memory != marker_memory_.end() ? memory->second : inst.T_map_inst * inst.T_inst_marker;
  const Pose prior = T_R1_0_world * T_world_map_believed() * T_map_marker_prior;
  const Eigen::Vector3d level_axis = T_R1_0_world.linear() * Eigen::Vector3d::UnitZ();
  // The marker plane in the world as it really is, for the renderer.
  const Pose T_world_marker_true = T_world_map_true() * T_map_inst_.at(inst.name) * inst.T_inst_marker;
  const auto plane = drivers::sim_camera::make_marker_plane(robot_.vision.dictionary, inst.marker_id, inst.marker_size_m,
                                                            T_world_marker_true);
  std::vector<drivers::sim::OrientedBox> boxes;
  for (std::size_t i = 0; i < session_->cell().box_count(); ++i) boxes.push_back(session_->cell().box(i));

  // One look from above `aim` (+ offset): capture n frames, detect and filter on the job thread.
  auto look = [&](const Pose& aim, const Eigen::Vector3d& offset, int n) -> std::optional<Pose> {
    Pose T_R1_0_cam = aim * geometry::make_pose(down(), Eigen::Vector3d(0, 0, robot_.vision.standoff_m));
    T_R1_0_cam.translation() += offset;
    move_r1_safely(T_world_R1_0 * T_R1_0_cam * robot_.vision.T_R1tool_cam.inverse());
    std::vector<cv::Mat> frames;
    std::vector<Pose> tool_poses;
    for (int k = 0; k < n; ++k) {
      idle_cycles(1.0 / kFrameRateHz);
      const auto& truth = session_->cell().arm_truth(ArmId::kR1);
      const Pose T_world_cam = T_world_R1_0 * geometry::make_pose(truth.R_base_tcp, truth.position_base_m) * T_tool_cam_true_;
      cv::Mat image;
      const bool hidden = faults_.marker_never_visible || faults_.hide_marker_frames > 0;
      if (faults_.hide_marker_frames > 0) --faults_.hide_marker_frames;
      renderer_->render(T_world_cam, hidden ? std::vector<drivers::sim_camera::TexturedPlane>{}
                                            : std::vector<drivers::sim_camera::TexturedPlane>{plane},
                        boxes, image);
      frames.push_back(image);
      tool_poses.push_back(r1_mover_->last_state().T_base_tcp);
    }
    const Pose X = robot_.vision.T_R1tool_cam;
    auto job = jobs_.submit([&, X]() -> std::optional<Pose> {
      geometry::PoseFilterOptions fo;
      fo.level_z = true;
      fo.level_axis = level_axis;
      fo.min_inliers = std::max(1, n / 2 + 1);
      geometry::PoseFilter filter(fo);
      std::vector<geometry::marker::MarkerObservation> track;
      const std::map<int, double> sizes{{inst.marker_id, inst.marker_size_m}};
      for (std::size_t k = 0; k < frames.size(); ++k) {
        const std::map<int, Pose> priors{{inst.marker_id, (tool_poses[k] * X).inverse() * prior}};
        auto obs = track.empty() ? std::vector<geometry::marker::MarkerObservation>{}
                                 : detector_->track(frames[k], camera_, sizes, track, priors);
        if (obs.empty()) obs = detector_->detect(frames[k], camera_, sizes, cv::Rect(), priors);
        for (const auto& o : obs)
          if (o.id == inst.marker_id && o.has_pose) {
            filter.add(tool_poses[k] * X * o.T_cam_marker);
            track = {o};
          }
      }
      const geometry::PoseFilterResult r = filter.estimate();
      if (r.status != geometry::PoseFilterStatus::kOk) return std::nullopt;
      return r.mean;
    });
    job.wait();
    advance_virtual(kDetectJobS * n);
    return job.get();
  };

  std::optional<Pose> found;
  if (!search) {
    found = look(prior, Eigen::Vector3d::Zero(), robot_.vision.frames_per_estimate);
    if (!found) {
      log("marker " + std::to_string(inst.marker_id) + " not found");
      return fsm::StationEvent::kMarkerNotFound;
    }
  } else {
    for (std::size_t i = 0; i < robot_.vision.search_offsets_m.size() && !found; ++i) {
      log("marker search view " + std::to_string(i + 1));
      if (look(prior, robot_.vision.search_offsets_m[i], 1)) {
        found = look(prior, robot_.vision.search_offsets_m[i], robot_.vision.frames_per_estimate);
      }
    }
    if (!found) return fsm::StationEvent::kSearchExhausted;
  }
  v.T_R1_0_marker = found;
  const Pose T_map_marker = T_map_base_believed_ * T_world_R1_0 * *found;
  const bool docked = strategy_ != fsm::Strategy::kCv;
  const bool moved = docked && memory != marker_memory_.end() &&
                     geometry::translation_error(T_map_marker, memory->second) > lab_.marker_moved_threshold_m;
  marker_memory_[v.station->name] = T_map_marker;
  if (moved) {
    log("instrument moved: marker " + fmt(geometry::translation_error(T_map_marker, memory->second) * 1e3) +
        " mm from memory");
    return fsm::StationEvent::kInstrumentMoved;
  }
  return fsm::StationEvent::kStepDone;
}

fsm::StationEvent LabSession::job_touch(Visit& v, bool retry) {
  const auto& inst = *v.inst;
  TouchLocalizerOptions o;
  o.plan = inst.touch;
  o.standoff_m = robot_.touch.standoff_m;
  o.approach_speed_mps = robot_.touch.approach_speed_mps;
  o.max_retouch_rounds = 0;  // the station machine drives re-touches
  o.touch_attempts = limits_.touch_attempts;
  o.solve = false;           // the solve runs below, as a non-RT job
  o.teleport_between_touches = false;
  TouchLocalizer localizer(session_ref(), o);
  localizer.transfer = [this](const Pose& T_world_tcp) { move_r1_safely(T_world_tcp); };
  localizer.after_touch = [this](int index, const SimTouchOutcome& o) {
    if (o.result.failure != fsm::TouchFailure::kNone)
      log("touch " + std::to_string(index) + " failed: " + fsm::to_string(o.result.failure) + ", trying it again");
  };
  localizer.before_touch = [&](int, const geometry::PlannedTouch& t, bool) {
    session_->cell().clear_transient_obstacle();
    const int touch_index = touches_seen_++;
    const auto& listed = faults_.false_contact_touches;
    const bool scripted = std::find(listed.begin(), listed.end(), touch_index) != listed.end();
    if (!scripted && faults_.false_contacts <= 0) return;
    if (!scripted) --faults_.false_contacts;
    drivers::sim::OrientedBox debris;  // 3 mm in front of the real face where this touch arrives
    debris.half_extents_m = Eigen::Vector3d(0.004, 0.004, 0.0005);
    Eigen::Matrix3d R;
    R.col(2) = t.outward_normal_ref;
    R.col(0) = t.outward_normal_ref.unitOrthogonal();
    R.col(1) = R.col(2).cross(R.col(0));
    const Eigen::Vector3d face_point = t.point_ref;
    double depth = 0.0;  // how far the planned point lies inside the real instrument
    for (std::size_t i = 0; i < session_->cell().box_count(); ++i)
      depth = std::max(depth, -drivers::sim::signed_distance_to_box(session_->cell().box(i), face_point));
    debris.T_world_box = geometry::make_pose(R, face_point + t.outward_normal_ref * (0.0035 - depth));
    session_->cell().set_transient_obstacle(debris);
    log("scripted debris before a face-" + std::to_string(t.face) + " touch");
  };
  if (!retry || !v.touched) {
    const Pose T_world_corner_prior =
        robot_.sim.r1.T_world_base * *v.T_R1_0_marker * inst.T_inst_marker.inverse();
    v.touch = localizer.localize(T_world_corner_prior);
    v.touched = true;
    v.face_retries = {};
  } else {
    localizer.adopt_plan(v.touch);
    localizer.retouch(v.touch, v.retouch_faces);
  }
  session_->cell().clear_transient_obstacle();
  v.retouch_faces = {};
  if (v.touch.touch_failure == fsm::TouchFailure::kNone) {
    auto job = jobs_.submit([contacts = v.touch.contacts, solver = o.solver] {
      return geometry::solve_touch_localization(contacts, solver);
    });
    job.wait();
    advance_virtual(kSolveJobS);
    v.touch.result = job.get();
    v.touch.ok = v.touch.result.ok();
  }
  const geometry::LocalizationResult& r = v.touch.result;
  if (v.touch.touch_failure != fsm::TouchFailure::kNone) {
    log(std::string("touch failed: ") + fsm::to_string(v.touch.touch_failure) + " on face " + std::to_string(v.touch.failed_face));
    v.retouch_faces[static_cast<std::size_t>(std::max(1, v.touch.failed_face) - 1)] = true;
    v.touch.touch_failure = fsm::TouchFailure::kNone;
    return fsm::StationEvent::kTouchRetry;
  }
  if (r.ok() && r.outlier_count > 0) {
    v.retouch_faces = r.retouch_face;
    log("touch outliers: " + std::to_string(r.outlier_count));
    return fsm::StationEvent::kTouchRetry;
  }
  if (!r.ok()) {
    const int face = r.error_face;
    log(std::string("touch solve: ") + geometry::error_code(r.error));
    if (face >= 1 && face <= 3 && v.face_retries[static_cast<std::size_t>(face - 1)]++ < limits_.solve_face_retries) {
      v.retouch_faces[static_cast<std::size_t>(face - 1)] = true;
      return fsm::StationEvent::kTouchRetry;
    }
    v.touched = false;
    return fsm::StationEvent::kResidualHigh;
  }
  if (r.rms_residual_m > lab_.residual_threshold_m) {
    log("touch residual " + fmt(r.rms_residual_m * 1e3, 3) + " mm too high");
    v.touched = false;
    return fsm::StationEvent::kResidualHigh;
  }
  v.T_R1_0_inst = r.T_ref_inst;
  return fsm::StationEvent::kStepDone;
}

fsm::StationEvent LabSession::job_solve(Visit& v) {
  const auto& inst = *v.inst;
  auto job = jobs_.submit([&]() -> Pose {
    switch (strategy_) {
      case fsm::Strategy::kVl: {  // taught at commissioning: perfect docking, the instrument where it was then
        const auto taught = T_map_inst_taught_.find(inst.name);
        return T_world_map_believed() * (taught != T_map_inst_taught_.end() ? taught->second : inst.T_map_inst) *
               inst.T_inst_handover;
      }
      case fsm::Strategy::kCv:
        return robot_.sim.r1.T_world_base * *v.T_R1_0_marker * inst.T_inst_marker.inverse() * inst.T_inst_handover;
      case fsm::Strategy::kCvTf:
        return robot_.sim.r1.T_world_base * *v.T_R1_0_inst * inst.T_inst_handover;
    }
    return Pose::Identity();
  });
  job.wait();
  advance_virtual(kSolveJobS);
  v.T_world_handover = job.get();
  return fsm::StationEvent::kStepDone;
}

fsm::StationEvent LabSession::job_place(Visit& v, StepRecord& rec) {
  auto& device = instruments_.at(v.inst->name);
  if (!plate_held_) {
    v.error = "no plate in the gripper to place";
    return fsm::StationEvent::kStepFailed;
  }
  if (device.command(drivers::sim::InstrumentCommand::kPrepareForInput, sim_time_s()) != drivers::sim::InstrumentError::kNone) {
    v.error = std::string("instrument ") + v.inst->name + " rejected PrepareForInput in state " + drivers::sim::to_string(device.state());
    return fsm::StationEvent::kStepFailed;
  }
  const Pose T_R2_0_world = robot_.sim.r2.T_world_base.inverse();
  geometry::HandoverPoses poses;
  geometry::plan_handover(T_R2_0_world * v.T_world_handover, v.inst->approach, poses);
  // TCP target: the plate centre above the seat, gripper pointing down (the grip the robot believes).
  auto tcp_for = [&](const Pose& seat) { return seat * Eigen::Translation3d(0, 0, kPlateHalfHeight) * Pose(down()); };
  if (!move_arm(*r2_mover_, tcp_for(poses.T_R2_0_approach), 0.001) || !move_arm(*r2_mover_, tcp_for(poses.T_R2_0_insertion))) {
    v.error = "R2 could not reach the handover pose";
    return fsm::StationEvent::kStepFailed;
  }
  hal::GripperCommand open;
  open.width_m = 0.105;
  gripper_command_ = open;
  session_->cell().set_object_between_fingers(0.0);
  idle_cycles(0.4);
  // The cell judges where the plate really is: the arm's true pose and the real grip.
  const auto& truth = session_->cell().arm_truth(ArmId::kR2);
  const Pose T_world_plate = robot_.sim.r2.T_world_base * geometry::make_pose(truth.R_base_tcp, truth.position_base_m) * T_tcp_plate_;
  drivers::sim::NestPocket nest;
  nest.T_world_nest = T_world_map_true() * T_map_inst_.at(v.inst->name) * v.inst->T_inst_handover;
  nest.pocket_x_m = v.inst->nest.pocket_m.x();
  nest.pocket_y_m = v.inst->nest.pocket_m.y();
  nest.chamfer_m = v.inst->nest.chamfer_m;
  nest.lip_m = v.inst->nest.lip_m;
  const drivers::sim::PlacementOutcome outcome = drivers::sim::judge_placement(nest, T_world_plate);
  plate_held_ = false;
  plate_location_ = v.inst->name;
  T_map_plate_ = T_map_base_true_ * outcome.T_world_plate_final;
  rec.score = outcome.score;
  rec.outcome = outcome.label();
  rec.dx_mm = outcome.dx_m * 1e3;
  rec.dy_mm = outcome.dy_m * 1e3;
  rec.dyaw_deg = geometry::rad_to_deg(outcome.dyaw_rad);
  log(std::string("placed at ") + v.inst->name + ": " + outcome.label() + " (" + fmt(rec.dx_mm, 2) + ", " + fmt(rec.dy_mm, 2) + " mm)");
  move_arm(*r2_mover_, tcp_for(poses.T_R2_0_retreat), 0.002);
  if (outcome.score <= 0.0) {
    device.command(drivers::sim::InstrumentCommand::kReportFault, sim_time_s());
    v.error = "plate not seated in " + v.inst->name + " (" + outcome.reason + ": " +
              fmt(outcome.footprint_excursion_m * 1e3, 2) + " mm past the edge, " +
              fmt(outcome.release_height_m * 1e3, 1) + " mm above the seat)";
    return fsm::StationEvent::kStepDone;  // the retract still happens; the step is marked failed
  }
  device.command(drivers::sim::InstrumentCommand::kLabwareDelivered, sim_time_s());
  if (v.inst->kind == config::InstrumentKind::kDiscard) {
    plate_location_.clear();  // into the bin
    device.set_state(drivers::sim::InstrumentState::kIdle);
  }
  return fsm::StationEvent::kStepDone;
}

fsm::StationEvent LabSession::job_pick(Visit& v, StepRecord& rec) {
  auto& device = instruments_.at(v.inst->name);
  if (plate_held_ || plate_location_ != v.inst->name) {
    v.error = "no plate in " + v.inst->name + " to pick";
    return fsm::StationEvent::kStepFailed;
  }
  if (device.command(drivers::sim::InstrumentCommand::kPrepareForOutput, sim_time_s()) != drivers::sim::InstrumentError::kNone) {
    v.error = std::string("instrument ") + v.inst->name + " rejected PrepareForOutput in state " + drivers::sim::to_string(device.state());
    return fsm::StationEvent::kStepFailed;
  }
  const Pose T_R2_0_world = robot_.sim.r2.T_world_base.inverse();
  geometry::HandoverPoses poses;
  geometry::plan_handover(T_R2_0_world * v.T_world_handover, v.inst->approach, poses);
  auto tcp_for = [&](const Pose& seat) { return seat * Eigen::Translation3d(0, 0, kPlateHalfHeight) * Pose(down()); };
  hal::GripperCommand open;
  open.width_m = 0.105;
  gripper_command_ = open;
  if (!move_arm(*r2_mover_, tcp_for(poses.T_R2_0_approach), 0.001) || !move_arm(*r2_mover_, tcp_for(poses.T_R2_0_handover))) {
    v.error = "R2 could not reach the plate";
    return fsm::StationEvent::kStepFailed;
  }
  // Would the fingers close on the plate? Where is it really, relative to the TCP?
  const auto& truth = session_->cell().arm_truth(ArmId::kR2);
  const Pose T_world_tcp = robot_.sim.r2.T_world_base * geometry::make_pose(truth.R_base_tcp, truth.position_base_m);
  const Pose T_tcp_plate = T_world_tcp.inverse() * T_world_map_true() * T_map_plate_;
  const Eigen::Vector3d d = T_tcp_plate.translation();
  const double yaw = std::atan2(T_tcp_plate.linear()(1, 0), T_tcp_plate.linear()(0, 0));
  const double yaw_err = std::remainder(yaw, geometry::kPi);  // plate x vs TCP x, either way round
  const bool capturable = std::abs(d.y()) < 0.008 && std::abs(d.x()) < 0.012 && std::abs(yaw_err) < geometry::deg_to_rad(4.0);
  session_->cell().set_object_between_fingers(capturable ? drivers::sim::kPlateWidthM : 0.0);
  hal::GripperCommand close;
  close.width_m = 0.075;
  close.force_n = 20;
  gripper_command_ = close;
  idle_cycles(0.6);
  const hal::GripperState gs = gripper_state_;
  if (gs.fault) {
    v.error = std::string("R2's gripper is faulted (") + hal::to_string(gs.fault_cause) + ")";
    return fsm::StationEvent::kStepFailed;
  }
  if (!gs.grip_detected) {
    v.error = "grip not detected on the plate in " + v.inst->name;
    return fsm::StationEvent::kStepFailed;
  }
  // The fingers centre the plate across them and square it; along them it stays offset.
  std::normal_distribution<double> n(0.0, 1.0);
  const double e = lab_.plate_grip_error_m;
  T_tcp_plate_ = geometry::make_pose(
      (Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(geometry::deg_to_rad(0.1) * n(rng_), Eigen::Vector3d::UnitZ())).toRotationMatrix(),
      Eigen::Vector3d(d.x() + e * n(rng_), e * n(rng_), d.z()));
  plate_held_ = true;
  plate_location_.clear();
  rec.outcome = "picked";
  move_arm(*r2_mover_, tcp_for(poses.T_R2_0_retreat), 0.002);
  device.command(drivers::sim::InstrumentCommand::kLabwareRemoved, sim_time_s());
  log("picked from " + v.inst->name);
  return fsm::StationEvent::kStepDone;
}

fsm::StationEvent LabSession::job_retract(Visit&) {
  move_r1_safely(robot_.sim.r1.T_world_base * geometry::make_pose(down(), Eigen::Vector3d(0.30, 0.0, 0.45)));
  Pose up = r2_mover_->last_state().T_base_tcp;
  up.translation().z() = std::max(up.translation().z(), 0.40);
  move_arm(*r2_mover_, up, 0.002);
  return fsm::StationEvent::kStepDone;
}

void LabSession::job_safe_stop(Visit& v, StepRecord& rec) {
  // R1 out of the way; R2 keeps the plate if it has one (held, parked above the base).
  move_r1_safely(robot_.sim.r1.T_world_base * geometry::make_pose(down(), Eigen::Vector3d(0.30, 0.0, 0.45)));
  Pose up = r2_mover_->last_state().T_base_tcp;
  up.translation().z() = std::max(up.translation().z(), 0.40);
  move_arm(*r2_mover_, up, 0.002);
  rec.outcome = "safe_stop";
  log("SAFE STOP at " + v.station->name + (plate_held_ ? " (plate held by R2)" : ""));
}

fsm::StationEvent LabSession::run_job(fsm::StationJob job, Visit& v, StepRecord& rec) {
  switch (job) {
    case fsm::StationJob::kNavigate: return job_navigate(v);
    case fsm::StationJob::kDockVl: return job_dock(v);
    case fsm::StationJob::kLocalizeMarker: return job_localize_marker(v, false);
    case fsm::StationJob::kMarkerSearch: return job_localize_marker(v, true);
    case fsm::StationJob::kTouch:  // a re-touch when the last touch job named faces
      return job_touch(v, v.retouch_faces[0] || v.retouch_faces[1] || v.retouch_faces[2]);
    case fsm::StationJob::kSolvePose: return job_solve(v);
    case fsm::StationJob::kPlacePlate: return job_place(v, rec);
    case fsm::StationJob::kPickPlate: return job_pick(v, rec);
    case fsm::StationJob::kRetract: return job_retract(v);
    case fsm::StationJob::kSafeStop:
    case fsm::StationJob::kNone: break;
  }
  return fsm::StationEvent::kStepDone;
}

StepRecord LabSession::do_step(const config::ProtocolStep& step, int run_index, const ProgressFn& progress) {
  StepRecord rec;
  rec.run = run_index;
  rec.station = step.station;
  rec.action = config::to_string(step.action);
  rec.strategy = fsm::to_string(strategy_);
  rec.start_s = sim_time_s();
  const config::StationConfig& station = lab_.station(step.station);
  rec.instrument = station.instrument;
  Visit v;
  v.station = &station;
  v.inst = &lab_.instrument(station.instrument);
  auto report = [&](const std::string& state) {
    if (progress) progress("run " + std::to_string(run_index + 1) + "  " + step.station + "  " + rec.action + "  " + state +
                           "  t=" + fmt(sim_time_s()) + " s");
  };
  if (step.action == config::StepAction::kRun) {
    auto& device = instruments_.at(v.inst->name);
    report("Run");
    if (device.command(drivers::sim::InstrumentCommand::kStartRun, sim_time_s()) != drivers::sim::InstrumentError::kNone) {
      rec.error = std::string("instrument ") + v.inst->name + " rejected Run in state " + drivers::sim::to_string(device.state());
      rec.duration_s = sim_time_s() - rec.start_s;
      return rec;
    }
    advance_virtual(v.inst->run_s);
    device.tick(sim_time_s());
    rec.ok = device.state() == drivers::sim::InstrumentState::kLoaded;
    rec.outcome = "ran";
    rec.phases.push_back({"Run", sim_time_s() - rec.start_s});
    rec.duration_s = sim_time_s() - rec.start_s;
    log("ran " + v.inst->name);
    return rec;
  }
  v.action = step.action == config::StepAction::kPlace ? fsm::StationAction::kPlace : fsm::StationAction::kPick;
  auto [memory, out] = fsm::station_start(strategy_, v.action, limits_, lab_.cv_tf_docks);
  fsm::StationJob job = out.job;
  while (memory.state != fsm::StationState::kDone && memory.state != fsm::StationState::kSafeStop) {
    report(fsm::to_string(memory.state));
    const double t0 = sim_time_s();
    const fsm::StationState state = memory.state;
    const fsm::StationEvent event = run_job(job, v, rec);
    // A failed placement still returns step_done so R2 retracts; v.error marks the step failed.
    rec.phases.push_back({fsm::to_string(state), sim_time_s() - t0});
    log(std::string(fsm::to_string(state)) + " -> " + fsm::to_string(event));
    auto [next, o] = fsm::station_step(memory, event);
    if (o.recovery != fsm::Recovery::kNone) rec.recoveries.push_back(fsm::to_string(o.recovery));
    memory = next;
    job = o.job;
  }
  if (memory.state == fsm::StationState::kSafeStop) {
    job_safe_stop(v, rec);
    rec.ok = false;
    if (v.error.empty())
      v.error = std::string("unrecoverable in ") + fsm::to_string(memory.safe_stop_state) + ": " +
                fsm::to_string(memory.safe_stop_cause);
  } else {
    // A minor misalignment (0.5) is a defect a lab would notice: only a seated plate (1) is done.
    if (v.error.empty() && step.action == config::StepAction::kPlace && rec.score < 1.0)
      v.error = "plate not fully seated in " + rec.instrument + " (" + rec.outcome + ", score " + fmt(rec.score, 1) + ")";
    rec.ok = v.error.empty();
  }
  rec.error = v.error;
  rec.duration_s = sim_time_s() - rec.start_s;
  return rec;
}

RunRecord LabSession::run_protocol(int run_index, const ProgressFn& progress) {
  RunRecord run;
  run.index = run_index;
  const double t0 = sim_time_s();
  if (!plate_held_ && plate_location_.empty()) {
    for (const auto& i : lab_.instruments)
      if (i.kind == config::InstrumentKind::kStorage) put_plate_in(i.name);
  }
  run.completed = true;
  for (const auto& step : lab_.protocol) {
    StepRecord rec = do_step(step, run_index, progress);
    const bool ok = rec.ok;
    run.steps.push_back(std::move(rec));
    if (!ok) {
      run.completed = false;
      run.failure = run.steps.back().station + " " + run.steps.back().action + ": " +
                    (run.steps.back().error.empty() ? run.steps.back().outcome : run.steps.back().error);
      break;
    }
  }
  run.sim_time_s = sim_time_s() - t0;
  return run;
}

}  // namespace platehand::app
