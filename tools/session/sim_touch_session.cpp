#include "tools/session/sim_touch_session.hpp"

#include <chrono>
#include <stdexcept>
#include <thread>

#include "drivers/sim/world/sim_params.hpp"
#include "tools/bringup/device_table.hpp"

namespace platehand::app {

namespace {
std::unique_ptr<rt::Clock> make_clock(const config::RobotConfig& c) {
  if (c.loop.clock == config::ClockKind::kReal) return std::make_unique<rt::MonotonicClock>();
  return std::make_unique<rt::VirtualClock>(0);
}
constexpr std::uint32_t kTouchFinished = 1;
}  // namespace

Eigen::Matrix3d SimTouchSession::probe_orientation_world() {
  return Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

TouchRig::TouchRig(const config::RobotConfig& config, std::uint64_t seed, rt::Clock& clock) {
  drivers::sim::SimCellParams params = drivers::sim::parse_sim_params(config).cell;
  params.seed = seed;
  cell = std::make_unique<drivers::sim::SimCell>(params);
  // The harness places the arm by hand between trials (SceneEdit kArmPose), which no
  // real controller allows: these sessions drive the simulated arm only.
  if (config.drivers.r1.type != "sim")
    throw config::ConfigError(config.drivers.r1.file, config.drivers.r1.path + ".type",
                              "probe and the touch evals place the simulated arm by hand between trials; they need "
                              "type: sim (an abb_egm arm is exercised by `platehand run`)");
  arm = std::make_unique<drivers::sim::SimArmDriver>(*cell, drivers::sim::ArmId::kR1, clock);
  if (arm->configure() != hal::CallbackReturn::kSuccess || arm->activate() != hal::CallbackReturn::kSuccess)
    throw std::runtime_error("sim arm R1 failed to activate");
  in_process = std::make_unique<drivers::sim::InProcessWorld>(*cell, nullptr, nullptr);
  const bringup::BringUpContext ctx{config, nullptr, clock, nullptr, in_process.get(), in_process.get(), seed};
  force_torque = bringup::make_r1_force_torque(ctx);
  touch_cycle = std::make_unique<fsm::TouchCycle>(*arm, *force_torque, config.touch.params, config.loop.stale_after_ns,
                                                  bringup::force_torque_stale_after_ns(config));
  loop = std::make_unique<rt::FixedRateLoop>(clock, config.loop.period_ns);
}

hal::ReturnType SimTouchSession::ProbeCycle::read(const rt::CycleTime& time) noexcept {
  events_ = 0;
  ProbeCommand c;
  if (commands.read_from_rt(c) && c.sequence != status_.sequence) {
    touch_.request_touch(c.request);
    status_.sequence = c.sequence;
    status_.finished = false;
    status_.cycles = 0;
  }
  cycle_result_ = touch_.read(time);
  return hal::ReturnType::kOk;
}

hal::ReturnType SimTouchSession::ProbeCycle::update(const rt::CycleTime& time) noexcept {
  cycle_result_ = hal::worst(cycle_result_, touch_.update(time));
  return hal::ReturnType::kOk;
}

hal::ReturnType SimTouchSession::ProbeCycle::write(const rt::CycleTime& time) noexcept {
  cycle_result_ = hal::worst(cycle_result_, touch_.write(time));
  if (status_.sequence != 0 && !status_.finished) {
    ++status_.cycles;
    if (recording.load(std::memory_order_relaxed))
      (void)samples.push_from_rt(ProbeSample{touch_.last_state(), touch_.last_force_torque()});
    // A failed cycle ends the touch too; the routine's own result says what failed.
    if (touch_.last_outputs().finished || cycle_result_ != hal::ReturnType::kOk) {
      status_.finished = true;
      status_.result = touch_.routine().result();
      events_ = kTouchFinished;
    }
  }
  status.write_from_rt(status_);
  return cycle_result_;
}

SimTouchSession::SimTouchSession(const config::RobotConfig& config, std::uint64_t seed)
    : config_(config), clock_(make_clock(config_)), start_ns_(clock_->now_ns()), rig_(config_, seed, *clock_) {
  for (std::size_t i = 0; i < rig_.cell->box_count(); ++i) boxes_.push_back(rig_.cell->box(i));
  probe_ = std::make_unique<ProbeCycle>(*rig_.touch_cycle);
  loop_ = std::make_unique<rt::RtLoopThread>(*clock_, config_.loop.period_ns, *probe_, config_.rt);
  loop_->set_progress_timeout(std::chrono::nanoseconds(static_cast<std::int64_t>(config_.loop.progress_timeout_s * 1e9)));
  loop_->start();
}

SimTouchSession::~SimTouchSession() {
  if (loop_) loop_->stop();
}

void SimTouchSession::push(const drivers::sim::SceneEdit& edit) {
  for (int tries = 0; !rig_.cell->edits().push_from_non_rt(edit); ++tries) {
    if (tries > 1000) throw std::runtime_error("sim touch session: the cell's edit ring stays full");
    if (loop_->is_virtual()) (void)loop_->advance_virtual(clock_->now_ns() + config_.loop.period_ns, 0);
    else std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void SimTouchSession::set_box_pose(std::size_t index, const Eigen::Isometry3d& T_world_box) {
  drivers::sim::SceneEdit e;
  e.kind = drivers::sim::SceneEdit::Kind::kBoxPose;
  e.index = index;
  e.boxes[0].T_world_box = T_world_box;
  boxes_.at(index).T_world_box = T_world_box;
  push(e);
}

void SimTouchSession::set_obstacle(const drivers::sim::OrientedBox& obstacle) {
  drivers::sim::SceneEdit e;
  e.kind = drivers::sim::SceneEdit::Kind::kObstacle;
  e.obstacle = obstacle;
  push(e);
}

void SimTouchSession::clear_obstacle() {
  drivers::sim::SceneEdit e;
  e.kind = drivers::sim::SceneEdit::Kind::kClearObstacle;
  push(e);
}

void SimTouchSession::drain_samples() {
  ProbeSample s;
  while (probe_->samples.pop_from_non_rt(s))
    if (on_cycle) on_cycle(s.arm, s.ft);
}

SimTouchOutcome SimTouchSession::touch(const Eigen::Vector3d& face_point_world, const Eigen::Vector3d& normal_world,
                                       double standoff_m, double approach_speed_mps, bool pre_position) {
  using drivers::sim::ArmId;
  const Eigen::Isometry3d& T_world_base = rig_.cell->arm_params(ArmId::kR1).T_world_base;
  const Eigen::Isometry3d T_base_world = T_world_base.inverse();
  const Eigen::Vector3d n = normal_world.normalized();

  Eigen::Isometry3d T_world_standoff = Eigen::Isometry3d::Identity();
  T_world_standoff.linear() = probe_orientation_world();
  T_world_standoff.translation() = face_point_world + n * (probe_radius_m() + standoff_m);
  if (pre_position) {
    drivers::sim::SceneEdit move;
    move.kind = drivers::sim::SceneEdit::Kind::kArmPose;
    move.index = 0;
    move.T_base_tcp = T_base_world * T_world_standoff;
    move.T_base_tcp.translation() += T_base_world.linear() * n * 0.010;
    push(move);
  }
  drivers::sim::SceneEdit reset;
  reset.kind = drivers::sim::SceneEdit::Kind::kResetContactStats;
  reset.index = 0;
  push(reset);

  ProbeCommand command;
  command.sequence = ++sequence_;
  command.request.T_base_standoff = T_base_world * T_world_standoff;
  command.request.approach_direction_base = T_base_world.linear() * (-n);
  command.request.approach_speed_mps = approach_speed_mps;
  command.request.max_travel_m = config_.touch.max_travel_m;
  command.request.retract_distance_m = config_.touch.retract_m;
  probe_->recording.store(static_cast<bool>(on_cycle), std::memory_order_relaxed);
  probe_->commands.write_from_non_rt(command);

  // Wait for the touch to end (60 s of loop time at most), in slices so the sample ring
  // is drained before it fills.
  const std::int64_t deadline = clock_->now_ns() + 60'000'000'000;
  ProbeStatus status;
  for (;;) {
    if (loop_->is_virtual()) {
      (void)loop_->advance_virtual(std::min(deadline, clock_->now_ns() + 500'000'000), kTouchFinished);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    drain_samples();
    (void)probe_->status.read_from_non_rt(status);
    if ((status.sequence == command.sequence && status.finished) || clock_->now_ns() >= deadline) break;
  }
  drain_samples();
  (void)rig_.cell->truth_out().read_from_non_rt(truth_);
  const drivers::sim::CellTruth& truth = truth_;
  SimTouchOutcome out;
  out.result = status.result;
  out.cycles = status.cycles;
  out.contact_centre_world = T_world_base * out.result.contact_point_base;
  out.approach_world = -n;
  out.first_true_contact_ns = truth.first_contact_ns[0];
  out.true_peak_force_n = truth.peak_contact_force_n[0];
  return out;
}

}  // namespace platehand::app
