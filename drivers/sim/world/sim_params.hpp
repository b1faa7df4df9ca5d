#pragma once
// Parameters of the simulated cell. Defaults come from public specs where one exists;
// every field can be overridden from the robot config (config/robot_config.hpp).
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "config/robot_config.hpp"
#include "hal/camera.hpp"

namespace platehand::drivers::sim {

struct ArmNoise {
  // ABB GoFa CRB 15000 repeatability is 0.05 mm (datasheet); read as a ~3-sigma bound.
  double position_sigma_m = 0.05e-3 / 3.0;
  double velocity_sigma_mps = 0.2e-3;
  double force_sigma_n = 0.15;
  double stamp_jitter_sigma_ns = 20'000.0;
};

struct SimArmParams {
  std::string name = "R1";
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  Eigen::Vector3d workspace_centre_base_m = Eigen::Vector3d(0, 0, 0.3);  // shoulder
  double workspace_radius_m = 0.95;         // GoFa reach 950 mm
  double apparent_mass_kg = 0.5;            // impedance-shaped TCP inertia
  double max_speed_mps = 1.0;               // position-mode hard limits
  double max_accel_mps2 = 4.0;
  double max_angular_speed_radps = 2.0;
  double position_gain_per_s = 60.0;        // position-mode tracking bandwidth
  ArmNoise noise;
  bool has_probe = false;
  double probe_sphere_radius_m = 0.005;     // study section 3.1: 10 mm sphere
  double probe_stem_length_m = 0.030;       // on a 30 mm stem; the TCP is the sphere centre
};

struct ContactParams {
  double stiffness_npm = 1.0e6;   // rigid lab instrument against a printed probe
  // Hunt-Crossley contact F = k d (1 + 1.5 alpha d'), so the force starts at zero on impact
  // (no Kelvin-Voigt jump) and the restitution falls with impact speed.
  double hunt_crossley_alpha_spm = 80.0;
  double substep_s = 25e-6;       // integration step while near a surface
  double proximity_margin_m = 2e-3;
};

struct SimBox {
  std::string name;
  Eigen::Isometry3d T_world_box = Eigen::Isometry3d::Identity();  // box centre
  Eigen::Vector3d size_m = Eigen::Vector3d(0.2, 0.2, 0.2);
};

struct SimGripperParams {
  double min_width_m = 0.0;
  double max_width_m = 0.11;
  double max_speed_mps = 0.1;
  double width_noise_sigma_m = 0.05e-3;
};

struct SimCellParams {
  std::uint64_t seed = 1;
  SimArmParams r1;
  SimArmParams r2;
  ContactParams contact;
  SimGripperParams gripper;
  std::vector<SimBox> boxes;
};

// The study's layout (section 2.4.1): world between and in front of the two arms.
SimCellParams default_cell_params();

// The simulated world's truth, from robot.yaml's sim: block. Every pose is absolute.
// A key the block leaves out takes the world's own default below, never the controller's
// belief (robot:, vision:): calibrating the belief must not move the truth it measures.
struct SimWorldParams {
  SimCellParams cell;
  Eigen::Isometry3d T_R1tool_cam = default_camera_mount();  // the real camera mount
  hal::CameraIntrinsics camera = default_camera_lens();    // the real lens

  // The world's defaults: the study's bracket as drawn (60 mm beside and 40 mm behind the
  // tool flange), and a 640x480 wrist camera with a mild barrel distortion (assumed).
  static Eigen::Isometry3d default_camera_mount();
  static hal::CameraIntrinsics default_camera_lens();
};
// Throws config::ConfigError naming the key.
SimWorldParams parse_sim_params(const config::RobotConfig& config);

}  // namespace platehand::drivers::sim
