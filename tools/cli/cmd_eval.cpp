// platehand eval <localize|handeye|...>: accuracy evaluations that print one JSON object.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "drivers/sim/world/sim_params.hpp"
#include "config/robot_config.hpp"
#include "geometry/hand_eye.hpp"
#include "fsm/executor/touch_localizer.hpp"
#include "tools/session/sim_touch_session.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/profile_option.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/opencv_handeye.hpp"
#include "tools/cli/stats.hpp"

namespace platehand::tools {

namespace {
using geometry::Pose;

constexpr const char* kHelp =
    "usage: platehand eval <what> [options] [--json]\n"
    "  localize [--config FILE] [--trials N] [--seed S] [--outlier-rate R] [--plan A,B,C]\n"
    "           [--prior-error-mm E] [--prior-error-deg D] [--tilt-deg T] [--profile ideal|study]\n"
    "      Random instrument poses (nominal yaw over +-90 deg, then +-10 mm and +-5 deg yaw);\n"
    "      contacts from the real RT touch routine in the simulated cell; pose error of the solve.\n"
    "      --outlier-rate turns that fraction of touches into false early contacts (debris 2-5 mm\n"
    "      before the face); outlier detection needs redundancy, so the plan then defaults to 4,3,3.\n"
    "      Defaults: --trials 1000, --seed 1, --outlier-rate 0, --plan 3,2,1, --prior-error-mm 3,\n"
    "      --prior-error-deg 1, --tilt-deg 0, --profile: robot.yaml's sim.profile (ideal; docs/sim.md).\n"
    "  handeye [--poses N] [--datasets D] [--seed S] [--noise-mm M] [--noise-deg G]\n"
    "      N simulated R1 poses per dataset, D datasets; ours against OpenCV's methods.\n"
    "      Defaults: --poses 15, --datasets 50, --seed 1, --noise-mm 0.5, --noise-deg 0.2.\n"
    "  markers [--frames N] [--seed S] [--resolution WxH] [--noise SIGMA] ...   (platehand eval markers --help)\n"
    "      Rendered 40 mm markers (AprilTag, or --dict stag_hd21 ...) from random viewpoints: detection rate,\n"
    "      pose and corner errors, flips, fps; --jitter (pose spread on static views), --false-positives N.\n"
    "  can-stream [--seconds S] [--bus SPEC] [--rate HZ]   (platehand eval can-stream --help)\n"
    "      A 1 kHz RFT stream from a separate process into the driver: frames lost, send-to-loop latency.\n"
    "  schedule [--plates 1,4,8] [--lab FILE] [--localize on_change|every_visit]   (platehand eval schedule --help)\n"
    "      Batches through the scheduler on the lab's timing model: makespan against its lower bound and\n"
    "      against sequential execution, utilisation.\n"
    "  fleet-load --broker URL [--robots 20] [--seconds 30] [--state-hz 1]   (platehand eval fleet-load --help)\n"
    "      The fleet master's share of a core under N simulated VDA 5050 robots' state on a broker.\n";

std::array<int, 3> parse_plan(const std::string& text) {
  std::array<int, 3> plan{};
  char c1 = 0, c2 = 0;
  std::istringstream in(text);
  if (!(in >> plan[0] >> c1 >> plan[1] >> c2 >> plan[2]) || c1 != ',' || c2 != ',' || !in.eof())
    throw UsageError("--plan expects three counts like 3,2,1, got '" + text + "'");
  std::array<int, 3> sorted = plan;
  std::sort(sorted.begin(), sorted.end(), std::greater<int>());
  if (sorted[0] < 3 || sorted[1] < 2 || sorted[2] < 1 || plan[0] + plan[1] + plan[2] > geometry::TouchPlan::kMax)
    throw UsageError("--plan needs at least a 3-2-1 split and at most 24 points, got '" + text + "'");
  return plan;
}

// The instrument corner R1 touches: top face, the side facing the robot, and the adjacent
// side that also faces it. Returns the corner frame (inst convention) and face 3's sign.
Pose corner_facing(const drivers::sim::OrientedBox& box, const Eigen::Vector3d& robot_world, double& face3_sign) {
  const Eigen::Matrix3d R = box.T_world_box.linear();
  const Eigen::Vector3d to_robot = (robot_world - box.T_world_box.translation()).normalized();
  const Eigen::Vector3d sides[4] = {R.col(0), -R.col(0), R.col(1), -R.col(1)};
  const double half[4] = {box.half_extents_m.x(), box.half_extents_m.x(), box.half_extents_m.y(),
                          box.half_extents_m.y()};
  int f2 = 0;
  for (int i = 1; i < 4; ++i)
    if (sides[i].dot(to_robot) > sides[f2].dot(to_robot)) f2 = i;
  int f3 = f2 < 2 ? 2 : 0;  // the perpendicular pair
  if (sides[f3 + 1].dot(to_robot) > sides[f3].dot(to_robot)) ++f3;
  const Eigen::Vector3d z = R.col(2), x = sides[f2], y = z.cross(x);
  face3_sign = sides[f3].dot(y) >= 0 ? 1.0 : -1.0;
  Eigen::Matrix3d Rc;
  Rc << x, y, z;
  const Eigen::Vector3d origin =
      box.T_world_box.translation() + z * box.half_extents_m.z() + x * half[f2] + sides[f3] * half[f3];
  return geometry::make_pose(Rc, origin);
}

int eval_localize(const Argv& argv) {
  const Args args(argv, {"--json"},
                  {"--config", "--trials", "--seed", "--outlier-rate", "--plan", "--prior-error-mm", "--prior-error-deg",
                   "--tilt-deg", "--profile"});
  config::RobotConfig cfg = bringup::load_robot_config_checked(args.text("--config", ""));
  const std::string profile = apply_profile_option(args, cfg);
  const drivers::sim::SimWorldParams sim_world = drivers::sim::parse_sim_params(cfg);
  if (sim_world.cell.boxes.empty()) throw config::ConfigError(cfg.source, "sim.boxes", "eval localize needs a box");
  const long trials = args.integer("--trials", 1000, 1, 1'000'000);
  const std::uint64_t seed = args.seed("--seed", 1);
  const double outlier_rate = args.number("--outlier-rate", 0.0, 0.0, 0.5);
  const double prior_error_m = args.number("--prior-error-mm", 3.0, 0.0, 8.0) * 1e-3;
  const double prior_error_rad = geometry::deg_to_rad(args.number("--prior-error-deg", 1.0, 0.0, 10.0));
  const double tilt_rad = geometry::deg_to_rad(args.number("--tilt-deg", 0.0, 0.0, 10.0));
  const std::array<int, 3> plan =
      args.has("--plan") ? parse_plan(args.text("--plan", "")) : (outlier_rate > 0 ? std::array<int, 3>{4, 3, 3}
                                                                                  : std::array<int, 3>{3, 2, 1});
  const auto wall_start = std::chrono::steady_clock::now();

  app::SimTouchSession session(cfg, seed);
  fsm::executor::TouchLocalizerOptions options;
  options.probe_radius_m = cfg.robot.probe_radius_m;
  options.plan.points_per_face = plan;
  options.standoff_m = cfg.touch.standoff_m;
  options.approach_speed_mps = cfg.touch.approach_speed_mps;
  options.solver.max_tilt_rad = tilt_rad + geometry::deg_to_rad(1.0);  // instruments stand level (Assumption II)
  app::SimTouchOutcome last_outcome;  // the eval judges each touch against the world's truth
  fsm::executor::TouchLocalizer localizer(
      [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n, double standoff, double speed, bool pre_position) {
        last_outcome = session.touch(p, n, standoff, speed, pre_position);
        return last_outcome.result;
      },
      [&] { return session.sim_time_s(); }, options);

  std::mt19937_64 rng(seed * 7919 + 17);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  const drivers::sim::SimBox nominal = sim_world.cell.boxes[0];
  const Eigen::Vector3d robot_world = sim_world.cell.r1.T_world_base.translation();
  const Pose T_base_world = sim_world.cell.r1.T_world_base.inverse();

  std::vector<double> pos_err_mm, rot_err_deg;
  nlohmann::json failure_causes = nlohmann::json::object();
  long failed = 0, injected = 0, detected = 0, recovered = 0, false_alarms = 0;
  double worst_with_outliers_mm = 0.0;
  std::array<bool, geometry::TouchPlan::kMax> injected_here{};
  Pose T_world_corner_true = Pose::Identity();
  bool debris_armed = false;
  localizer.before_touch = [&](int, const geometry::PlannedTouch& t, bool retouch) {
    session.clear_obstacle();
    if (retouch || outlier_rate <= 0.0 || u01(rng) >= outlier_rate) return;
    // Debris a few mm in front of the true face, where this touch will arrive.
    const Eigen::Vector3d n = t.outward_normal_ref;
    const double to_face = n.dot(t.point_ref - session.box(0).T_world_box.translation());
    const double true_half = [&] {
      const drivers::sim::OrientedBox& b = session.box(0);
      const Eigen::Vector3d n_box = b.T_world_box.linear().transpose() * n;
      return std::abs(n_box.x()) * b.half_extents_m.x() + std::abs(n_box.y()) * b.half_extents_m.y() +
             std::abs(n_box.z()) * b.half_extents_m.z();
    }();
    const double gap = 0.002 + 0.003 * u01(rng);
    drivers::sim::OrientedBox debris;
    debris.half_extents_m = Eigen::Vector3d(0.004, 0.004, 0.0005);
    Eigen::Matrix3d R;
    R.col(2) = n;
    R.col(0) = n.unitOrthogonal();
    R.col(1) = n.cross(R.col(0));
    debris.T_world_box = geometry::make_pose(R, t.point_ref + n * (true_half - to_face + gap + 0.0005));
    session.set_obstacle(debris);
    debris_armed = true;
  };
  // Count an injected outlier only when the debris really gave a contact before the face.
  localizer.after_touch = [&](int index, const fsm::TouchResult&) {
    const app::SimTouchOutcome& o = last_outcome;
    if (!debris_armed) return;
    debris_armed = false;
    if (!o.result.has_contact || o.result.failure != fsm::TouchFailure::kNone) return;  // retried, not used
    const drivers::sim::OrientedBox& b = session.box(0);
    const double clearance = drivers::sim::signed_distance_to_box(b, o.contact_centre_world) -
                             session.probe_radius_m();
    if (clearance > 0.001) injected_here[static_cast<std::size_t>(index)] = true;
  };

  for (long trial = 0; trial < trials; ++trial) {
    const double yaw = geometry::deg_to_rad(90.0) * u(rng) + geometry::deg_to_rad(5.0) * u(rng);
    Pose T_world_box = nominal.T_world_box;
    T_world_box.translation() += Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.010;
    T_world_box.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(tilt_rad * u(rng), Eigen::Vector3d::UnitX()) *
                            Eigen::AngleAxisd(tilt_rad * u(rng), Eigen::Vector3d::UnitY()))
                               .toRotationMatrix() *
                           nominal.T_world_box.linear();
    session.set_box_pose(0, T_world_box);
    double face3_sign = 1.0;
    T_world_corner_true = corner_facing(session.box(0), robot_world, face3_sign);
    // Prior (the marker's estimate): a few mm and about a degree off.
    Eigen::Vector3d e(u(rng), u(rng), u(rng));
    e = e.normalized() * prior_error_m * u01(rng);
    const Pose T_world_corner_prior =
        geometry::make_pose(Eigen::AngleAxisd(prior_error_rad * u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                T_world_corner_true.linear(),
                            T_world_corner_true.translation() + e);
    localizer.options().plan.face3_sign = face3_sign;
    injected_here.fill(false);
    const fsm::executor::TouchLocalizeOutcome out = localizer.localize(T_world_corner_prior);
    session.clear_obstacle();
    if (!out.ok) {
      ++failed;
      const std::string why = out.touch_failure != fsm::TouchFailure::kNone
                                  ? std::string("touch_") + fsm::to_string(out.touch_failure)
                                  : geometry::error_code(out.result.error);
      failure_causes[why] = failure_causes.value(why, 0) + 1;
      continue;
    }
    const Pose T_R1_0_inst_true = T_base_world * T_world_corner_true;
    const double pe = geometry::translation_error(out.result.T_ref_inst, T_R1_0_inst_true) * 1e3;
    const double re = geometry::rad_to_deg(geometry::rotation_error_rad(out.result.T_ref_inst, T_R1_0_inst_true));
    pos_err_mm.push_back(pe);
    rot_err_deg.push_back(re);
    // Outlier bookkeeping by face.
    const geometry::TouchPlan& p = out.plan;
    std::array<bool, 3> face_had_outlier{};
    for (int i = 0; i < p.count; ++i)
      if (injected_here[static_cast<std::size_t>(i)]) {
        ++injected;
        face_had_outlier[static_cast<std::size_t>(p.touches[static_cast<std::size_t>(i)].face - 1)] = true;
        // Detected: its face was touched again, or the final solve set it aside as an outlier.
        if (out.retouched_face[static_cast<std::size_t>(p.touches[static_cast<std::size_t>(i)].face - 1)] ||
            out.result.is_outlier[static_cast<std::size_t>(i)]) {
          ++detected;
          if (pe < 1.0) ++recovered;
        }
      }
    for (int k = 0; k < 3; ++k)
      if (out.retouched_face[static_cast<std::size_t>(k)] && !face_had_outlier[static_cast<std::size_t>(k)]) ++false_alarms;
    if (face_had_outlier[0] || face_had_outlier[1] || face_had_outlier[2])
      worst_with_outliers_mm = std::max(worst_with_outliers_mm, pe);
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  nlohmann::json report = {
      {"trials", trials},
      {"profile", profile},
      {"failed", failed},
      {"failure_causes", failure_causes},
      {"plan", plan},
      {"seed", seed},
      {"pos_err_mm", summary_json(pos_err_mm)},
      {"rot_err_deg", summary_json(rot_err_deg)},
      {"sim_time_s", session.sim_time_s()},
      {"wall_time_s", wall_s},
  };
  if (outlier_rate > 0.0) {
    report["outlier_rate"] = outlier_rate;
    report["outliers_injected"] = injected;
    report["outliers_detected"] = detected;
    report["recovered"] = recovered;
    report["false_alarms"] = false_alarms;
    report["max_pos_err_with_outliers_mm"] = worst_with_outliers_mm;
  }
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("eval localize (profile %s): %ld trials, plan %d-%d-%d, %ld failed %s\n", profile.c_str(), trials, plan[0], plan[1], plan[2], failed,
                failed ? failure_causes.dump().c_str() : "");
    std::printf("  position error  mean %.4f  p95 %.4f  max %.4f mm\n", mean_of(pos_err_mm),
                percentile_of(pos_err_mm, 95), max_of(pos_err_mm));
    std::printf("  rotation error  mean %.4f  p95 %.4f  max %.4f deg\n", mean_of(rot_err_deg),
                percentile_of(rot_err_deg, 95), max_of(rot_err_deg));
    if (outlier_rate > 0.0)
      std::printf("  outliers: %ld injected, %ld detected, %ld recovered, %ld false alarms; worst %.3f mm\n", injected,
                  detected, recovered, false_alarms, worst_with_outliers_mm);
    std::printf("  %.0f s simulated in %.1f s wall\n", session.sim_time_s(), wall_s);
  }
  return failed == 0 ? kExitOk : kExitFailure;
}

Pose perturb(const Pose& T, double sigma_t, double sigma_r, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  geometry::Vector6d d;
  d << n(rng) * sigma_t, n(rng) * sigma_t, n(rng) * sigma_t, n(rng) * sigma_r, n(rng) * sigma_r, n(rng) * sigma_r;
  // Noise in the observation's own frame.
  return T * geometry::boxplus(Pose::Identity(), d);
}

int eval_handeye(const Argv& argv) {
  const Args args(argv, {"--json"}, {"--poses", "--datasets", "--seed", "--noise-mm", "--noise-deg"});
  const long poses = args.integer("--poses", 15, 3, 1000);
  const long datasets = args.integer("--datasets", 50, 1, 100000);
  const std::uint64_t seed = args.seed("--seed", 1);
  const double sigma_t = args.number("--noise-mm", 0.5, 0.0, 50.0) * 1e-3;
  const double sigma_r = geometry::deg_to_rad(args.number("--noise-deg", 0.2, 0.0, 10.0));
  std::mt19937_64 rng(seed * 104729 + 3);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);

