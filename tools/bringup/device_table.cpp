#include "tools/bringup/device_table.hpp"

#include <algorithm>
#include <filesystem>

#include <unistd.h>

#include "drivers/abb_egm/abb_egm_entry.hpp"
#include "drivers/canopen_gripper/canopen_gripper_entry.hpp"
#include "drivers/hil_instrument/hil_instrument_entry.hpp"
#include "drivers/mir/mir_entry.hpp"
#include "drivers/onrobot/onrobot_entry.hpp"
#include "drivers/opencv_camera/opencv_camera_entry.hpp"
#include "drivers/robotous_rft/robotous_rft_entry.hpp"
#include "drivers/sim/in_process/sim_entry.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "geometry/marker/camera_model.hpp"

namespace platehand::bringup {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;
using config::PeerKind;
using config::RobotConfig;

std::string device_name(DriverDevice d) { return config::to_string(d); }

// A real device in this process's view: a driver other than sim whose peer is external.
bool real(const DeviceDriverConfig& d) { return d.type != "sim" && d.peer == PeerKind::kExternal; }

template <typename Made>
Made need_factory(Made made, const DeviceDriverConfig& d, const char* what) {
  if (made == nullptr) throw std::logic_error(d.path + ": the " + d.type + " driver makes no " + what);
  return made;
}

}  // namespace

const std::vector<const drivers::DriverEntry*>& device_table() {
  static const std::vector<const drivers::DriverEntry*> table = {
      &drivers::sim::sim_entry(),
      &drivers::sim::sim_camera_entry(),
      &drivers::abb_egm::abb_egm_entry(),
      &drivers::onrobot::onrobot_entry(),
      &drivers::canopen::canopen_gripper_entry(),
      &drivers::robotous_rft::robotous_rft_entry(),
      &drivers::mir::mir_entry(),
      &drivers::opencv_camera::opencv_camera_entry(),
      &drivers::hil_instrument::hil_instrument_entry(),
  };
  return table;
}

std::string driver_types_for(DriverDevice device) {
  std::string out;
  for (const drivers::DriverEntry* e : device_table())
    if (e->serves(device))
      for (const std::string& t : e->types) out += (out.empty() ? "" : ", ") + t;
  return out;
}

const drivers::DriverEntry& entry_for(const RobotConfig& c, DriverDevice device) {
  const DeviceDriverConfig& d = c.drivers.of(device);
  for (const drivers::DriverEntry* e : device_table())
    if (e->serves(device) && e->answers_to(d.type)) return *e;
  throw config::ConfigError(d.file, d.path + ".type",
                            "unknown driver type '" + d.type + "' (available: " + driver_types_for(device) + ")");
}

