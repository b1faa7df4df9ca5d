#include "drivers/sim/hil/hil_world.hpp"
#include "drivers/sim/hil/hil_world_devices.hpp"

#include <cmath>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

#include <linux/can/error.h>
#include <yaml-cpp/yaml.h>

#include "config/yaml_reader.hpp"
#include "drivers/can/can_bus.hpp"
#include "drivers/driver_entry.hpp"
#include "drivers/canopen_gripper/gripper_params.hpp"
#include "drivers/robotous_rft/rft_params.hpp"
#include "drivers/sim/device_ends/cia402_drive.hpp"
#include "drivers/sim/device_ends/egm_robot.hpp"
#include "drivers/sim/device_ends/instrument_server.hpp"
#include "drivers/sim/device_ends/mir_device.hpp"
#include "drivers/sim/device_ends/onrobot_device.hpp"
#include "drivers/sim/device_ends/rft_device.hpp"
#include "drivers/sim/in_process/sim_lab_drivers.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "drivers/sim/world/sim_world.hpp"
#include "drivers/sim/device_ends/mjpeg_server.hpp"
#include "fsm/executor/station_executor.hpp"
#include "geometry/se3.hpp"

namespace platehand::drivers::sim {

// The world thread's cycle: the arms to now, then every device side that touches the cell.
class HilWorld::WorldCycle final : public rt::LockstepParticipant {
 public:
  WorldCycle(drivers::sim::SimCell& cell, Devices& d) : cell_(cell), d_(d) {}
  hal::ReturnType read(const rt::CycleTime& t) noexcept override {
    const std::int64_t now = t.now_ns;
    cell_.advance_arm(drivers::sim::ArmId::kR1, now);
    cell_.advance_arm(drivers::sim::ArmId::kR2, now);
    // The simulated controllers' protobuf allocates: this is the world's thread, not the
    // controller's. A failing socket shows on the controller's side as a stale stream; one
    // arm's failure must not skip the other's poll, and the report counts each.
    poll_egm(*d_.egm_r1, egm_errors_r1_, now);
    poll_egm(*d_.egm_r2, egm_errors_r2_, now);
    if (session_start_ns.load(std::memory_order_relaxed) < 0 && d_.egm_r1->guided())
      session_start_ns.store(now, std::memory_order_relaxed);
    const std::int64_t silent_until = ft_silent_until_ns.load(std::memory_order_relaxed);
    // A bus-off: the controller says so on the bus (an error frame, as SocketCAN reports
    // it), nothing crosses it until the restart, then it says restarted.
    const std::int64_t off_until = bus_off_until_ns.load(std::memory_order_relaxed);
    const bool bus_off = off_until > 0 && now < off_until;
    if (bus_off && !bus_off_reported_) bus_off_reported_ = send_error_frame(CAN_ERR_BUSOFF);
    if (!bus_off && bus_off_reported_) {
      bus_off_reported_ = !send_error_frame(CAN_ERR_RESTARTED);
      bus_off_until_ns.store(0, std::memory_order_relaxed);
    }
    d_.rft->set_silent(silent_until < 0 || (silent_until > 0 && now < silent_until) || bus_off);
    d_.rft->poll(now);
    d_.r1_box->poll(now);
    if (d_.r2_box) d_.r2_box->poll(now);
    if (d_.r2_drive) {
      const std::int64_t drive_silent_until = r2_drive_silent_until_ns.load(std::memory_order_relaxed);
      d_.r2_drive->set_silent(bus_off || (drive_silent_until > 0 && now < drive_silent_until));
      d_.r2_drive->poll(now);
    }
    return hal::ReturnType::kOk;
  }
  hal::ReturnType update(const rt::CycleTime&) noexcept override { return hal::ReturnType::kOk; }
  hal::ReturnType write(const rt::CycleTime&) noexcept override { return hal::ReturnType::kOk; }
  std::uint32_t last_cycle_events() const noexcept override { return 0; }

