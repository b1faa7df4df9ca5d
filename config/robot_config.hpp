#pragma once
// The robot configuration: loop, RT set-up, driver choice, simulated cell, touch.
// Loading is non-RT and throws ConfigError naming file, key and reason.
#include <cstdint>
#include <string>

#include "config/touch_params.hpp"
#include "config/yaml_reader.hpp"
#include "hal/camera.hpp"
#include "rt/rt_setup.hpp"

namespace platehand::config {

enum class ClockKind : std::uint8_t { kVirtual, kReal };

struct LoopConfig {
  std::int64_t period_ns = 1'000'000;
  ClockKind clock = ClockKind::kVirtual;
  std::int64_t stale_after_ns = 3'000'000;
  double progress_timeout_s = 10.0;  // virtual clock: no cycle for this long (wall) fails the run
};

// Who answers a bus driver's wire: the simulated world in this process, or a real device
// (or another process).
enum class PeerKind : std::uint8_t { kSim, kExternal };
const char* to_string(PeerKind peer) noexcept;

// The devices a driver can be chosen for, in robot.yaml's `drivers:` order.
enum class DriverDevice : std::uint8_t { kR1, kR1Ft, kR1Gripper, kR2, kR2Gripper, kCamera, kBase, kInstruments };
inline constexpr DriverDevice kDriverDeviceList[] = {DriverDevice::kR1,         DriverDevice::kR1Ft,  DriverDevice::kR1Gripper,
                                                     DriverDevice::kR2,         DriverDevice::kR2Gripper, DriverDevice::kCamera,
                                                     DriverDevice::kBase,       DriverDevice::kInstruments};
const char* to_string(DriverDevice device) noexcept;  // its key under drivers: ("r1_ft")

// One device's driver: `drivers.<device>: {type: T, peer: sim|external, params: {...}}`.
// The config layer checks the shape; the composition root (tools/bringup/device_table)
// knows the types and has each driver parse and validate its own params.
struct DeviceDriverConfig {
  std::string type = "sim";
  // For a bus driver: `sim` = the simulated world answers on that bus from this
  // process (in-process peer); `external` = a real device or another process does.
  PeerKind peer = PeerKind::kSim;
  bool peer_given = false;  // the file names a peer (only bus drivers have one)
  YAML::Node params;     // empty map when absent
  std::string file;      // where it came from, for error messages
  std::string path;      // "drivers.r1_ft"
  YamlReader params_reader() const { return YamlReader(params, file, path + ".params"); }
};

// The devices a driver can be chosen for today.
struct DriverConfig {
  DeviceDriverConfig r1;          // arm R1
  DeviceDriverConfig r1_ft;       // R1's wrist force/torque sensor (touch probing)
  DeviceDriverConfig r1_gripper;  // R1's gripper, holding the probe tool
  DeviceDriverConfig r2;          // arm R2
  DeviceDriverConfig r2_gripper;  // R2's plate gripper
  DeviceDriverConfig camera;      // R1's wrist camera
  DeviceDriverConfig base;        // the mobile base
  DeviceDriverConfig instruments; // the lab's instruments (one driver type for all today)
  const DeviceDriverConfig& of(DriverDevice device) const noexcept;
  DeviceDriverConfig& of(DriverDevice device) noexcept {
    return const_cast<DeviceDriverConfig&>(static_cast<const DriverConfig&>(*this).of(device));
  }
};


struct TouchConfig {
  TouchParams params;
  double approach_speed_mps = 0.010;
  double max_travel_m = 0.020;
  double standoff_m = 0.008;
  double retract_m = 0.015;
};

// R2's insertion of a plate into a nest, where R2's robot measures the force on its tool:
// a slow move that ends on contact with the seat. A contact well before the seat is the
// nest's lip (the plate is kept); no contact within the search below it keeps the plate too.
struct InsertionConfig {
  double seat_force_n = 5.0;   // the contact that ends the insertion
  double speed_mps = 0.010;    // the insertion's speed, from the approach pose down
  double search_m = 0.003;     // how far past the seat it looks for it
};

struct VisionConfig {
  std::string dictionary = "apriltag_36h11";
  std::string refinement = "edge_fit";
  hal::CameraIntrinsics camera;                    // 640x480, f 600 px by default
  std::string calibration_file;                    // OpenCV YAML; overrides `camera` when set
  int frames_per_estimate = 5;                     // marker poses averaged by the pose filter
  double standoff_m = 0.30;                        // camera distance to the marker when looking
  std::vector<Eigen::Vector3d> search_offsets_m;   // marker search pattern (camera moves, R1_0 frame)
};

// What the controller believes about its own body (robot: in robot.yaml). The world may
// differ: in simulation the sim: block holds the truth.
struct RobotBeliefs {
  // The arms' bases in the mobile base's frame ("world", study Assumption I).
  Eigen::Isometry3d T_world_R1base = Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.2, 0.0));
  Eigen::Isometry3d T_world_R2base = Eigen::Isometry3d(Eigen::Translation3d(0.0, -0.2, 0.0));
  double probe_radius_m = 0.005;                                   // study 3.1: a 10 mm sphere
  Eigen::Isometry3d T_R1tool_cam = Eigen::Isometry3d::Identity();  // robot.camera_mount (the CAD mount)
  // robot.camera_mount_file: a hand-eye result (`calibrate handeye --write`), relative to
  // robot.yaml; the composition root reads it and it replaces T_R1tool_cam.
  std::string camera_mount_file;
  // The labware: an ANSI/SLAS 1-2004 microplate.
  double plate_length_m = 0.12776, plate_width_m = 0.08548, plate_height_m = 0.01435;
};

// The raw sim: block; the simulated world's drivers parse it.
struct SimBlock {
  YAML::Node node;
  std::string file, path;
};

// Loop-time budgets of the non-RT jobs: under the virtual clock a job's result reaches
// the loop this long after its hand-off (robot.yaml jobs:).
struct JobBudgets {
  double detect_per_frame_s = 0.015;  // marker detection and pose, per frame
  double solve_s = 0.005;             // touch solve, handover pose
};

// robot.yaml fleet: this robot as a VDA 5050 AGV (serve); off while `broker` is empty.
struct FleetMembership {
  std::string broker;
  std::string serial_number;
  std::string manufacturer = "platehand";
  std::string interface_name = "uagv";
  std::string username;
  std::string password_file;
  std::string ca_file, cert_file, key_file;
  double keepalive_s = 10.0;
  double state_interval_s = 30.0;
  bool enabled() const noexcept { return !broker.empty(); }
};

struct RobotConfig {
  std::string source;  // file name or "<built-in>"
  LoopConfig loop;
  rt::RtSetupOptions rt;
  DriverConfig drivers;
  RobotBeliefs robot;
  SimBlock sim;
  TouchConfig touch;
  InsertionConfig insertion;
  VisionConfig vision;
  JobBudgets jobs;
  FleetMembership fleet;
};

RobotConfig load_robot_config(const std::string& path);
RobotConfig load_robot_config_text(const std::string& text, const std::string& label);
RobotConfig default_robot_config();
const std::string& default_robot_yaml();  // the built-in file's text

// Shared pose syntax: {xyz_mm: [x, y, z], rpy_deg: [roll, pitch, yaw]} -> metres/radians.
Eigen::Isometry3d read_pose(const YamlReader& node, const std::string& key);
// The camera mount in a hand-eye result file written by `calibrate handeye --write`.
Eigen::Isometry3d load_hand_eye_file(const std::string& path);

}  // namespace platehand::config
