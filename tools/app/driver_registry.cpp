#include "tools/app/driver_registry.hpp"

#include <filesystem>
#include <functional>

#include <unistd.h>

#include "drivers/abb_egm/egm_driver.hpp"
#include "drivers/can/can_bus.hpp"
#include "drivers/canopen_gripper/gripper_driver.hpp"
#include "drivers/hil_instrument/hil_instrument_params.hpp"
#include "drivers/mir/mir_driver.hpp"
#include "drivers/onrobot/onrobot_driver.hpp"
#include "drivers/opencv_camera/camera_params.hpp"
#include "drivers/robotous_rft/rft_driver.hpp"
#include "drivers/sim/device_ends/cia402_drive.hpp"
#include "drivers/sim/world/device_thread.hpp"
#include "drivers/sim/device_ends/egm_robot.hpp"
#include "drivers/sim/device_ends/mir_device.hpp"
#include "drivers/sim/device_ends/onrobot_device.hpp"
#include "drivers/sim/device_ends/rft_device.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "geometry/marker/camera_model.hpp"

namespace platehand::app {

namespace {

using config::DeviceDriverConfig;
using config::RobotConfig;

nlohmann::json egm_counters(const drivers::abb_egm::EgmArmDriver& d) {
  const auto& c = d.counters();
  std::uint64_t decode_errors = 0;
  for (const auto& e : c.decode_errors) decode_errors += e.load();
  return {{"type", "abb_egm"},
          {"received", c.received.load()},
          {"lost", c.lost.load()},
          {"decode_errors", decode_errors},
          {"replies_sent", c.replies_sent.load()},
          {"send_failures", c.send_failures.load()},
          {"not_running", c.not_running.load()},
          {"rejected_commands", c.rejected_commands},
          {"io_priority_refused", d.io_priority_refused()},
          {"reply_latency_us", latency_us(d.reply_latency())}};
}

nlohmann::json onrobot_counters(const drivers::onrobot::OnRobotGripperDriver& d) {
  const auto& c = d.counters();
  return {{"type", "onrobot"},
          {"model", drivers::onrobot::to_string(d.params().model)},
          {"status_reads", c.status_reads.load()},
          {"commands_written", c.commands_written.load()},
          {"timeouts", c.timeouts.load()},
          {"exceptions", c.exceptions.load()},
          {"disconnects", c.disconnects.load()},
          {"bad_status", c.bad_status.load()},
          {"rejected_commands", c.rejected_commands}};
}

nlohmann::json canopen_gripper_counters(const drivers::canopen::GripperDriver& d) {
  const auto& c = d.counters();
  return {{"type", "canopen_402"},
          {"tpdos", c.tpdos},
          {"bad_pdos", c.bad_pdos},
          {"heartbeats", c.heartbeats},
          {"heartbeat_timeouts", c.heartbeat_timeouts},
          {"heartbeats_resumed", c.heartbeats_resumed},
          {"emcy", c.emcy},
          {"set_points", c.set_points},
          {"send_failures", c.send_failures},
          {"rejected_commands", c.rejected_commands},
          {"drains_cut_short", c.drains_cut_short}};
}

// The cell a simulated device stands on; a process without a world has none to give.
drivers::sim::SimCell& need_world(drivers::sim::SimCell* cell, const std::string& device) {
  if (cell == nullptr)
    throw std::logic_error(device + ": a simulated device needs the world in this process, and it has none (drivers.instruments: hil)");
  return *cell;
}

[[noreturn]] void unknown_type(const DeviceDriverConfig& d, const std::string& device) {
  throw config::ConfigError(d.file, d.path + ".type",
                            "unknown driver type '" + d.type + "' (available: " + driver_types_for(device) + ")");
}

void require_no_params(const DeviceDriverConfig& d) {
  if (d.params.size() > 0) d.params_reader().only_keys({});
  if (d.peer != "sim") throw config::ConfigError(d.file, d.path + ".peer", "a sim driver has no external peer");
}

// Configure and activate; a failed step names the component's own reason.
void bring_up(hal::LifecycleComponent& c, const std::string& label) {
  auto why = [&c] {
    const std::string e = c.last_error();
    return e.empty() ? std::string("it gave no reason") : e;
  };
  if (c.configure() != hal::CallbackReturn::kSuccess) throw DeviceBringUpError(label + ": configure failed: " + why());
  if (c.activate() != hal::CallbackReturn::kSuccess) throw DeviceBringUpError(label + ": activate failed: " + why());
}

// A bus driver with the world's device side answering on the same bus, polled just
// before each read and, during bring-up, through the driver's pump: from the
// controller's side it is one HAL component. `Interface` is the HAL interface.
template <typename Interface, typename Driver, typename Device>
class WithSimPeer : public Interface {
 public:
  // `world`: the world's thread polls the device side (real clock); none: each read() does.
  WithSimPeer(std::unique_ptr<Driver> driver, std::unique_ptr<Device> device, const rt::Clock& clock,
              drivers::sim::SimDeviceThread* world)
      : driver_(std::move(driver)), device_(std::move(device)), clock_(clock), threaded_(world != nullptr) {
    if (world) world->add([this](std::int64_t now) { device_->poll(now); });
    else driver_->set_bring_up_pump([this] { device_->poll(clock_.now_ns()); });
  }
  std::string last_error() const override { return driver_->last_error(); }