  std::atomic<std::int64_t> session_start_ns{-1};
  // The F/T stream is silent until then; -1: for good; 0 or past: streaming.
  std::atomic<std::int64_t> ft_silent_until_ns{0};
  // The CAN bus is off until then (0: on).
  std::atomic<std::int64_t> bus_off_until_ns{0};
  // R2's CiA 402 drive answers nothing until then (gripper_timeout on the CAN gripper).
  std::atomic<std::int64_t> r2_drive_silent_until_ns{0};
  std::uint64_t egm_errors(drivers::sim::ArmId arm) const noexcept {
    return (arm == drivers::sim::ArmId::kR1 ? egm_errors_r1_ : egm_errors_r2_).load(std::memory_order_relaxed);
  }

 private:
  static void poll_egm(drivers::sim::SimEgmRobot& robot, std::atomic<std::uint64_t>& errors, std::int64_t now) noexcept {
    try {
      robot.poll(now);
    } catch (...) {
      errors.fetch_add(1, std::memory_order_relaxed);
    }
  }
  bool send_error_frame(std::uint32_t flag) noexcept {
    drivers::can::CanFrame f;
    f.id = flag;
    f.error = true;
    f.dlc = 8;
    return d_.rft->bus().send(f) == drivers::can::SendStatus::kOk;
  }
  bool bus_off_reported_ = false;
  drivers::sim::SimCell& cell_;
  Devices& d_;
  std::atomic<std::uint64_t> egm_errors_r1_{0}, egm_errors_r2_{0};
};

HilWorld::HilWorld(const config::RobotConfig& robot, const config::LabConfig& lab, std::uint64_t seed,
                   const HilEndpoints& endpoints, std::vector<HilFault> faults, const std::vector<HilPlate>& plates)
    : robot_(robot), lab_(lab), endpoints_(endpoints), devices_(std::make_unique<Devices>()), faults_(std::move(faults)) {
  world_ = std::make_unique<drivers::sim::SimWorld>(drivers::sim::parse_sim_params(robot_), lab_, seed, clock_);
  drivers::sim::SimCell& cell = world_->cell();
  // The arms at home and a plate in storage: the state a controller's session starts from.
  const Eigen::Matrix3d down = Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (auto arm : {drivers::sim::ArmId::kR1, drivers::sim::ArmId::kR2})
    cell.set_arm_pose(arm, geometry::make_pose(down, fsm::executor::kHomeTcp), clock_.now_ns());
  // The world's own truth: every instrument off its lab-file pose (the controller's map) by
  // a seeded error, so the controller finds each as it would in a real lab.
  std::mt19937_64 map_rng(seed * 0x9E3779B97F4A7C15ULL + 0x5851F42D4C957F2DULL);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const auto& i : lab_.instruments) {
    const double dx = unit(map_rng) * endpoints_.map_error_mm * 1e-3, dy = unit(map_rng) * endpoints_.map_error_mm * 1e-3;
    const double dyaw = geometry::deg_to_rad(unit(map_rng) * endpoints_.map_error_deg);
    // About the instrument's own corner, in the map's plane (instruments stand on benches).
    Eigen::Isometry3d T_map_true = i.T_map_inst;
    T_map_true.linear() = Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * i.T_map_inst.linear();
    T_map_true.translation() += Eigen::Vector3d(dx, dy, 0.0);
    world_->set_instrument_pose(i.name, T_map_true);
    truth_error_[i.name] = {{"dx_mm", dx * 1e3}, {"dy_mm", dy * 1e3}, {"dyaw_deg", geometry::rad_to_deg(dyaw)}};
  }
  if (plates.empty()) {
    if (const auto* storage = lab_.storage()) world_->put_plate_in(storage->name);
  } else {
    for (const HilPlate& p : plates) world_->add_plate(p.id, p.instrument, p.slot);  // throws naming a bad place
  }

