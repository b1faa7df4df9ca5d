// platehand calibrate <camera|handeye>, platehand sim <render-board>.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "drivers/sim/world/sim_params.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "drivers/sim/render/sim_camera.hpp"
#include "fsm/controller_cycle.hpp"
#include "fsm/executor/controller_link.hpp"
#include "geometry/hand_eye.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "rt/clock.hpp"
#include "rt/loop.hpp"
#include "rt/loop_thread.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/profile_option.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {
using geometry::Pose;
constexpr const char* kHelp =
    "usage: platehand calibrate handeye [--config FILE] [--poses N] [--seed S] [--write FILE [--force]] [--profile ideal|study]\n"
    "                                   [--json]\n"
    "  In the simulated cell: drives R1 through N generated poses (default 15, 4..200) looking at a\n"
    "  calibration marker, detects it in rendered images, solves for T_R1tool_cam and compares with\n"
    "  the cell's truth. --seed defaults to sim.seed (1).\n"
    "  --write FILE writes the result as its own file (camera_mount, views, residuals, seed); robot.yaml\n"
    "  uses it with robot: {camera_mount_file: FILE}. A robot config is never rewritten: an existing FILE\n"
    "  that is not a hand-eye file is refused. A poorly conditioned result is not written unless --force.\n";

nlohmann::json pose_mm_deg(const Pose& T) {
  const Eigen::Vector3d t = T.translation() * 1e3;
  const Eigen::Matrix3d R = T.linear();
  // rpy with R = Rz(yaw) Ry(pitch) Rx(roll), as config poses are read.
  const double pitch = std::asin(-std::clamp(R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2)), yaw = std::atan2(R(1, 0), R(0, 0));
  return {{"xyz_mm", {t.x(), t.y(), t.z()}},
          {"rpy_deg", {geometry::rad_to_deg(roll), geometry::rad_to_deg(pitch), geometry::rad_to_deg(yaw)}}};
}
}  // namespace