 protected:
  void poll_peer() noexcept {
    if (!threaded_) device_->poll(clock_.now_ns());
  }
  std::unique_ptr<Driver> driver_;

 private:
  hal::CallbackReturn on_configure() override { return driver_->configure(); }
  hal::CallbackReturn on_activate() override { return driver_->activate(); }
  hal::CallbackReturn on_deactivate() override { return driver_->deactivate(); }
  hal::CallbackReturn on_cleanup() override { return driver_->cleanup(); }
  std::unique_ptr<Device> device_;
  const rt::Clock& clock_;
  bool threaded_;
};

class RftWithSimPeer final
    : public WithSimPeer<hal::ForceTorqueInterface, drivers::robotous_rft::RftDriver, drivers::sim::SimRftDevice> {
 public:
  using WithSimPeer::WithSimPeer;
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::ForceTorqueState& state) noexcept override {
    poll_peer();
    return driver_->read(cycle, state);
  }
  hal::ReturnType request_bias() noexcept override { return driver_->request_bias(); }
};

class GripperWithSimPeer final
    : public WithSimPeer<hal::GripperInterface, drivers::canopen::GripperDriver, drivers::sim::SimCia402Drive> {
 public:
  using WithSimPeer::WithSimPeer;
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept override {
    poll_peer();
    return driver_->read(cycle, state);
  }
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::GripperCommand& command) noexcept override {
    return driver_->write(cycle, command);
  }
};

// An EGM arm whose robot controller is the simulated one, in this process: each read()
// advances the cell's arm to the cycle, lets the controller receive and stream, then
// reads what the driver's I/O thread has received. Real clock only (UDP timing).
class EgmWithSimController final : public hal::ArmInterface {
 public:
  // `world`: the world's thread runs the simulated controller (real clock); none: read() does.
  EgmWithSimController(std::unique_ptr<drivers::abb_egm::EgmArmDriver> driver, drivers::sim::SimCell& cell,
                       drivers::sim::ArmId arm, const rt::Clock& clock, drivers::sim::SimDeviceThread* world)
      : driver_(std::move(driver)), cell_(cell), arm_(arm), clock_(clock), world_(world) {
    if (!world_) driver_->set_bring_up_pump([this] { pump(clock_.now_ns()); });
  }
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::ArmState& state) noexcept override {
    if (!world_) pump(cycle.now_ns);
    return driver_->read(cycle, state);
  }
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::ArmCommand& command) noexcept override {
    return driver_->write(cycle, command);
  }
  std::string last_error() const override { return driver_->last_error(); }
  const drivers::abb_egm::EgmArmDriver& driver() const noexcept { return *driver_; }
  const drivers::sim::SimEgmRobot* robot() const noexcept { return robot_.get(); }
  drivers::sim::SimEgmRobot* robot() noexcept { return robot_.get(); }

 private:
  void pump(std::int64_t now_ns) noexcept {
    cell_.advance_arm(arm_, now_ns);
    // The simulated controller's protobuf allocates: this is the world's work, not the
    // controller's, and only with peer: sim. A failing socket shows as a stale stream.
    try {
      if (robot_) robot_->poll(now_ns);
    } catch (...) {
    }
  }
  hal::CallbackReturn on_configure() override {
    const hal::CallbackReturn r = driver_->configure();
    if (r != hal::CallbackReturn::kSuccess) return r;
    drivers::sim::SimEgmRobotParams p;
    p.sensor_port = driver_->bound_port();
    p.seed = cell_.params().seed;
    robot_ = std::make_unique<drivers::sim::SimEgmRobot>(cell_, arm_, p);
    if (world_) world_->add([this](std::int64_t now) { pump(now); });  // from now on, on the world's thread
    return r;
  }
  hal::CallbackReturn on_activate() override { return driver_->activate(); }
  hal::CallbackReturn on_deactivate() override { return driver_->deactivate(); }
  hal::CallbackReturn on_cleanup() override { return driver_->cleanup(); }
  std::unique_ptr<drivers::abb_egm::EgmArmDriver> driver_;
  std::unique_ptr<drivers::sim::SimEgmRobot> robot_;
  drivers::sim::SimCell& cell_;
  drivers::sim::ArmId arm_;
  const rt::Clock& clock_;
  drivers::sim::SimDeviceThread* world_;
};

