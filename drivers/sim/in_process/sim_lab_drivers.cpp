#include "drivers/sim/in_process/sim_lab_drivers.hpp"

#include <algorithm>
#include <cmath>

#include "geometry/se3.hpp"

namespace platehand::drivers::sim {

namespace {
// Uniform within the bound, or (the study profile, as the study assumes of its ranges,
// section 2.3) normal with the bound as two sigma.
Eigen::Isometry3d planar_error(double bound_m, double bound_rad, bool gaussian, std::mt19937_64& rng) {
  if (gaussian) {
    std::normal_distribution<double> n(0.0, 0.5);
    return geometry::make_pose_rpy(bound_m * n(rng), bound_m * n(rng), 0, 0, 0, bound_rad * n(rng));
  }
  std::uniform_real_distribution<double> u(-1, 1);
  return geometry::make_pose_rpy(bound_m * u(rng), bound_m * u(rng), 0, 0, 0, bound_rad * u(rng));
}
constexpr double kTurnRateRadPerS = 0.5;
constexpr double kSettleS = 1.0;
}  // namespace

SimMobileBase::SimMobileBase(SimWorld& world) : world_(world) {
  estimate_.T_map_base = world_.T_map_base_true();
  estimate_.position_error_bound_m = 0.0;  // starts where it was put
  target_station_ = world_.current_station();
  battery_accounted_ns_ = world_.clock().now_ns();
  published_charge_ns_.store(battery_accounted_ns_);
}

void SimMobileBase::account_battery(std::int64_t until_ns, bool was_moving) {
  if (until_ns <= battery_accounted_ns_) return;
  const double seconds = static_cast<double>(until_ns - battery_accounted_ns_) * 1e-9;
  battery_accounted_ns_ = until_ns;
  charge_percent_ = std::max(0.0, charge_percent_ - seconds * (was_moving ? kDrainDrivingPercentPerS : kDrainStandingPercentPerS));
  published_charge_percent_.store(charge_percent_);
  published_charge_ns_.store(until_ns);
}

hal::BaseBattery SimMobileBase::battery() {
  hal::BaseBattery b;
  b.known = true;
  b.charge_percent = published_charge_percent_.load();
  b.reported_ns = published_charge_ns_.load();
  return b;
}

hal::BaseRequestStatus SimMobileBase::navigate_to(std::string_view waypoint) {
  if (motion().state == hal::BaseMotionState::kMoving) return hal::BaseRequestStatus::kBusy;
  const config::StationConfig* station = nullptr;
  for (const auto& s : world_.lab().stations)
    if (s.name == waypoint) station = &s;
  if (!station) return hal::BaseRequestStatus::kUnknownWaypoint;
  const auto& base = world_.lab().base;
  const double distance = (station->T_map_waypoint.translation() - estimate_.T_map_base.translation()).norm();
  const double turn = std::abs(geometry::rotation_error_rad(station->T_map_waypoint, estimate_.T_map_base));
  start_motion(*station, base.slam_error_m, base.slam_error_rad, false,
               distance / base.speed_mps + turn / kTurnRateRadPerS + kSettleS);
  return hal::BaseRequestStatus::kAccepted;
}

hal::BaseRequestStatus SimMobileBase::dock_at(std::string_view marker) {
  if (motion().state == hal::BaseMotionState::kMoving) return hal::BaseRequestStatus::kBusy;
  const config::StationConfig* station = nullptr;
  for (const auto& s : world_.lab().stations)
    if (s.vl_marker == marker || (s.vl_marker.empty() && s.name == marker)) station = &s;
  if (!station) return hal::BaseRequestStatus::kUnknownMarker;
  const auto& base = world_.lab().base;
  // The VL marker's docking pose is the station's waypoint.
  start_motion(*station, base.vl_error_m, base.vl_error_rad, true, base.dock_time_s);
  return hal::BaseRequestStatus::kAccepted;
}

void SimMobileBase::start_motion(const config::StationConfig& station, double error_m, double error_rad, bool docked,
                                 double duration_s) {
  target_ = station.T_map_waypoint;
  true_target_ = target_ * planar_error(error_m, error_rad, world_.params().base_errors_gaussian, world_.rng());
  target_station_ = station.name;
  target_bound_m_ = error_m;
  target_docked_ = docked;
  account_battery(world_.clock().now_ns(), false);  // it stood until now
  ++motion_.request;
  motion_.state = hal::BaseMotionState::kMoving;
  motion_.expected_end_ns = world_.clock().now_ns() + static_cast<std::int64_t>(duration_s * 1e9);
}

hal::BaseMotion SimMobileBase::motion() {
  const std::int64_t now = world_.clock().now_ns();
  if (motion_.state == hal::BaseMotionState::kMoving) account_battery(std::min(now, motion_.expected_end_ns), true);
  account_battery(now, false);  // a no-op while it still drives
  if (motion_.state == hal::BaseMotionState::kMoving && now >= motion_.expected_end_ns) {
    world_.base_arrived(true_target_, target_station_);
    estimate_.T_map_base = target_;
    estimate_.position_error_bound_m = target_bound_m_;
    estimate_.docked = target_docked_;
    estimate_.header.stamp_ns = world_.clock().now_ns();
    ++estimate_.header.sequence;
    motion_.state = hal::BaseMotionState::kArrived;
  }
  return motion_;
}

hal::BasePoseEstimate SimMobileBase::pose_estimate() {
  (void)motion();
  return estimate_;
}

hal::InstrumentError SimInstrumentDriver::command(InstrumentCommand c, int position) {
  SimInstrument& device = world_.instrument_state(name_);
  device.tick(now_s());
  last_error_ = device.command(c, now_s(), position);
  return last_error_;
}

hal::InstrumentError SimInstrumentDriver::prepare_for_output(int position) {
  SimInstrument& device = world_.instrument_state(name_);
  const bool presenting = device.is_store() && device.state() == InstrumentState::kIdle;
  const hal::InstrumentError e = command(InstrumentCommand::kPrepareForOutput, position);
  // The store's mechanism brings the slot's plate to the transfer nest.
  if (e == hal::InstrumentError::kNone && presenting && !world_.present_plate(name_, position)) {
    (void)command(InstrumentCommand::kReportFault);
    last_error_ = hal::InstrumentError::kNoLabware;
  }
  return last_error_;
}

hal::InstrumentError SimInstrumentDriver::labware_delivered() {
  SimInstrument& device = world_.instrument_state(name_);
  if (device.state() == InstrumentState::kReadyForInput && !world_.plate_seated_in(name_)) {
    last_error_ = hal::InstrumentError::kNoLabware;
    return last_error_;
  }
  const hal::InstrumentError e = command(InstrumentCommand::kLabwareDelivered);
  // A store takes the nest's plate into the slot it was prepared for.
  if (e == hal::InstrumentError::kNone && device.is_store()) (void)world_.store_plate(name_, device.position());
  return e;
}

hal::InstrumentStatus SimInstrumentDriver::status() {
  SimInstrument& device = world_.instrument_state(name_);
  device.tick(now_s());
  hal::InstrumentStatus s;
  s.state = device.state();
  s.busy = device.state() == InstrumentState::kRunning;
  s.busy_until_ns = s.busy ? static_cast<std::int64_t>(device.run_ends_at_s() * 1e9) : 0;
  s.last_error = last_error_;
  s.slots_full = device.slots_full();
  return s;
}

}  // namespace platehand::drivers::sim