int cmd_calibrate_handeye(const Argv& argv) {
  if (wants_help(argv, kHelp)) return kExitOk;
  const Args args(argv, {"--json", "--force"}, {"--config", "--poses", "--seed", "--write", "--profile"});
  if (args.has("--write")) {
    // Preflight: the output is checked before any work, and a robot config is never overwritten.
    const std::string path = args.text("--write", "");
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw UsageError("--write " + path + ": is a directory");
    if (std::filesystem::exists(path, ec)) {
      bool hand_eye_file = false;
      try {
        const YAML::Node existing = YAML::LoadFile(path);
        hand_eye_file = existing.IsMap() && existing["camera_mount"] && !existing["loop"] && !existing["robot"] &&
                        !existing["drivers"];
      } catch (const YAML::Exception&) {
      }
      if (!hand_eye_file)
        throw UsageError("--write " + path + ": exists and is not a hand-eye file (a robot config?); --write writes a "
                         "separate file that robot.yaml references as robot.camera_mount_file");
    }
    const std::filesystem::path parent = std::filesystem::absolute(path).parent_path();
    if (::access(parent.c_str(), W_OK) != 0) throw UsageError("--write " + path + ": cannot write in " + parent.string());
  }
  config::RobotConfig cfg = bringup::load_robot_config_checked(args.text("--config", ""));
  const std::string profile = apply_profile_option(args, cfg);
  const drivers::sim::SimWorldParams sim_world = drivers::sim::parse_sim_params(cfg);
  const long poses = args.integer("--poses", 15, 4, 200);
  const std::uint64_t seed = args.seed("--seed", sim_world.cell.seed);

  rt::VirtualClock clock;
  drivers::sim::SimCellParams cell_params = sim_world.cell;
  cell_params.seed = seed;
  drivers::sim::SimCell cell(cell_params);
  // The controller cycle on the RT thread, as in `run`; R1 moves through its link.
  drivers::sim::SimArmDriver arm(cell, drivers::sim::ArmId::kR1, clock), arm2(cell, drivers::sim::ArmId::kR2, clock);
  drivers::sim::SimForceTorqueDriver ft(cell, drivers::sim::ArmId::kR1);
  drivers::sim::SimGripperDriver gripper(cell);
  drivers::sim::SimToolGripperDriver tool(cell);
  for (hal::LifecycleComponent* c : std::initializer_list<hal::LifecycleComponent*>{&arm, &arm2, &ft, &gripper, &tool})
    if (c->configure() != hal::CallbackReturn::kSuccess || c->activate() != hal::CallbackReturn::kSuccess)
      throw std::runtime_error("a simulated device did not activate");
  fsm::ControllerCycle controller(arm, ft, tool, arm2, gripper, cfg.touch.params, cfg.touch.params.transfer_limits,
                                  cfg.touch.params.transfer_limits, cfg.loop.stale_after_ns, cfg.loop.stale_after_ns);
  rt::RtLoopThread loop(clock, cfg.loop.period_ns, controller, cfg.rt);
  loop.start();
  fsm::executor::ControllerLink link(loop, controller);

  const drivers::sim_camera::SimCameraParams cam_params = drivers::sim_camera::camera_params_for(sim_world);  // the real lens renders
  drivers::sim_camera::SimCameraRenderer renderer(cam_params, seed);
  const geometry::marker::CameraModel believed_lens = geometry::marker::CameraModel::from_intrinsics(cfg.vision.camera);
  geometry::marker::DetectorOptions det;
  det.dictionary = cfg.vision.dictionary;
  det.refinement = geometry::marker::parse_corner_refinement(cfg.vision.refinement);
  const geometry::marker::MarkerDetector detector(det);

  // The calibration marker on the bench in front of R1 (its pose is one of the unknowns).
  const double marker_size = 0.040;
  const Pose T_world_marker = geometry::make_pose_rpy(0.42, -0.05, 0.20, 0, 0, geometry::deg_to_rad(12));
  const auto plane = drivers::sim_camera::make_marker_plane(cfg.vision.dictionary, 7, marker_size, T_world_marker);
  const Pose T_tool_cam_true = sim_world.T_R1tool_cam;
  const Pose T_R1_0_world = sim_world.cell.r1.T_world_base.inverse();

  std::mt19937_64 rng(seed * 977 + 1);
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  std::vector<geometry::HandEyeObservation> obs;
  long unreachable = 0, not_seen = 0;
  for (long i = 0; i < poses * 4 && static_cast<long>(obs.size()) < poses; ++i) {
    // Viewpoints 0.25-0.40 m from the marker, up to 35 deg off its normal, rolled about the axis.
    const double dist = 0.25 + 0.15 * u01(rng), tilt = geometry::deg_to_rad(35) * std::sqrt(u01(rng));
    const double az = geometry::kPi * u(rng);
    const Eigen::Vector3d eye = T_world_marker * (dist * Eigen::Vector3d(std::sin(tilt) * std::cos(az),
                                                                           std::sin(tilt) * std::sin(az), std::cos(tilt)));
    Eigen::Matrix3d R;
    R.col(2) = (T_world_marker.translation() - eye).normalized();
    R.col(0) = R.col(2).unitOrthogonal();
    R.col(1) = R.col(2).cross(R.col(0));
    R = R * Eigen::AngleAxisd(geometry::deg_to_rad(60) * u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Pose T_world_cam = geometry::make_pose(R, eye);
    const Pose goal = T_R1_0_world * T_world_cam * T_tool_cam_true.inverse();
    const auto& P = cell.arm_params(drivers::sim::ArmId::kR1);
    if ((goal.translation() - P.workspace_centre_base_m).norm() > P.workspace_radius_m - 0.02) {
      ++unreachable;
      continue;
    }
    if (link.move_r1(goal, 0.0005) != fsm::MoveStatus::kArrived) {
      ++unreachable;
      continue;
    }
    link.hold_for(0.2);  // settle
    if (loop.failed_cycles() > 0) throw std::runtime_error("a cycle of the simulated arm failed during calibration");
    // What the robot reports, and what the camera really sees from where the arm really is
    // (the virtual-clock loop is parked between grants, so the truth can be read here).
    const Pose A = link.status().r1_state.T_base_tcp;
    const Pose T_world_tool_true = cell.T_world_tcp_physical(drivers::sim::ArmId::kR1);
    cv::Mat image;
    renderer.render(T_world_tool_true * T_tool_cam_true, {plane}, {}, image);
    const auto found = detector.detect(image, believed_lens, {{7, marker_size}});
    if (found.empty() || !found[0].has_pose) {
      ++not_seen;
      continue;
    }
    obs.push_back({A, found[0].T_cam_marker});
  }
  if (static_cast<long>(obs.size()) < 4)
    throw std::runtime_error("only " + std::to_string(obs.size()) + " usable views (" + std::to_string(unreachable) +
                             " unreachable, " + std::to_string(not_seen) + " without the marker)");
  const geometry::HandEyeResult r = geometry::solve_hand_eye(obs);
  if (!r.ok) throw std::runtime_error("hand-eye solve failed: " + r.error);
  const double err_mm = geometry::translation_error(r.T_R1tool_cam, T_tool_cam_true) * 1e3;
  const double err_deg = geometry::rad_to_deg(geometry::rotation_error_rad(r.T_R1tool_cam, T_tool_cam_true));
  const double before_mm = geometry::translation_error(cfg.robot.T_R1tool_cam, T_tool_cam_true) * 1e3;
  nlohmann::json report = {
      {"views", obs.size()},
      {"unreachable", unreachable},
      {"not_seen", not_seen},
      {"T_R1tool_cam", pose_mm_deg(r.T_R1tool_cam)},
      {"residual_rms_mm", r.rms_translation_m * 1e3},
      {"residual_rms_deg", geometry::rad_to_deg(r.rms_rotation_rad)},
      {"error_vs_truth_mm", err_mm},
      {"error_vs_truth_deg", err_deg},
      {"configured_mount_error_mm", before_mm},
      {"poorly_conditioned", r.poorly_conditioned},
      {"warning", r.conditioning_warning},
  };
  if (args.has("--write")) {
    if (r.poorly_conditioned && !args.flag("--force")) {
      report["written_to"] = nullptr;
      report["refused"] = "poorly conditioned: nothing written (--force writes anyway)";
    } else {
      const std::string path = args.text("--write", "");
      const nlohmann::json mount = pose_mm_deg(r.T_R1tool_cam);
      YAML::Emitter out;
      out << YAML::BeginMap << YAML::Key << "camera_mount" << YAML::Value << YAML::Flow << YAML::BeginMap;
      out << YAML::Key << "xyz_mm" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (double v : mount["xyz_mm"]) out << v;
      out << YAML::EndSeq << YAML::Key << "rpy_deg" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (double v : mount["rpy_deg"]) out << v;
      out << YAML::EndSeq << YAML::EndMap;
      out << YAML::Key << "views" << YAML::Value << obs.size();
      out << YAML::Key << "translation_residual_mm" << YAML::Value << r.rms_translation_m * 1e3;
      out << YAML::Key << "rotation_residual_deg" << YAML::Value << geometry::rad_to_deg(r.rms_rotation_rad);
      out << YAML::Key << "seed" << YAML::Value << seed;
      out << YAML::Key << "written_by" << YAML::Value
          << std::string("platehand ") + PLATEHAND_VERSION + " (commit " + PLATEHAND_GIT_COMMIT + ") calibrate handeye";
      out << YAML::EndMap;
      std::ofstream file(path);
      file << "# Hand-eye calibration: T_R1tool_cam, the wrist camera on R1's tool flange.\n"
              "# Use it from robot.yaml with   robot: {camera_mount_file: "
           << std::filesystem::path(path).filename().string() << "}   (relative to robot.yaml's folder).\n"
           << out.c_str() << "\n";
      file.close();
      if (!file) throw InputError("--write " + path + ": cannot write the file");
      (void)config::load_hand_eye_file(path);  // what we wrote must load
      report["written_to"] = path;
    }
  }
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("hand-eye from %zu views: residual RMS %.3f mm / %.3f deg\n", obs.size(), r.rms_translation_m * 1e3,
                geometry::rad_to_deg(r.rms_rotation_rad));
    std::printf("  T_R1tool_cam %s\n", report["T_R1tool_cam"].dump().c_str());
    std::printf("  against the simulated truth: %.3f mm, %.3f deg (configured mount was %.3f mm off)\n", err_mm, err_deg,
                before_mm);
    if (r.poorly_conditioned) std::printf("  warning: %s\n", r.conditioning_warning.c_str());
    if (report.contains("refused"))
      std::printf("  %s\n", report["refused"].get<std::string>().c_str());
    else if (args.has("--write"))
      std::printf("  written to %s; use it with robot: {camera_mount_file: %s} in robot.yaml\n",
                  args.text("--write", "").c_str(), std::filesystem::path(args.text("--write", "")).filename().string().c_str());
  }
  return kExitOk;
}

}  // namespace platehand::tools