// An OnRobot gripper whose Compute Box is the simulated one, in this process: each read()
// lets the box latch commands into the cell and refresh its registers first.
class OnRobotWithSimBox final : public hal::GripperInterface {
 public:
  OnRobotWithSimBox(drivers::onrobot::OnRobotParams params, drivers::sim::SimCell& cell, drivers::sim::OnRobotFingers fingers,
                    const rt::Clock& clock, drivers::sim::SimDeviceThread* world)
      : cell_(cell), clock_(clock), world_(world) {
    drivers::sim::SimOnRobotParams box;
    box.model = params.model;
    box.fingers = fingers;
    box.unit_id = params.unit_id;
    box_ = std::make_unique<drivers::sim::SimOnRobotComputeBox>(cell_, box);
    params.host = "127.0.0.1";
    params.port = box_->bound_port();
    driver_ = std::make_unique<drivers::onrobot::OnRobotGripperDriver>(params, clock_);
    if (world_) world_->add([this](std::int64_t now) { box_->poll(now); });
  }
  hal::ReturnType read(const hal::CycleInfo& cycle, hal::GripperState& state) noexcept override {
    if (!world_) box_->poll(cycle.now_ns);
    return driver_->read(cycle, state);
  }
  hal::ReturnType write(const hal::CycleInfo& cycle, const hal::GripperCommand& command) noexcept override {
    return driver_->write(cycle, command);
  }
  std::string last_error() const override { return driver_->last_error(); }
  const drivers::onrobot::OnRobotGripperDriver& driver() const noexcept { return *driver_; }
  drivers::sim::SimOnRobotComputeBox& box() noexcept { return *box_; }

 private:
  hal::CallbackReturn on_configure() override {
    if (!world_) box_->poll(clock_.now_ns());
    return driver_->configure();
  }
  hal::CallbackReturn on_activate() override { return driver_->activate(); }
  hal::CallbackReturn on_deactivate() override { return driver_->deactivate(); }
  hal::CallbackReturn on_cleanup() override { return driver_->cleanup(); }
  drivers::sim::SimCell& cell_;
  const rt::Clock& clock_;
  drivers::sim::SimDeviceThread* world_;
  std::unique_ptr<drivers::sim::SimOnRobotComputeBox> box_;
  std::unique_ptr<drivers::onrobot::OnRobotGripperDriver> driver_;
};

std::unique_ptr<hal::GripperInterface> make_onrobot(const DeviceDriverConfig& d, const std::string& device,
                                                    drivers::sim::SimCell* cell, drivers::sim::OnRobotFingers fingers,
                                                    const rt::Clock& clock, DriverReport* report,
                                                    drivers::sim::SimDeviceThread* world) {
  const auto params = drivers::onrobot::parse_onrobot_params(d.params_reader());
  const std::string label = device + " (onrobot " + drivers::onrobot::to_string(params.model) + ")";
  if (d.peer == "sim") {
    std::unique_ptr<OnRobotWithSimBox> g;
    try {
      g = std::make_unique<OnRobotWithSimBox>(params, need_world(cell, label), fingers, clock, world);
    } catch (const std::exception& e) {
      throw DeviceBringUpError(label + ": " + e.what());
    }
    OnRobotWithSimBox* raw = g.get();
    bring_up(*g, label);
    if (report) report->add(device, [raw] { return onrobot_counters(raw->driver()); });
    if (report && device == "r2_gripper") report->sim_faults.stall_r2_gripper_ms = [raw](int ms) { raw->box().stall_for_ms(ms); };
    return g;
  }
  auto g = std::make_unique<drivers::onrobot::OnRobotGripperDriver>(params, clock);
  drivers::onrobot::OnRobotGripperDriver* raw = g.get();
  bring_up(*g, label + " at " + params.host + ":" + std::to_string(params.port));
  if (report) report->add(device, [raw] { return onrobot_counters(*raw); });
  return g;
}

