#include "tools/app/sim_touch_session.hpp"

#include <stdexcept>

#include "drivers/sim/sim_params.hpp"
#include "tools/app/driver_registry.hpp"

namespace platehand::app {

Eigen::Matrix3d SimTouchSession::probe_orientation_world() {
  return Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

SimTouchSession::SimTouchSession(const config::RobotConfig& config, std::uint64_t seed)
    : config_(config) {
  if (config_.loop.clock == config::ClockKind::kReal) clock_ = std::make_unique<rt::MonotonicClock>();
  else clock_ = std::make_unique<rt::VirtualClock>(0);
  start_ns_ = clock_->now_ns();
  drivers::sim::SimCellParams params = drivers::sim::parse_sim_params(config_).cell;
  params.seed = seed;
  cell_ = std::make_unique<drivers::sim::SimCell>(params);
  arm_ = std::make_unique<drivers::sim::SimArmDriver>(*cell_, drivers::sim::ArmId::kR1, *clock_);
  if (arm_->configure() != hal::CallbackReturn::kSuccess || arm_->activate() != hal::CallbackReturn::kSuccess)
    throw std::runtime_error("sim arm R1 failed to activate");
  force_torque_ = make_r1_force_torque(config_, *cell_, *clock_);
  touch_cycle_ = std::make_unique<fsm::TouchCycle>(*arm_, *force_torque_, config_.touch.params, config_.loop.stale_after_ns,
                                                   force_torque_stale_after_ns(config_));
  loop_ = std::make_unique<rt::FixedRateLoop>(*clock_, config_.loop.period_ns);
}

SimTouchOutcome SimTouchSession::touch(const Eigen::Vector3d& face_point_world, const Eigen::Vector3d& normal_world,
                                       double standoff_m, double approach_speed_mps, bool pre_position) {
  using drivers::sim::ArmId;
  const Eigen::Isometry3d T_base_world = cell_->arm_params(ArmId::kR1).T_world_base.inverse();
  const double radius = cell_->arm_params(ArmId::kR1).probe_sphere_radius_m;
  const Eigen::Vector3d n = normal_world.normalized();
  const Eigen::Matrix3d R_world_tcp = probe_orientation_world();

  Eigen::Isometry3d T_world_standoff = Eigen::Isometry3d::Identity();
  T_world_standoff.linear() = R_world_tcp;
  T_world_standoff.translation() = face_point_world + n * (radius + standoff_m);
  if (pre_position) {
    Eigen::Isometry3d T_world_pre = T_world_standoff;
    T_world_pre.translation() += n * 0.010;
    cell_->set_arm_pose(ArmId::kR1, T_base_world * T_world_pre, clock_->now_ns());
  }
  cell_->reset_first_contact(ArmId::kR1);
  cell_->reset_peak_contact_force(ArmId::kR1);

  fsm::TouchRequest request;
  request.T_base_standoff = T_base_world * T_world_standoff;
  request.approach_direction_base = T_base_world.linear() * (-n);
  request.approach_speed_mps = approach_speed_mps;
  request.max_travel_m = config_.touch.max_travel_m;
  request.retract_distance_m = config_.touch.retract_m;
  touch_cycle_->request_touch(request);

  SimTouchOutcome out;
  const std::uint64_t max_cycles =
      static_cast<std::uint64_t>(60.0 / (static_cast<double>(config_.loop.period_ns) * 1e-9));
  for (std::uint64_t i = 0; i < max_cycles; ++i) {
    const hal::ReturnType r = loop_->run_one_cycle(*touch_cycle_);
    ++out.cycles;
    if (r != hal::ReturnType::kOk) break;  // the routine's own result says what failed
    if (on_cycle) on_cycle(touch_cycle_->last_state());
    if (touch_cycle_->last_outputs().finished) break;
  }
  out.result = touch_cycle_->routine().result();
  const Eigen::Isometry3d& T_world_base = cell_->arm_params(ArmId::kR1).T_world_base;
  out.contact_centre_world = T_world_base * out.result.contact_point_base;
  out.approach_world = -n;
  out.first_true_contact_ns = cell_->first_contact_ns(ArmId::kR1);
  out.true_peak_force_n = cell_->peak_contact_force_n(ArmId::kR1);
  return out;
}

}  // namespace platehand::app