  Devices& d = *devices_;
  auto egm = [&](drivers::sim::ArmId arm, int port) {
    drivers::sim::SimEgmRobotParams p;
    p.sensor_address = endpoints_.controller_address;
    p.sensor_port = port;
    p.bind_address = endpoints_.bind_address;
    p.seed = seed + (arm == drivers::sim::ArmId::kR1 ? 1 : 2);
    // Its RAPID program loops EGMRunPose: after a CommTimeout (a controller process that
    // stopped or restarted) EGM runs again 1 s later, so the next controller finds it streaming.
    p.restart_after_s = 1.0;
    return std::make_unique<drivers::sim::SimEgmRobot>(cell, arm, p);
  };
  d.egm_r1 = egm(drivers::sim::ArmId::kR1, endpoints_.egm_r1_port);
  d.egm_r2 = egm(drivers::sim::ArmId::kR2, endpoints_.egm_r2_port);
  {
    drivers::sim::SimRftDeviceParams p;  // the sensor's factory ids and scale, as the driver's defaults
    std::unique_ptr<drivers::can::CanBus> bus;
    try {
      bus = drivers::can::open_can_bus(endpoints_.ft_bus);
    } catch (const drivers::can::BusError& e) {
      throw std::runtime_error(std::string("sim.hil.ft_bus: ") + e.what());
    }
    d.rft = std::make_unique<drivers::sim::SimRftDevice>(cell, drivers::sim::ArmId::kR1, std::move(bus), p);
  }
  auto box = [&](drivers::onrobot::Model model, drivers::sim::OnRobotFingers fingers, int port) {
    drivers::sim::SimOnRobotParams p;
    p.model = model;
    p.fingers = fingers;
    p.bind_address = endpoints_.bind_address;
    p.port = port;
    return std::make_unique<drivers::sim::SimOnRobotComputeBox>(cell, p);
  };
  d.r1_box = box(drivers::onrobot::Model::k2fg7, drivers::sim::OnRobotFingers::kR1ToolGripper, endpoints_.r1_gripper_port);
  if (endpoints_.r2_gripper == "onrobot") {
    d.r2_box = box(drivers::onrobot::Model::kRg2, drivers::sim::OnRobotFingers::kR2PlateGripper, endpoints_.r2_gripper_port);
  } else {
    // The drive the canopen_402 driver's defaults expect, on the RFT's bus (its own handle).
    const drivers::canopen::GripperParams expected = drivers::canopen::default_gripper_params();
    drivers::sim::SimCia402Params p;
    p.node = expected.node;
    p.counts_per_mm = expected.counts_per_mm;
    p.rated_force_n = expected.rated_force_n;
    std::unique_ptr<drivers::can::CanBus> bus;
    try {
      bus = drivers::can::open_can_bus(endpoints_.ft_bus);
    } catch (const drivers::can::BusError& e) {
      throw std::runtime_error(std::string("sim.hil.ft_bus (R2's CAN gripper): ") + e.what());
    }
    d.r2_drive = std::make_unique<drivers::sim::SimCia402Drive>(cell, std::move(bus), p);
  }
  d.base = std::make_unique<drivers::sim::SimMobileBase>(*world_);
  if (d.base->configure() != hal::CallbackReturn::kSuccess || d.base->activate() != hal::CallbackReturn::kSuccess)
    throw std::runtime_error("the simulated base refused to activate");
  {
    drivers::sim::SimMirParams p;
    p.bind_address = endpoints_.bind_address;
    p.port = endpoints_.mir_port;
    p.user = endpoints_.mir_user;
    p.password = endpoints_.mir_password;
    d.mir = std::make_unique<drivers::sim::SimMir>(*d.base, lab_.stations, p);
  }
  {
    drivers::sim::SimInstrumentServerParams p;
    p.bind_address = endpoints_.bind_address;
    p.port = endpoints_.instruments_port;
    d.instruments = std::make_unique<drivers::sim::SimInstrumentServer>(*world_, p);
    d.instruments->set_call_observer([this](const std::string& i, const std::string& c) { on_instrument_call(i, c); });
  }
  {
    drivers::sim_camera::MjpegServerParams p;
    p.bind_address = endpoints_.bind_address;
    p.port = endpoints_.camera_port;
    p.fps = endpoints_.camera_fps;
    d.camera = std::make_unique<drivers::sim_camera::MjpegServer>(*world_, robot_.vision.dictionary, seed, p);
  }

  cycle_ = std::make_unique<WorldCycle>(cell, d);
  loop_ = std::make_unique<rt::RtLoopThread>(clock_, 1'000'000, *cycle_, robot_.rt);
  loop_->start();
}

HilWorld::~HilWorld() {
  stop();
  devices_.reset();  // servers close before the world they serve
}

void HilWorld::stop() {
  if (loop_) loop_->stop();
}