// A MiR whose robot is the simulated one, in this process: every call lets it start and
// finish missions on the simulated base first, on the caller's thread (the executor's,
// which owns the simulated base), so it is deterministic even on the virtual clock.
class MirWithSimRobot final : public hal::MobileBaseInterface {
 public:
  MirWithSimRobot(drivers::mir::MirParams params, hal::MobileBaseInterface& base,
                  const std::vector<config::StationConfig>& stations, const rt::Clock& clock) {
    drivers::sim::SimMirParams robot;
    robot.user = params.user;
    robot.password = params.password;
    mir_ = std::make_unique<drivers::sim::SimMir>(base, stations, robot);
    params.host = "127.0.0.1";
    params.port = mir_->bound_port();
    driver_ = std::make_unique<drivers::mir::MirBaseDriver>(params, stations, clock);
  }
  hal::BaseRequestStatus navigate_to(std::string_view w) override {
    const auto r = driver_->navigate_to(w);
    mir_->poll();
    return r;
  }
  hal::BaseRequestStatus dock_at(std::string_view m) override {
    const auto r = driver_->dock_at(m);
    mir_->poll();
    return r;
  }
  hal::BaseMotion motion() override {
    mir_->poll();
    return driver_->motion();
  }
  hal::BaseHealth health() override {
    mir_->poll();
    return driver_->health();
  }
  hal::BasePoseEstimate pose_estimate() override {
    mir_->poll();
    return driver_->pose_estimate();
  }
  std::string last_error() const override { return driver_->last_error(); }
  const drivers::mir::MirBaseDriver& driver() const noexcept { return *driver_; }
  drivers::sim::SimMir& robot() noexcept { return *mir_; }

 private:
  hal::CallbackReturn on_configure() override { return driver_->configure(); }
  hal::CallbackReturn on_activate() override { return driver_->activate(); }
  hal::CallbackReturn on_deactivate() override { return driver_->deactivate(); }
  hal::CallbackReturn on_cleanup() override { return driver_->cleanup(); }
  std::unique_ptr<drivers::sim::SimMir> mir_;
  std::unique_ptr<drivers::mir::MirBaseDriver> driver_;
};

std::string config_dir(const DeviceDriverConfig& d) {
  return d.file.empty() || d.file == "<built-in>" ? std::string() : std::filesystem::path(d.file).parent_path().string();
}

int default_egm_port(const std::string& device) {
  return device == "r2" ? drivers::abb_egm::kDefaultPortRob2 : drivers::abb_egm::kDefaultPortRob1;
}

std::unique_ptr<drivers::can::CanBus> open_peer_bus(const DeviceDriverConfig& d, const std::string& spec) {
  try {
    return drivers::can::open_can_bus(spec);
  } catch (const drivers::can::BusError& e) {
    throw DeviceBringUpError(d.path + ": the simulated peer could not open its bus: " + e.what());
  }
}

}  // namespace

nlohmann::json latency_us(const rt::LatencyHistogram& h) {
  return {{"count", h.count()},
          {"p50", static_cast<double>(h.quantile_ns(0.5)) * 1e-3},
          {"p99", static_cast<double>(h.quantile_ns(0.99)) * 1e-3},
          {"max", static_cast<double>(h.max_ns()) * 1e-3}};
}

std::string driver_types_for(const std::string& device) {
  if (device == "r1" || device == "r2") return "sim, abb_egm";
  if (device == "base") return "sim, mir";
  if (device == "r1_ft") return "sim, robotous_rft";
  if (device == "r2_gripper") return "sim, canopen_402, onrobot";
  if (device == "r1_gripper") return "sim, onrobot";
  if (device == "camera") return "sim, v4l2, images, stream";
  if (device == "instruments") return "sim, hil";
  return "sim";
}

