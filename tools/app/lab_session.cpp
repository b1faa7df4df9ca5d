#include "tools/app/lab_session.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include <opencv2/core/utility.hpp>

#include "drivers/opencv_camera/camera_params.hpp"
#include "drivers/hil_instrument/hil_instrument_driver.hpp"
#include "drivers/opencv_camera/frame_source.hpp"
#include "drivers/opencv_camera/stream_camera.hpp"
#include "drivers/sim/in_process/sim_camera_driver.hpp"
#include "geometry/se3.hpp"
#include "tools/app/driver_registry.hpp"

namespace platehand::app {

namespace {
std::string fmt(double v, int digits) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

template <typename Component>
void bring_up_sim(Component& c, const std::string& label) {
  if (c.configure() != hal::CallbackReturn::kSuccess || c.activate() != hal::CallbackReturn::kSuccess)
    throw DeviceBringUpError(label + ": the simulated device refused to activate");
}
}  // namespace

LabSession::LabSession(const config::RobotConfig& robot, const config::LabConfig& lab, std::uint64_t seed,
                       fsm::Strategy strategy)
    : robot_(robot), lab_(lab) {
  // Vision runs on the one job thread: OpenCV's own worker pool would compete with the RT
  // thread for the onboard PC's cores (and is invisible to the thread sanitizer).
  cv::setNumThreads(0);
  if (robot_.loop.clock == config::ClockKind::kReal) clock_ = std::make_unique<rt::MonotonicClock>();
  else clock_ = std::make_unique<rt::VirtualClock>(0);
  // With drivers.instruments: hil the world (and its referee) is platehand hil's, in
  // another process: this one has none, and every driver reaches that world over its wire.
  drivers::sim::SimCell* cell = nullptr;
  if (!world_is_remote(robot_)) {
    world_ = std::make_unique<drivers::sim::SimWorld>(drivers::sim::parse_sim_params(robot_), lab_, seed, *clock_);
    cell = &world_->cell();
    // Arms at home before the loop starts (the world's initial state).
    const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
    cell->set_arm_pose(drivers::sim::ArmId::kR1, geometry::make_pose(down, fsm::executor::kHomeTcp), clock_->now_ns());
    cell->set_arm_pose(drivers::sim::ArmId::kR2, geometry::make_pose(down, fsm::executor::kHomeTcp), clock_->now_ns());
  }

  // With a simulated peer on the real clock the world steps on its own thread, so the RT
  // thread's read() is what it is with a real device.
  if (world_ && needs_world_thread(robot_))
    world_thread_ = std::make_unique<drivers::sim::SimDeviceThread>(*clock_, robot_.loop.period_ns);
  drivers::sim::SimDeviceThread* wt = world_thread_.get();
  // Drivers, as robot.yaml's drivers: chooses them.
  r1_ = make_arm(robot_, cell, drivers::sim::ArmId::kR1, *clock_, &driver_report_, wt);
  r2_ = make_arm(robot_, cell, drivers::sim::ArmId::kR2, *clock_, &driver_report_, wt);
  r1_ft_ = make_r1_force_torque(robot_, cell, *clock_, wt);  // after R1: it samples where R1 was stepped to
  r1_gripper_ = make_r1_gripper(robot_, cell, *clock_, &driver_report_, wt);
  gripper_ = make_r2_gripper(robot_, cell, *clock_, &driver_report_, wt);
  const config::DeviceDriverConfig& cam = robot_.drivers.camera;
  if (cam.type == "sim") {
    camera_ = std::make_unique<drivers::sim_camera::SimCameraDriver>(need_world("camera (sim)"), robot_.vision.dictionary, seed);
  } else if (cam.type == "stream") {
    const auto p = drivers::opencv_camera::parse_camera_params(cam.type, cam.peer_given, cam.params_reader());
    drivers::opencv_camera::StreamCameraConfig sc;
    sc.url = p.spec.substr(std::string("stream:").size());
    sc.width = p.width;
    sc.height = p.height;
    sc.reconnect_ms = p.reconnect_ms;
    sc.embedded_capture_time = p.embedded_capture_time;
    auto stream = std::make_unique<drivers::opencv_camera::StreamCamera>(sc);
    stream->set_intrinsics(robot_.vision.camera);
    if (stream->configure() != hal::CallbackReturn::kSuccess || stream->activate() != hal::CallbackReturn::kSuccess)
      throw DeviceBringUpError("camera (stream " + sc.url + "): " + stream->error());
    drivers::opencv_camera::StreamCamera* raw = stream.get();
    driver_report_.add("camera", [raw, embedded = sc.embedded_capture_time] {
      return nlohmann::json{{"type", "stream"},
                            {"frames_received", raw->frames_received()},
                            {"reconnects", raw->reconnects()},
                            {"capture_timeouts", raw->capture_timeouts()},
                            {"capture_time", embedded ? "embedded" : "arrival"},
                            {"frames_without_stamp", raw->frames_without_stamp()},
                            {"last_transfer_ms", static_cast<double>(raw->last_transfer_ns()) * 1e-6}};
    });
    camera_ = std::move(stream);
  } else {
    const auto p = drivers::opencv_camera::parse_camera_params(cam.type, cam.peer_given, cam.params_reader());
    auto source = drivers::opencv_camera::make_frame_source(p.spec, p.width, p.height, p.fps);
    source->set_intrinsics(robot_.vision.camera);
    if (source->configure() != hal::CallbackReturn::kSuccess || source->activate() != hal::CallbackReturn::kSuccess) {
      const std::string why = source->last_error().empty() ? "could not open it" : source->last_error();
      throw DeviceBringUpError("camera (" + cam.type + " " + p.spec + "): " + why);
    }
    camera_ = std::move(source);
  }
  if (!camera_->is_active()) bring_up_sim(*camera_, "camera (sim)");
  if (world_) {
    base_ = std::make_unique<drivers::sim::SimMobileBase>(*world_);
    bring_up_sim(*base_, "base (sim)");
  }
  base_driver_ = make_base(robot_, lab_, base_.get(), *clock_, &driver_report_);  // drivers.base: mir (over REST)
  fsm::executor::ExecutorDevices devices;
  for (const auto& i : lab_.instruments) {
    std::unique_ptr<hal::InstrumentInterface> d;
    if (world_) {
      d = std::make_unique<drivers::sim::SimInstrumentDriver>(*world_, i.name, i.kind);
      bring_up_sim(*d, "instrument " + i.name + " (sim)");
    } else {
      const auto params = drivers::hil_instrument::parse_hil_instrument_params(robot_.drivers.instruments.params_reader());
      auto h = std::make_unique<drivers::hil_instrument::HilInstrumentDriver>(params, i.name, *clock_);
      drivers::hil_instrument::HilInstrumentDriver* raw = h.get();
      if (h->configure() != hal::CallbackReturn::kSuccess || h->activate() != hal::CallbackReturn::kSuccess)
        throw DeviceBringUpError("instrument " + i.name + " (hil at " + params.host + ":" + std::to_string(params.port) +
                                 "): " + raw->last_error());
      driver_report_.add("instrument " + i.name,
                         [raw] { return nlohmann::json{{"type", "hil"}, {"failed_requests", raw->failed_requests()}}; });
      d = std::move(h);
    }
    devices.instruments[i.name] = d.get();
    instruments_[i.name] = std::move(d);
  }

  // The RT thread, from here to the destructor.
  geometry::MotionLimits r2_limits = robot_.touch.params.transfer_limits;
  r2_limits.max_speed_mps = 0.10;  // carrying a plate: gentle
  cycle_ = std::make_unique<fsm::ControllerCycle>(*r1_, *r1_ft_, *r1_gripper_, *r2_, *gripper_, robot_.touch.params,
                                                  robot_.touch.params.transfer_limits, r2_limits,
                                                  arm_stale_after_ns(robot_), force_torque_stale_after_ns(robot_));
  loop_ = std::make_unique<rt::RtLoopThread>(*clock_, robot_.loop.period_ns, *cycle_, robot_.rt);
  loop_->set_progress_timeout(std::chrono::nanoseconds(static_cast<std::int64_t>(robot_.loop.progress_timeout_s * 1e9)));
  loop_->start();
  link_ = std::make_unique<fsm::executor::ControllerLink>(*loop_, *cycle_);

  devices.link = link_.get();
  devices.camera = camera_.get();
  devices.base = base_driver_ ? base_driver_.get() : static_cast<hal::MobileBaseInterface*>(base_.get());
  executor_ = std::make_unique<fsm::executor::StationExecutor>(robot_, lab_, devices, strategy);
  if (world_) install_referee_hooks();
  // The plate starts in storage: the world puts it there (platehand hil does the same).
  if (const auto* storage = lab_.storage()) put_plate_in(storage->name);
  link_->hold_for(0.05);
  // R2's gripper has been left as it is: what it reports must agree with that start.
  (void)executor_->check_gripper_against_custody();
}

void LabSession::install_referee_hooks() {
  executor_->hooks().before_touch = [this](const geometry::PlannedTouch& t) {
    world_->clear_debris();
    const int touch_index = touches_seen_++;
    const auto& listed = faults_.false_contact_touches;
    const bool scripted = std::find(listed.begin(), listed.end(), touch_index) != listed.end();
    if (!scripted && faults_.false_contacts <= 0) return;
    if (!scripted) --faults_.false_contacts;
    world_->place_debris_before(t.point_ref, t.outward_normal_ref);
  };
  executor_->hooks().after_touches = [this] { world_->clear_debris(); };
}

drivers::sim::SimWorld& LabSession::need_world(const char* what) {
  if (!world_)
    throw std::logic_error(std::string(what) + ": the world is platehand hil's (drivers.instruments: hil), not this process's");
  return *world_;
}

LabSession::~LabSession() {
  executor_.reset();
  if (loop_ && !loop_->stop()) keep_alive_for_stuck_thread();
}

void LabSession::keep_alive_for_stuck_thread() noexcept {
  // The RT thread is stuck inside a driver call. Everything it can reach stays allocated
  // (deliberately leaked) so that it never runs on freed memory; the process is ending.
  if (world_thread_) world_thread_->stop();  // it only steps the world and the (kept) drivers
  (void)clock_.release();
  (void)world_.release();
  for (auto* p : {&r1_, &r2_}) (void)p->release();
  (void)r1_ft_.release();
  (void)r1_gripper_.release();
  (void)gripper_.release();
  (void)camera_.release();
  (void)base_.release();
  (void)base_driver_.release();
  for (auto& [name, d] : instruments_) (void)d.release();
  (void)cycle_.release();
  (void)loop_.release();
  (void)link_.release();
}

nlohmann::json LabSession::stop_and_report_drivers() {
  if (loop_ && !loop_->stop()) return driver_report_.snapshot();  // a driver call is stuck: leave them all as they are
  // Their I/O threads end here, so what they counted can be read.
  for (hal::LifecycleComponent* c : {static_cast<hal::LifecycleComponent*>(r1_.get()), static_cast<hal::LifecycleComponent*>(r2_.get()),
                                     static_cast<hal::LifecycleComponent*>(r1_gripper_.get()),
                                     static_cast<hal::LifecycleComponent*>(gripper_.get()),
                                     static_cast<hal::LifecycleComponent*>(base_driver_.get()),
                                     static_cast<hal::LifecycleComponent*>(camera_.get())})
    if (c != nullptr && c->is_active()) (void)c->deactivate();
  for (auto& [name, d] : instruments_)
    if (d->is_active()) (void)d->deactivate();
  return driver_report_.snapshot();
}

std::pair<std::string, hal::LinkHealth> LabSession::instrument_health() {
  for (auto& [name, d] : instruments_)
    if (const hal::LinkHealth h = d->health(); !h.ok) return {name, h};
  return {"", hal::LinkHealth{}};
}

void LabSession::apply_fault_script() {
  const DriverReport::SimPeerFaults& wire = driver_report_.sim_faults;
  auto need = [](bool present, const char* what) {
    if (!present) throw std::logic_error(std::string("fault script: ") + what + " needs that device's simulated side in this process (peer: sim)");
  };
  if (faults_.abort_next_base_mission) {
    need(static_cast<bool>(wire.abort_next_base_mission), "abort_next_base_mission (drivers.base: mir)");
    wire.abort_next_base_mission();
    faults_.abort_next_base_mission = false;
  }
  if (faults_.drop_r1_egm_ms > 0.0) {
    need(static_cast<bool>(wire.drop_r1_egm_until), "drop_r1_egm_ms (drivers.r1: abb_egm)");
    wire.drop_r1_egm_until(clock_->now_ns() + static_cast<std::int64_t>(faults_.drop_r1_egm_ms * 1e6));
    faults_.drop_r1_egm_ms = 0.0;
  }
  if (faults_.stall_r2_gripper_ms > 0) {
    need(static_cast<bool>(wire.stall_r2_gripper_ms), "stall_r2_gripper_ms (drivers.r2_gripper: onrobot)");
    wire.stall_r2_gripper_ms(faults_.stall_r2_gripper_ms);
    faults_.stall_r2_gripper_ms = 0;
  }
  if (!world_) {
    if (faults_.hide_marker_frames > 0 || faults_.lost_frames > 0 || faults_.marker_never_visible || faults_.false_contacts > 0 ||
        !faults_.false_contact_touches.empty() || faults_.camera_clock_offset_s != 0.0)
      throw std::logic_error("fault script: world faults need the world in this process (platehand hil has its own --faults)");
    return;
  }
  world_->faults().hide_marker_frames += faults_.hide_marker_frames;
  faults_.hide_marker_frames = 0;
  world_->faults().lost_frames += faults_.lost_frames;
  faults_.lost_frames = 0;
  world_->faults().marker_never_visible = faults_.marker_never_visible;
  world_->faults().camera_clock_offset_ns = static_cast<std::int64_t>(faults_.camera_clock_offset_s * 1e9);
}

void LabSession::set_instrument_pose(const std::string& name, const Eigen::Isometry3d& T_map_inst) {
  need_world("set_instrument_pose").set_instrument_pose(name, T_map_inst);
}

void LabSession::teach_vl_handover(const std::string& name) {
  executor_->teach_vl_handover(name, need_world("teach_vl_handover").T_map_instrument(name));
}

void LabSession::put_plate_in(const std::string& name) {
  if (world_) world_->put_plate_in(name);  // else platehand hil's world put it there at its start
  executor_->assume_plate_in(name);
}

void LabSession::give_plate_to_r2() {
  // Fingers closing, then the plate between them (as an operator hands it over).
  need_world("give_plate_to_r2").put_plate_in_r2();
  if (!executor_->assume_plate_in_gripper()) throw std::runtime_error("fixture: R2 did not grip the plate it was given");
}

void LabSession::adopt_custody(const std::string& plate_at) {
  if (plate_at == "R2") executor_->assume_plate_held_by_r2();
  else if (plate_at == "none") executor_->assume_no_plate();
  else executor_->assume_plate_in(plate_at);  // throws on an unknown instrument
}

void LabSession::remove_plate() {
  need_world("remove_plate").remove_plate();
  executor_->assume_no_plate();
}

void LabSession::judge(StepRecord& rec) {
  // The referee only scores: what it finds goes into the record and never into rec.ok or
  // rec.error, which are the controller's own view of the step (what it sensed).
  if (!world_) return;  // no referee here: platehand hil's judges (score stays -1)
  const auto placements = world_->placements();
  if (rec.action != "place") {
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
  const drivers::sim::PlacementRecord& p = placements.back();
  placements_judged_ = placements.size();
  const drivers::sim::PlacementOutcome& o = p.outcome;
  rec.released = true;
  rec.score = o.score;
  rec.outcome = o.label();
  rec.dx_mm = o.dx_m * 1e3;
  rec.dy_mm = o.dy_m * 1e3;
  rec.dyaw_deg = geometry::rad_to_deg(o.dyaw_rad);
  if (o.score < 1.0)
    rec.judgement = std::string(o.reason) + " (" + fmt(o.footprint_excursion_m * 1e3, 2) + " mm past the edge, corners " +
                    fmt(o.lowest_corner_m * 1e3, 1) + " to " + fmt(o.highest_corner_m * 1e3, 1) + " mm above the seat, tilt " +
                    fmt(geometry::rad_to_deg(o.tilt_rad), 1) + " deg)";
}

StepRecord LabSession::do_step(const config::ProtocolStep& step, int run_index, const ProgressFn& progress) {
  apply_fault_script();
  StepRecord rec = executor_->do_step(step, run_index, progress);
  judge(rec);
  return rec;
}

RunRecord LabSession::run_steps(const std::vector<config::ProtocolStep>& steps, int run_index, const ProgressFn& progress,
                               const std::function<void(const StepRecord&)>& after_step) {
  apply_fault_script();
  if (world_ && !executor_->plate_in_gripper() && world_->plate_location().empty() && !steps.empty() &&
      steps.front().action == config::StepAction::kPick && lab_.storage())
    put_plate_in(lab_.storage()->name);  // a fresh plate in storage for each run
  return executor_->run_steps(steps, run_index, progress, [this, &after_step](StepRecord& rec) {
    judge(rec);
    if (after_step) after_step(rec);
  });
}

void LabSession::idle(double seconds) { link_->hold_for(seconds); }

RunRecord LabSession::run_protocol(int run_index, const ProgressFn& progress) {
  apply_fault_script();
  if (world_ && !executor_->plate_in_gripper() && world_->plate_location().empty() && lab_.storage())
    put_plate_in(lab_.storage()->name);  // a fresh plate in storage for each run
  return executor_->run_protocol(run_index, progress, [this](StepRecord& rec) { judge(rec); });
}

}  // namespace platehand::app
