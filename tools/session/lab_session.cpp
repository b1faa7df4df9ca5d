#include "tools/session/lab_session.hpp"

#include <stdexcept>

#include <opencv2/core/utility.hpp>

#include "drivers/sim/world/sim_params.hpp"
#include "geometry/se3.hpp"
#include "tools/bringup/device_table.hpp"

namespace platehand::app {

using config::DriverDevice;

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
  if (!bringup::world_is_remote(robot_)) {
    world_ = std::make_unique<drivers::sim::SimWorld>(drivers::sim::parse_sim_params(robot_), lab_, seed, *clock_);
    drivers::sim::SimCell& cell = world_->cell();
    // Arms at home before the loop starts (the world's initial state).
    const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
    cell.set_arm_pose(drivers::sim::ArmId::kR1, geometry::make_pose(down, fsm::executor::kHomeTcp), clock_->now_ns());
    cell.set_arm_pose(drivers::sim::ArmId::kR2, geometry::make_pose(down, fsm::executor::kHomeTcp), clock_->now_ns());
    // With a simulated peer on the real clock the world steps on its own thread, so the
    // RT thread's read() is what it is with a real device.
    if (bringup::needs_world_thread(robot_))
      world_thread_ = std::make_unique<drivers::sim::SimDeviceThread>(*clock_, robot_.loop.period_ns);
    in_process_ = std::make_unique<drivers::sim::InProcessWorld>(cell, world_.get(), world_thread_.get());
  }

  // Drivers, as robot.yaml's drivers: chooses them, through the device table.
  const bringup::BringUpContext ctx{robot_, &lab_, *clock_, &driver_report_, in_process_.get(), in_process_.get(), seed};
  r1_ = bringup::make_arm(DriverDevice::kR1, ctx);
  r2_ = bringup::make_arm(DriverDevice::kR2, ctx);
  r1_ft_ = bringup::make_r1_force_torque(ctx);  // after R1: it samples where R1 was stepped to
  r1_gripper_ = bringup::make_gripper(DriverDevice::kR1Gripper, ctx);
  gripper_ = bringup::make_gripper(DriverDevice::kR2Gripper, ctx);
  camera_ = bringup::make_camera(ctx);
  base_ = bringup::make_base(ctx);
  fsm::executor::ExecutorDevices devices;
  for (const auto& i : lab_.instruments) {
    std::unique_ptr<hal::InstrumentInterface> d = bringup::make_instrument(i, ctx);
    devices.instruments[i.name] = d.get();
    instruments_[i.name] = std::move(d);
  }

  // The RT thread, from here to the destructor.
  geometry::MotionLimits r2_limits = robot_.touch.params.transfer_limits;
  r2_limits.max_speed_mps = 0.10;  // carrying a plate: gentle
  cycle_ = std::make_unique<fsm::ControllerCycle>(*r1_, *r1_ft_, *r1_gripper_, *r2_, *gripper_, robot_.touch.params,
                                                  robot_.touch.params.transfer_limits, r2_limits,
                                                  bringup::arm_stale_after_ns(robot_), bringup::force_torque_stale_after_ns(robot_));
  loop_ = std::make_unique<rt::RtLoopThread>(*clock_, robot_.loop.period_ns, *cycle_, robot_.rt);
  loop_->set_progress_timeout(std::chrono::nanoseconds(static_cast<std::int64_t>(robot_.loop.progress_timeout_s * 1e9)));
  loop_->start();
  link_ = std::make_unique<fsm::executor::ControllerLink>(*loop_, *cycle_);

  devices.link = link_.get();
  devices.camera = camera_.get();
  devices.base = base_.get();
  executor_ = std::make_unique<fsm::executor::StationExecutor>(robot_, lab_, devices, strategy);
  if (world_) install_referee();
  // The plate starts in storage: the world puts it there (platehand hil does the same).
  if (const auto* storage = lab_.storage()) put_plate_in(storage->name);
  link_->hold_for(0.05);
  // R2's gripper has been left as it is: what it reports must agree with that start.
  (void)executor_->check_gripper_against_custody();
}

void LabSession::install_referee() {
  referee_ = std::make_unique<drivers::sim::SessionReferee>(*world_, in_process_->peer_faults(), *clock_);
  executor_->hooks().before_touch = [this](const geometry::PlannedTouch& t) {
    referee_->before_touch(faults_, t.point_ref, t.outward_normal_ref);
  };
  executor_->hooks().after_touches = [this] { referee_->after_touches(); };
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
  (void)in_process_.release();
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
                                     static_cast<hal::LifecycleComponent*>(base_.get()),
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
  if (referee_) {
    referee_->apply(faults_);
    return;
  }
  const bool wire = faults_.abort_next_base_mission || faults_.drop_r1_egm_ms > 0.0 || faults_.stall_r2_gripper_ms > 0;
  if (wire)
    throw std::logic_error("fault script: wire faults need that device's simulated side in this process (peer: sim)");
  if (faults_.has_world_faults())
    throw std::logic_error("fault script: world faults need the world in this process (platehand hil has its own --faults)");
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
  if (referee_) referee_->judge(rec);  // else platehand hil's judges (score stays -1)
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
  if (world_ && !executor_->plate_in_gripper() && world_->plates_outside_discard() == 0 && !steps.empty() &&
      steps.front().action == config::StepAction::kPick && lab_.storage())
    put_plate_in(lab_.storage()->name);  // a fresh plate in storage for each run
  return executor_->run_steps(steps, run_index, progress, [this, &after_step](StepRecord& rec) {
    judge(rec);
    if (after_step) after_step(rec);
  });
}

void LabSession::idle(double seconds) { link_->hold_for(seconds); }

fsm::batch::BatchRecord LabSession::run_batch(const config::BatchConfig& batch, fsm::scheduler::Policy policy,
                                              const ProgressFn& progress, bool put_plates,
                                              const std::function<void(const StepRecord&)>& after_step,
                                              const fsm::scheduler::ActionTimes& times) {
  apply_fault_script();
  if (world_ && put_plates) {
    world_->remove_plate();
    std::string held;
    for (const fsm::executor::PlateCustody& p : fsm::batch::start_custody(batch, lab_)) {
      if (p.held()) {
        held = p.id;
        continue;
      }
      world_->add_plate(p.id, p.instrument, fsm::batch::world_slot(p, lab_));
    }
    if (!held.empty()) {  // fingers closing, then the plate between them (as an operator hands it over)
      world_->add_plate_in_r2(held);
      if (!executor_->assume_plate_in_gripper()) throw std::runtime_error("fixture: R2 did not grip plate " + held);
    }
  }
  return fsm::batch::run_batch(*executor_, lab_, batch, policy, times, progress, [this, &after_step](StepRecord& rec) {
    judge(rec);
    if (after_step) after_step(rec);
  });
}

RunRecord LabSession::run_protocol(int run_index, const ProgressFn& progress) {
  apply_fault_script();
  if (world_ && !executor_->plate_in_gripper() && world_->plates_outside_discard() == 0 && lab_.storage())
    put_plate_in(lab_.storage()->name);  // a fresh plate in storage for each run
  return executor_->run_protocol(run_index, progress, [this](StepRecord& rec) { judge(rec); });
}

}  // namespace platehand::app