void check_driver_config(const RobotConfig& c) {
  const std::pair<const DeviceDriverConfig*, const char*> devices[] = {
      {&c.drivers.r1, "r1"},         {&c.drivers.r1_ft, "r1_ft"}, {&c.drivers.r1_gripper, "r1_gripper"}, {&c.drivers.r2, "r2"},
      {&c.drivers.r2_gripper, "r2_gripper"}, {&c.drivers.camera, "camera"}, {&c.drivers.base, "base"},
      {&c.drivers.instruments, "instruments"}};
  for (const auto& [d, name] : devices) {
    const std::string device = name;
    if (d->type == "sim") {
      require_no_params(*d);
    } else if ((device == "r1" || device == "r2") && d->type == "abb_egm") {
      (void)drivers::abb_egm::parse_egm_params(d->params_reader(), default_egm_port(device));
      if (d->peer == "sim" && c.loop.clock != config::ClockKind::kReal)
        throw config::ConfigError(d->file, d->path + ".peer",
                                  "abb_egm with peer: sim talks UDP to the simulated controller in real time: it needs "
                                  "loop.clock: real");
    } else if ((device == "r1_gripper" || device == "r2_gripper") && d->type == "onrobot") {
      (void)drivers::onrobot::parse_onrobot_params(d->params_reader());
      if (d->peer == "sim" && c.loop.clock != config::ClockKind::kReal)
        throw config::ConfigError(d->file, d->path + ".peer",
                                  "onrobot with peer: sim talks Modbus TCP to the simulated Compute Box in real time: it "
                                  "needs loop.clock: real");
    } else if (device == "base" && d->type == "mir") {
      (void)drivers::mir::parse_mir_params(d->params_reader(), config_dir(*d));
    } else if (device == "r1_ft" && d->type == "robotous_rft") {
      (void)drivers::robotous_rft::parse_rft_params(d->params_reader());
    } else if (device == "r2_gripper" && d->type == "canopen_402") {
      (void)drivers::canopen::parse_gripper_params(d->params_reader());
    } else if (device == "instruments" && d->type == "hil") {
      (void)drivers::hil_instrument::parse_hil_instrument_params(d->params_reader());
      if (d->peer != "external")
        throw config::ConfigError(d->file, d->path + ".peer",
                                  "hil instruments are platehand hil's (another process): the peer is external");
    } else if (device == "camera" && (d->type == "v4l2" || d->type == "images" || d->type == "stream")) {
      (void)drivers::opencv_camera::parse_camera_params(d->type, d->peer_given, d->params_reader());
    } else {
      unknown_type(*d, device);
    }
  }
  // A real device runs in real time: the virtual clock cannot pause it, so the loop would
  // fall behind it (or run ahead) by however fast this machine steps. (A camera driver is a
  // frame source with no peer: a folder of images on the virtual clock is fine.)
  if (c.loop.clock != config::ClockKind::kReal)
    for (const auto& [d, name] : devices)
      if (d != &c.drivers.camera && d->type != "sim" && d->peer == "external")
        throw config::ConfigError(d->file, d->path + ".peer",
                                  std::string("drivers.") + name + " is a real device (" + d->type +
                                      ", peer: external), which the virtual clock cannot pause: it needs loop.clock: real");
  // A real arm carries its own sensor, gripper and camera: their simulated versions would
  // follow the simulated arm, which stands still, and report a world the arm is not in.
  auto real = [](const DeviceDriverConfig& d) { return d.type != "sim" && d.peer == "external"; };
  auto on_real_arm = [&](const DeviceDriverConfig& arm, const char* arm_name, std::initializer_list<const DeviceDriverConfig*> parts) {
    if (!(arm.type != "sim" && arm.peer == "external")) return;
    for (const DeviceDriverConfig* part : parts) {
      const bool camera_source = part == &c.drivers.camera && part->type != "sim";  // a frame source: no peer
      if (real(*part) || camera_source) continue;
      throw config::ConfigError(part->file, part->path + (part->type == "sim" ? ".type" : ".peer"),
                                std::string("drivers.") + arm_name + " is a real arm (" + arm.type +
                                    ", peer: external), so this device must be the real one on it too: a simulated one "
                                    "follows the simulated arm, not the real arm");
    }
  };
  on_real_arm(c.drivers.r1, "r1", {&c.drivers.r1_ft, &c.drivers.r1_gripper, &c.drivers.camera});
  on_real_arm(c.drivers.r2, "r2", {&c.drivers.r2_gripper});

  // The world in another process (platehand hil): no device may be simulated here, or it
  // would stand in a world this process does not have.
  if (world_is_remote(c)) {
    if (c.loop.clock != config::ClockKind::kReal)
      throw config::ConfigError(c.source, "loop.clock",
                                "drivers.instruments is hil: the world runs in real time in platehand hil, so the loop "
                                "needs clock: real");
    for (const auto& [d, name] : devices) {
      if (d == &c.drivers.instruments) continue;
      const bool camera_source = d == &c.drivers.camera && d->type != "sim";
      if (camera_source || (d->type != "sim" && d->peer == "external")) continue;
      throw config::ConfigError(d->file, d->path + (d->type == "sim" ? ".type" : ".peer"),
                                std::string("drivers.instruments is hil, so the world is platehand hil's and this "
                                            "process has none: ") +
                                    name + " must reach it over its wire (peer: external), not be simulated here");
    }
  }
}