bool HilWorld::controller_connected() const noexcept { return cycle_->session_start_ns.load() >= 0; }

void HilWorld::on_instrument_call(const std::string& instrument, const std::string& call) {
  std::lock_guard lock(calls_mutex_);
  pending_calls_.emplace_back(instrument, call);
}

void HilWorld::fire(HilFault& f) {
  f.fired = true;
  const std::int64_t now = clock_.now_ns();
  const auto until = now + static_cast<std::int64_t>(f.ms * 1e6);
  Devices& d = *devices_;
  switch (f.kind) {
    case HilFault::Kind::kEgmDrop:
      (f.arm == "r1" ? d.egm_r1 : d.egm_r2)->drop_until(until);
      break;
    case HilFault::Kind::kFtStop:
      cycle_->ft_silent_until_ns.store(f.ms > 0 ? until : -1);
      break;
    case HilFault::Kind::kCanBusOff:
      cycle_->bus_off_until_ns.store(until);
      break;
    case HilFault::Kind::kGripperTimeout:
      if (f.arm == "r2" && d.r2_drive) cycle_->r2_drive_silent_until_ns.store(until);  // no heartbeat, no PDOs
      else (f.arm == "r1" ? d.r1_box : d.r2_box)->stall_for_ms(static_cast<int>(f.ms));
      break;
    case HilFault::Kind::kCameraFreeze:
      d.camera->freeze_until(until);
      break;
    case HilFault::Kind::kInstrumentMoved: {
      const Eigen::Isometry3d delta = geometry::make_pose(
          Eigen::AngleAxisd(geometry::deg_to_rad(f.dyaw_deg), Eigen::Vector3d::UnitZ()).toRotationMatrix(),
          Eigen::Vector3d(f.dx_mm * 1e-3, f.dy_mm * 1e-3, 0.0));
      world_->set_instrument_pose(f.instrument, world_->T_map_instrument(f.instrument) * delta);
      break;
    }
    case HilFault::Kind::kMirAbort:
      d.mir->abort_next_mission();
      break;
  }
  const double t = session_start_ns_ >= 0 ? static_cast<double>(now - session_start_ns_) * 1e-9 : 0.0;
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  o << "t=" << t << " s: " << f.label;
  fired_.push_back(o.str());
}

void HilWorld::tick() {
  devices_->mir->poll();
  if (session_start_ns_ < 0) session_start_ns_ = cycle_->session_start_ns.load();
  std::vector<std::pair<std::string, std::string>> calls;
  {
    std::lock_guard lock(calls_mutex_);
    calls.swap(pending_calls_);
  }
  for (const std::string& station : devices_->mir->take_docked_stations())
    calls.emplace_back(lab_.station(station).instrument, "docked");
  const std::int64_t now = clock_.now_ns();
  for (const auto& [instrument, call] : calls) {
    const int n = ++call_counts_[instrument + "." + call];
    for (HilFault& f : faults_)
      if (!f.fired && f.at_s < 0 && f.due_ns < 0 && f.on_instrument == instrument && f.on_call == call && f.nth == n)
        f.due_ns = now + static_cast<std::int64_t>(f.after_s * 1e9);
  }
  for (HilFault& f : faults_)
    if (!f.fired && f.due_ns >= 0 && now >= f.due_ns) fire(f);
  if (session_start_ns_ >= 0) {
    const double t = static_cast<double>(clock_.now_ns() - session_start_ns_) * 1e-9;
    for (HilFault& f : faults_)
      if (!f.fired && f.at_s >= 0 && t >= f.at_s) fire(f);
  }
}