  std::map<std::string, std::vector<double>> rot_err, trans_err;
  long warnings = 0;
  for (long d = 0; d < datasets; ++d) {
    // Ground truth: a camera on R1's wrist looking roughly along the tool z, a marker on a bench.
    const Pose X = geometry::make_pose_rpy(u(rng) * 0.03, 0.06 + u(rng) * 0.02, 0.04 + u(rng) * 0.02,
                                           geometry::deg_to_rad(15 * u(rng)), geometry::deg_to_rad(15 * u(rng)),
                                           geometry::deg_to_rad(180 * u(rng)));
    const Pose Y = geometry::make_pose_rpy(0.5 + 0.05 * u(rng), 0.1 * u(rng), 0.2 + 0.05 * u(rng), 0, 0,
                                           geometry::deg_to_rad(180 * u(rng)));
    std::vector<geometry::HandEyeObservation> obs;
    for (long i = 0; i < poses; ++i) {
      // Viewpoint within a 35 deg cone about the marker normal, 0.3-0.5 m away.
      const double dist = 0.3 + 0.2 * u01(rng);
      const double tilt = geometry::deg_to_rad(35.0) * std::sqrt(u01(rng));
      const double azimuth = geometry::kPi * u(rng);
      const Eigen::Vector3d eye(dist * std::sin(tilt) * std::cos(azimuth), dist * std::sin(tilt) * std::sin(azimuth),
                                dist * std::cos(tilt));
      Eigen::Matrix3d Rc;
      Rc.col(2) = -eye.normalized();  // camera z looks at the marker centre
      Rc.col(0) = Rc.col(2).unitOrthogonal();
      Rc.col(1) = Rc.col(2).cross(Rc.col(0));
      const Eigen::Matrix3d roll = Eigen::AngleAxisd(geometry::kPi * u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const Pose T_marker_cam = geometry::make_pose(Rc * roll, eye);
      geometry::HandEyeObservation o;
      o.T_R1_0_R1tool = perturb(Y * T_marker_cam * X.inverse(), 2e-5, geometry::deg_to_rad(0.005), rng);
      o.T_cam_marker = perturb(T_marker_cam.inverse(), sigma_t, sigma_r, rng);
      obs.push_back(o);
    }
    geometry::HandEyeOptions options;
    if (sigma_r > 0.0 && sigma_t > 0.0) options.rotation_weight_m_per_rad = sigma_t / sigma_r;
    const geometry::HandEyeResult ours = geometry::solve_hand_eye(obs, options);
    if (!ours.ok) throw std::runtime_error("hand-eye solve failed: " + ours.error);
    if (ours.poorly_conditioned) ++warnings;
    auto record = [&](const std::string& name, const Pose& X_est) {
      rot_err[name].push_back(geometry::rad_to_deg(geometry::rotation_error_rad(X_est, X)));
      trans_err[name].push_back(geometry::translation_error(X_est, X) * 1e3);
    };
    record("ours", ours.T_R1tool_cam);
    for (const auto& [name, X_cv] : opencv_hand_eye_all(obs)) record(name, X_cv);
  }
  nlohmann::json report = {{"poses", poses}, {"datasets", datasets}, {"seed", seed},
                           {"noise_mm", sigma_t * 1e3}, {"noise_deg", geometry::rad_to_deg(sigma_r)},
                           {"conditioning_warnings", warnings}};
  std::string best_cv;
  for (const auto& [name, errs] : rot_err) {
    report[name] = {{"rot_err_deg", mean_of(errs)}, {"trans_err_mm", mean_of(trans_err[name])}};
    if (name != "ours" && (best_cv.empty() || mean_of(trans_err[name]) < mean_of(trans_err[best_cv]))) best_cv = name;
  }
  report["best_opencv"] = best_cv;
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("eval handeye: %ld datasets x %ld poses, noise %.2f mm / %.2f deg (mean error of T_R1tool_cam)\n",
                datasets, poses, sigma_t * 1e3, geometry::rad_to_deg(sigma_r));
    for (const auto& [name, errs] : rot_err)
      std::printf("  %-20s rot %.4f deg  trans %.4f mm\n", name.c_str(), mean_of(errs), mean_of(trans_err[name]));
  }
  return kExitOk;
}

}  // namespace

int cmd_eval(const Argv& argv) {
  if (argv.empty() || argv[0] == "--help" || argv[0] == "-h") {
    std::fputs(kHelp, argv.empty() ? stderr : stdout);
    return argv.empty() ? kExitUsage : kExitOk;
  }
  const Argv rest(argv.begin() + 1, argv.end());
  // markers, can-stream, schedule and fleet-load have their own help; the others are described here.
  if (argv[0] == "markers") return cmd_eval_markers(rest);
  if (argv[0] == "can-stream") return cmd_eval_can_stream(rest);
  if (argv[0] == "schedule") return cmd_eval_schedule(rest);
  if (argv[0] == "fleet-load") return cmd_eval_fleet_load(rest);
  if (wants_help(rest, kHelp)) return kExitOk;
  if (argv[0] == "localize") return eval_localize(rest);
  if (argv[0] == "handeye") return eval_handeye(rest);
  throw UsageError("unknown evaluation '" + argv[0] + "' (available: localize, handeye, markers, can-stream, schedule, fleet-load)");
}

}  // namespace platehand::tools