bool world_is_remote(const RobotConfig& c) { return c.drivers.instruments.type == "hil"; }

config::RobotConfig load_robot_config_checked(const std::string& path) {
  config::RobotConfig c = path.empty() ? config::default_robot_config() : config::load_robot_config(path);
  check_driver_config(c);
  (void)drivers::sim::parse_sim_params(c);  // the sim: block's keys, checked before anything runs
  if (const long cpus = sysconf(_SC_NPROCESSORS_ONLN); c.rt.cpu >= cpus)
    throw config::ConfigError(c.source, "rt.cpu", "CPU " + std::to_string(c.rt.cpu) + " does not exist here (CPUs 0.." +
                                                      std::to_string(cpus - 1) + ")");
  if (!c.robot.camera_mount_file.empty()) {
    // `calibrate handeye --write`'s output, relative to robot.yaml's folder; it replaces robot.camera_mount.
    std::filesystem::path file = c.robot.camera_mount_file;
    if (file.is_relative() && !path.empty()) file = std::filesystem::path(path).parent_path() / file;
    try {
      c.robot.T_R1tool_cam = config::load_hand_eye_file(file.string());
    } catch (const config::ConfigError& e) {
      throw config::ConfigError(c.source, "robot.camera_mount_file", e.what());
    }
  }
  if (!c.vision.calibration_file.empty()) {
    // `calibrate camera`'s output, relative to robot.yaml's folder; it replaces vision.camera.
    std::filesystem::path file = c.vision.calibration_file;
    if (file.is_relative() && !path.empty()) file = std::filesystem::path(path).parent_path() / file;
    try {
      c.vision.camera = geometry::marker::load_camera_model(file.string()).to_intrinsics();
    } catch (const std::exception& e) {
      throw config::ConfigError(c.source, "vision.calibration_file", e.what());
    }
  }
  return c;
}

std::int64_t force_torque_stale_after_ns(const RobotConfig& c) {
  if (c.drivers.r1_ft.type == "robotous_rft")
    return static_cast<std::int64_t>(drivers::robotous_rft::parse_rft_params(c.drivers.r1_ft.params_reader()).stale_after_ms * 1e6);
  return c.loop.stale_after_ns;
}

std::unique_ptr<hal::MobileBaseInterface> make_base(const RobotConfig& config, const config::LabConfig& lab,
                                                    hal::MobileBaseInterface* simulated_base, const rt::Clock& clock,
                                                    DriverReport* report) {
  const DeviceDriverConfig& d = config.drivers.base;
  if (d.type == "sim") return nullptr;
  if (d.type != "mir") unknown_type(d, "base");
  const auto params = drivers::mir::parse_mir_params(d.params_reader(), config_dir(d));
  std::unique_ptr<hal::MobileBaseInterface> out;
  std::string label;
  if (d.peer == "sim") {
    if (simulated_base == nullptr) throw std::logic_error("base (mir, peer: sim): this process has no simulated world");
    auto m = std::make_unique<MirWithSimRobot>(params, *simulated_base, lab.stations, clock);
    MirWithSimRobot* raw = m.get();
    if (report) {
      report->add("base", [raw] { return nlohmann::json{{"type", "mir"}, {"failed_requests", raw->driver().failed_requests()}}; });
      report->sim_faults.abort_next_base_mission = [raw] { raw->robot().abort_next_mission(); };
    }
    label = "base (mir, simulated robot)";
    out = std::move(m);
  } else {
    auto m = std::make_unique<drivers::mir::MirBaseDriver>(params, lab.stations, clock);
    drivers::mir::MirBaseDriver* raw = m.get();
    if (report) report->add("base", [raw] { return nlohmann::json{{"type", "mir"}, {"failed_requests", raw->failed_requests()}}; });
    label = "base (mir at " + params.host + ":" + std::to_string(params.port) + ")";
    out = std::move(m);
  }
  bring_up(*out, label);
  return out;
}