void check_driver_config(const RobotConfig& c) {
  for (const DriverDevice device : config::kDriverDeviceList) {
    const DeviceDriverConfig& d = c.drivers.of(device);
    entry_for(c, device).check(d, device, c);
  }
  auto frame_source = [&](DriverDevice device) { return entry_for(c, device).frame_source; };
  // A real device runs in real time: the virtual clock cannot pause it, so the loop would
  // fall behind it (or run ahead) by however fast this machine steps. (A frame source has
  // no peer: a folder of images on the virtual clock is fine.)
  if (c.loop.clock != config::ClockKind::kReal)
    for (const DriverDevice device : config::kDriverDeviceList) {
      const DeviceDriverConfig& d = c.drivers.of(device);
      if (!frame_source(device) && real(d))
        throw config::ConfigError(d.file, d.path + ".peer",
                                  "drivers." + device_name(device) + " is a real device (" + d.type +
                                      ", peer: external), which the virtual clock cannot pause: it needs loop.clock: real");
    }
  // A real arm carries its own sensor, gripper and camera: their simulated versions would
  // follow the simulated arm, which stands still, and report a world the arm is not in.
  auto on_real_arm = [&](DriverDevice arm, std::initializer_list<DriverDevice> parts) {
    const DeviceDriverConfig& a = c.drivers.of(arm);
    if (!real(a)) return;
    for (const DriverDevice part : parts) {
      const DeviceDriverConfig& p = c.drivers.of(part);
      if (real(p) || frame_source(part)) continue;
      throw config::ConfigError(p.file, p.path + (p.type == "sim" ? ".type" : ".peer"),
                                "drivers." + device_name(arm) + " is a real arm (" + a.type +
                                    ", peer: external), so this device must be the real one on it too: a simulated one "
                                    "follows the simulated arm, not the real arm");
    }
  };
  on_real_arm(DriverDevice::kR1, {DriverDevice::kR1Ft, DriverDevice::kR1Gripper, DriverDevice::kCamera});
  on_real_arm(DriverDevice::kR2, {DriverDevice::kR2Gripper});

  // The world in another process (platehand hil): no device may be simulated here, or it
  // would stand in a world this process does not have.
  if (world_is_remote(c)) {
    if (c.loop.clock != config::ClockKind::kReal)
      throw config::ConfigError(c.source, "loop.clock",
                                "drivers.instruments is hil: the world runs in real time in platehand hil, so the loop "
                                "needs clock: real");
    for (const DriverDevice device : config::kDriverDeviceList) {
      const DeviceDriverConfig& d = c.drivers.of(device);
      if (device == DriverDevice::kInstruments || frame_source(device) || real(d)) continue;
      throw config::ConfigError(d.file, d.path + (d.type == "sim" ? ".type" : ".peer"),
                                "drivers.instruments is hil, so the world is platehand hil's and this process has none: " +
                                    device_name(device) + " must reach it over its wire (peer: external), not be simulated here");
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

bool needs_world_thread(const RobotConfig& c) {
  if (c.loop.clock != config::ClockKind::kReal) return false;
  for (const DriverDevice device :
       {DriverDevice::kR1, DriverDevice::kR2, DriverDevice::kR1Ft, DriverDevice::kR1Gripper, DriverDevice::kR2Gripper}) {
    const DeviceDriverConfig& d = c.drivers.of(device);
    if (d.type != "sim" && d.peer == PeerKind::kSim) return true;
  }
  return false;
}

std::int64_t arm_stale_after_ns(const RobotConfig& c) {
  std::int64_t worst = c.loop.stale_after_ns;
  for (const DriverDevice arm : {DriverDevice::kR1, DriverDevice::kR2})
    if (const auto f = entry_for(c, arm).stale_after_ns) worst = std::max(worst, f(c.drivers.of(arm), arm));
  return worst;
}

std::int64_t force_torque_stale_after_ns(const RobotConfig& c) {
  if (const auto f = entry_for(c, DriverDevice::kR1Ft).stale_after_ns) return f(c.drivers.r1_ft, DriverDevice::kR1Ft);
  return c.loop.stale_after_ns;
}

std::unique_ptr<hal::ArmInterface> make_arm(DriverDevice arm, const BringUpContext& ctx) {
  const DeviceDriverConfig& d = ctx.robot.drivers.of(arm);
  return need_factory(entry_for(ctx.robot, arm).make_arm, d, "arm")(d, arm, ctx);
}

std::unique_ptr<hal::ForceTorqueInterface> make_r1_force_torque(const BringUpContext& ctx) {
  const DeviceDriverConfig& d = ctx.robot.drivers.r1_ft;
  return need_factory(entry_for(ctx.robot, DriverDevice::kR1Ft).make_force_torque, d, "force/torque sensor")(d, DriverDevice::kR1Ft, ctx);
}

std::unique_ptr<hal::GripperInterface> make_gripper(DriverDevice gripper, const BringUpContext& ctx) {
  const DeviceDriverConfig& d = ctx.robot.drivers.of(gripper);
  return need_factory(entry_for(ctx.robot, gripper).make_gripper, d, "gripper")(d, gripper, ctx);
}

std::unique_ptr<hal::CameraInterface> make_camera(const BringUpContext& ctx) {
  const DeviceDriverConfig& d = ctx.robot.drivers.camera;
  return need_factory(entry_for(ctx.robot, DriverDevice::kCamera).make_camera, d, "camera")(d, ctx);
}

std::unique_ptr<hal::MobileBaseInterface> make_base(const BringUpContext& ctx) {
  const DeviceDriverConfig& d = ctx.robot.drivers.base;
  return need_factory(entry_for(ctx.robot, DriverDevice::kBase).make_base, d, "base")(d, ctx);
}

std::unique_ptr<hal::InstrumentInterface> make_instrument(const config::InstrumentConfig& instrument, const BringUpContext& ctx) {
  const DeviceDriverConfig& d = ctx.robot.drivers.instruments;
  return need_factory(entry_for(ctx.robot, DriverDevice::kInstruments).make_instrument, d, "instrument")(d, instrument, ctx);
}

}  // namespace platehand::bringup
