#pragma once
// The mobile base and the instruments of the simulated world, behind their HAL
// interfaces (hal/mobile_base.hpp, hal/instrument.hpp). Non-RT.
#include <atomic>
#include <cstdint>
#include <random>
#include <string>

#include "drivers/sim/world/sim_world.hpp"
#include "hal/instrument.hpp"
#include "hal/mobile_base.hpp"

namespace platehand::drivers::sim {

// SLAM navigation to a station's waypoint lands within the lab's slam_error bounds of
// it; docking at the station's VL marker within vl_error (uniform, study 2.1). The base
// believes it is exactly where it was sent and reports its error bound.
class SimMobileBase final : public hal::MobileBaseInterface {
 public:
  explicit SimMobileBase(SimWorld& world);
  hal::BaseRequestStatus navigate_to(std::string_view waypoint_name) override;
  hal::BaseRequestStatus dock_at(std::string_view vl_marker_name) override;
  hal::BaseMotion motion() override;
  hal::BasePoseEstimate pose_estimate() override;
  // The simulated base is this process's own: it cannot lose its link.
  hal::BaseHealth health() override {
    hal::BaseHealth h;
    h.ok = is_active();
    if (!h.ok) h.set_cause("the simulated base is not active");
    return h;
  }
  // The simulated battery: it starts at kStartChargePercent and drains while the base
  // drives and, more slowly, while it stands (there is no charger in the simulated lab).
  // Updated on the executor's calls; read here from any thread.
  hal::BaseBattery battery() override;
  static constexpr double kStartChargePercent = 87.0;
  // A MiR 250 runs about 8 h on a charge (its datasheet's running time): 100 % / 8 h
  // driving; standing, the computers and sensors alone draw about a third of that.
  static constexpr double kDrainDrivingPercentPerS = 100.0 / (8 * 3600.0);
  static constexpr double kDrainStandingPercentPerS = kDrainDrivingPercentPerS / 3.0;

 private:
  // The base sets off to `station`, landing within the error bounds, for `duration_s`.
  void start_motion(const config::StationConfig& station, double error_m, double error_rad, bool docked, double duration_s);
  // The drain from the last account until `until_ns`, at the rate of what the base was
  // doing meanwhile (the executor's thread).
  void account_battery(std::int64_t until_ns, bool was_moving);
  SimWorld& world_;
  std::int64_t battery_accounted_ns_ = 0;
  double charge_percent_ = kStartChargePercent;
  std::atomic<double> published_charge_percent_{kStartChargePercent};
  std::atomic<std::int64_t> published_charge_ns_{0};
  hal::BaseMotion motion_;
  hal::BasePoseEstimate estimate_;
  Eigen::Isometry3d target_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d true_target_ = Eigen::Isometry3d::Identity();
  std::string target_station_;
  double target_bound_m_ = 0.0;
  bool target_docked_ = false;
};

// One instrument's labware-transfer site. Its plate sensor sees a plate only when the
// plate lies flat on its seat (the nest sensor; the referee plays no part).
class SimInstrumentDriver final : public hal::InstrumentInterface {
 public:
  SimInstrumentDriver(SimWorld& world, std::string name, config::InstrumentKind kind)
      : world_(world), name_(std::move(name)), kind_(kind) {}
  hal::InstrumentError prepare_for_input(int position) override { return command(InstrumentCommand::kPrepareForInput, position); }
  hal::InstrumentError labware_delivered() override;
  hal::InstrumentError start_run() override { return command(InstrumentCommand::kStartRun); }
  hal::InstrumentError prepare_for_output(int position) override;
  hal::InstrumentError labware_removed() override { return command(InstrumentCommand::kLabwareRemoved); }
  hal::InstrumentError report_fault() override { return command(InstrumentCommand::kReportFault); }
  hal::InstrumentStatus status() override;
  hal::LinkHealth health() override { return {}; }  // in this process: always answers

 private:
  hal::InstrumentError command(InstrumentCommand c, int position = 0);
  double now_s() const { return static_cast<double>(world_.clock().now_ns()) * 1e-9; }
  SimWorld& world_;
  std::string name_;
  config::InstrumentKind kind_;
  hal::InstrumentError last_error_ = hal::InstrumentError::kNone;
};

}  // namespace platehand::drivers::sim