std::int64_t arm_stale_after_ns(const RobotConfig& c) {
  std::int64_t worst = c.loop.stale_after_ns;
  for (const auto* d : {&c.drivers.r1, &c.drivers.r2})
    if (d->type == "abb_egm")
      worst = std::max(worst, static_cast<std::int64_t>(
                                  drivers::abb_egm::parse_egm_params(d->params_reader(), drivers::abb_egm::kDefaultPortRob1)
                                      .stale_after_ms *
                                  1e6));
  return worst;
}

bool needs_world_thread(const RobotConfig& c) {
  if (c.loop.clock != config::ClockKind::kReal) return false;
  for (const DeviceDriverConfig* d : {&c.drivers.r1, &c.drivers.r2, &c.drivers.r1_ft, &c.drivers.r1_gripper, &c.drivers.r2_gripper})
    if (d->type != "sim" && d->peer == "sim") return true;
  return false;
}

std::unique_ptr<hal::ArmInterface> make_arm(const RobotConfig& config, drivers::sim::SimCell* cell, drivers::sim::ArmId arm,
                                            const rt::Clock& clock, DriverReport* report, drivers::sim::SimDeviceThread* world) {
  const std::string device = arm == drivers::sim::ArmId::kR1 ? "r1" : "r2";
  const DeviceDriverConfig& d = arm == drivers::sim::ArmId::kR1 ? config.drivers.r1 : config.drivers.r2;
  if (d.type == "sim") {
    auto a = std::make_unique<drivers::sim::SimArmDriver>(need_world(cell, device + " (sim)"), arm, clock);
    if (world) a->step_on(*world);
    bring_up(*a, device + " (sim)");
    return a;
  }
  if (d.type != "abb_egm") unknown_type(d, device);
  auto params = drivers::abb_egm::parse_egm_params(d.params_reader(), default_egm_port(device));
  if (d.peer == "sim") {
    // The simulated controller is ours: loopback, a free port, no clash with a real one.
    params.listen_address = "127.0.0.1";
    params.port = 0;
    auto driver = std::make_unique<drivers::abb_egm::EgmArmDriver>(params, clock);
    auto out = std::make_unique<EgmWithSimController>(std::move(driver), need_world(cell, device + " (abb_egm, peer: sim)"), arm, clock, world);
    EgmWithSimController* raw = out.get();
    bring_up(*out, device + " (abb_egm, simulated controller)");
    if (report)
      report->add(device, [raw] {
        nlohmann::json j = egm_counters(raw->driver());
        // What the controller side saw: EgmRobot sent to its EgmSensor answer, by kernel stamps.
        if (raw->robot()) {
          j["round_trip_us"] = latency_us(raw->robot()->round_trip());
          j["controller_comm_timeouts"] = raw->robot()->counters().comm_timeouts;
        }
        return j;
      });
    if (report && arm == drivers::sim::ArmId::kR1)
      report->sim_faults.drop_r1_egm_until = [raw](std::int64_t until_ns) {
        if (auto* r = raw->robot()) r->drop_until(until_ns);
      };
    return out;
  }
  auto driver = std::make_unique<drivers::abb_egm::EgmArmDriver>(params, clock);
  drivers::abb_egm::EgmArmDriver* raw = driver.get();
  bring_up(*driver, device + " (abb_egm on UDP " + params.listen_address + ":" + std::to_string(params.port) + ")");
  if (report) report->add(device, [raw] { return egm_counters(*raw); });
  return driver;
}