std::vector<std::string> HilWorld::endpoint_lines() const {
  const Devices& d = *devices_;
  const std::string host = endpoints_.bind_address;
  auto tcp = [&](int port) { return host + ":" + std::to_string(port); };
  return {
      "r1          EGM (UDP)       robot controller sends from " + tcp(d.egm_r1->bound_port()) + " to " +
          endpoints_.controller_address + ":" + std::to_string(endpoints_.egm_r1_port),
      "r2          EGM (UDP)       robot controller sends from " + tcp(d.egm_r2->bound_port()) + " to " +
          endpoints_.controller_address + ":" + std::to_string(endpoints_.egm_r2_port),
      "r1_ft       RFT on CAN      " + endpoints_.ft_bus,
      "r1_gripper  Modbus TCP      " + tcp(d.r1_box->bound_port()) + " (2FG7, unit 65)",
      d.r2_box ? "r2_gripper  Modbus TCP      " + tcp(d.r2_box->bound_port()) + " (RG2, unit 65)"
               : "r2_gripper  CiA 402 on CAN  " + endpoints_.ft_bus + " (node 1)",
      "camera      MJPEG (HTTP)    http://" + tcp(d.camera->bound_port()) + "/wrist.mjpg",
      "base        MiR REST        http://" + tcp(d.mir->bound_port()) + "/api/v2.0.0 (user " + endpoints_.mir_user + ")",
      "instruments HIL JSON        http://" + tcp(d.instruments->bound_port()) + "/hil/v1/instruments",
  };
}


nlohmann::json HilWorld::report() {
  nlohmann::json placements = nlohmann::json::array();
  for (const auto& p : world_->placements()) {
    const auto& o = p.outcome;
    placements.push_back({{"plate", p.plate},
                          {"instrument", p.instrument},
                          {"score", o.score},
                          {"outcome", o.label()},
                          {"dx_mm", o.dx_m * 1e3},
                          {"dy_mm", o.dy_m * 1e3},
                          {"dyaw_deg", geometry::rad_to_deg(o.dyaw_rad)},
                          {"reason", o.reason}});
  }
  const Devices& d = *devices_;
  auto egm = [this](const drivers::sim::SimEgmRobot& r, drivers::sim::ArmId arm) {
    const auto& c = r.counters();
    return nlohmann::json{{"sent", c.sent},
                          {"targets", c.targets},
                          {"dropped", c.dropped},
                          {"bad_messages", c.bad_messages},
                          {"comm_timeouts", c.comm_timeouts},
                          {"socket_errors", cycle_->egm_errors(arm)},
                          {"round_trip_us", drivers::latency_us(r.round_trip())}};
  };
  auto r2_gripper = [&d] {
    if (d.r2_box) return nlohmann::json{{"wire", "onrobot"}, {"requests", d.r2_box->requests()}, {"commands", d.r2_box->commands()}};
    const drivers::sim::SimCia402Counters& c = d.r2_drive->counters();
    return nlohmann::json{{"wire", "canopen_402"}, {"sdo_requests", c.sdo_requests}, {"rpdos", c.rpdos},
                          {"tpdos_sent", c.tpdos_sent},   {"heartbeats_sent", c.heartbeats_sent},
                          {"bad_frames", c.bad_frames}};
  };
  const auto stats = loop_->stats_summary();
  nlohmann::json j;
  j["placements"] = placements;
  j["plate_location"] = world_->plate_location().text();
  nlohmann::json plates = nlohmann::json::array();  // every plate's place at the end, by id
  for (const SimPlate& p : world_->plates()) plates.push_back({{"id", p.id}, {"at", p.location.text()}});
  j["plates"] = plates;
  j["truth_error"] = truth_error_;  // each instrument's true pose against the lab file
  j["faults_fired"] = fired_;
  j["world_loop"] = {{"cycles", stats.cycles}, {"missed_cycles", stats.missed_cycles}, {"longest_gap_us", stats.longest_gap_us}};
  j["devices"] = {{"r1", egm(*d.egm_r1, drivers::sim::ArmId::kR1)},
                  {"r2", egm(*d.egm_r2, drivers::sim::ArmId::kR2)},
                  {"r1_ft", {{"samples_sent", d.rft->counters().samples_sent}, {"commands", d.rft->counters().commands}}},
                  {"r1_gripper", {{"requests", d.r1_box->requests()}, {"commands", d.r1_box->commands()}}},
                  {"r2_gripper", r2_gripper()},
                  {"camera", {{"frames_sent", d.camera->frames_sent()}, {"clients", d.camera->clients()}}},
                  {"base", {{"requests", d.mir->requests()}}},
                  {"instruments", {{"requests", d.instruments->requests()}, {"calls", d.instruments->calls()}}}};
  return j;
}

}  // namespace platehand::drivers::sim