std::unique_ptr<hal::ForceTorqueInterface> make_r1_force_torque(const RobotConfig& config, drivers::sim::SimCell* cell,
                                                                const rt::Clock& clock, drivers::sim::SimDeviceThread* world) {
  const DeviceDriverConfig& d = config.drivers.r1_ft;
  if (d.type == "sim") {
    auto ft = std::make_unique<drivers::sim::SimForceTorqueDriver>(need_world(cell, "r1_ft (sim)"), drivers::sim::ArmId::kR1);
    if (world) ft->step_on(*world);
    bring_up(*ft, "r1_ft (sim)");
    return ft;
  }
  if (d.type != "robotous_rft") unknown_type(d, "r1_ft");
  const auto params = drivers::robotous_rft::parse_rft_params(d.params_reader());
  auto driver = std::make_unique<drivers::robotous_rft::RftDriver>(params, clock);
  std::unique_ptr<hal::ForceTorqueInterface> out;
  if (d.peer == "sim") {
    drivers::sim::SimRftDeviceParams device;
    device.ids = params.ids;
    device.scale = params.scale;
    auto peer = std::make_unique<drivers::sim::SimRftDevice>(need_world(cell, "r1_ft (robotous_rft, peer: sim)"), drivers::sim::ArmId::kR1,
                                                             open_peer_bus(d, params.bus), device);
    out = std::make_unique<RftWithSimPeer>(std::move(driver), std::move(peer), clock, world);
  } else {
    out = std::move(driver);
  }
  bring_up(*out, "r1_ft (robotous_rft on " + params.bus + ")");
  return out;
}

std::unique_ptr<hal::GripperInterface> make_r1_gripper(const RobotConfig& config, drivers::sim::SimCell* cell,
                                                       const rt::Clock& clock, DriverReport* report,
                                                       drivers::sim::SimDeviceThread* world) {
  const DeviceDriverConfig& d = config.drivers.r1_gripper;
  if (d.type == "onrobot")
    return make_onrobot(d, "r1_gripper", cell, drivers::sim::OnRobotFingers::kR1ToolGripper, clock, report, world);
  if (d.type != "sim") unknown_type(d, "r1_gripper");
  auto g = std::make_unique<drivers::sim::SimToolGripperDriver>(need_world(cell, "r1_gripper (sim)"));
  if (world) g->step_on(*world);
  bring_up(*g, "r1_gripper (sim)");
  return g;
}

std::unique_ptr<hal::GripperInterface> make_r2_gripper(const RobotConfig& config, drivers::sim::SimCell* cell,
                                                       const rt::Clock& clock, DriverReport* report,
                                                       drivers::sim::SimDeviceThread* world) {
  const DeviceDriverConfig& d = config.drivers.r2_gripper;
  if (d.type == "sim") {
    auto g = std::make_unique<drivers::sim::SimGripperDriver>(need_world(cell, "r2_gripper (sim)"));
    if (world) g->step_on(*world);
    bring_up(*g, "r2_gripper (sim)");
    return g;
  }
  if (d.type == "onrobot")
    return make_onrobot(d, "r2_gripper", cell, drivers::sim::OnRobotFingers::kR2PlateGripper, clock, report, world);
  if (d.type != "canopen_402") unknown_type(d, "r2_gripper");
  const auto params = drivers::canopen::parse_gripper_params(d.params_reader());
  auto driver = std::make_unique<drivers::canopen::GripperDriver>(params, clock);
  drivers::canopen::GripperDriver* raw = driver.get();
  std::unique_ptr<hal::GripperInterface> out;
  if (d.peer == "sim") {
    drivers::sim::SimCia402Params device;
    device.node = params.node;
    device.counts_per_mm = params.counts_per_mm;
    device.rated_force_n = params.rated_force_n;
    auto peer = std::make_unique<drivers::sim::SimCia402Drive>(need_world(cell, "r2_gripper (canopen_402, peer: sim)"),
                                                              open_peer_bus(d, params.bus), device);
    out = std::make_unique<GripperWithSimPeer>(std::move(driver), std::move(peer), clock, world);
  } else {
    out = std::move(driver);
  }
  bring_up(*out, "r2_gripper (canopen_402 on " + params.bus + ")");
  if (report) report->add("r2_gripper", [raw] { return canopen_gripper_counters(*raw); });
  return out;
}

}  // namespace platehand::app
