// platehand eval markers: marker corner and pose accuracy on rendered frames.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <random>

#include <nlohmann/json.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/opencv_camera/frame_source.hpp"
#include "drivers/sim/render/sim_camera.hpp"
#include "geometry/marker/dictionary_names.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "geometry/marker/stag.hpp"
#include "geometry/pose_filter.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/profile_option.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/eval_markers_modes.hpp"
#include "tools/cli/stats.hpp"

namespace platehand::tools {

namespace {
using geometry::Pose;
namespace marker = geometry::marker;


std::array<cv::Point2d, 4> true_corners(const Pose& T_cam_marker, double size, const marker::CameraModel& cam) {
  std::vector<cv::Point3d> c;
  for (const auto& p : marker::marker_object_points(size)) {
    const Eigen::Vector3d q = T_cam_marker * Eigen::Vector3d(p.x, p.y, p.z);
    c.emplace_back(q.x(), q.y(), q.z());
  }
  std::vector<cv::Point2d> px;
  cv::projectPoints(c, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam.K, cam.distortion, px);
  return {px[0], px[1], px[2], px[3]};
}

cv::Rect roi_around(const std::array<cv::Point2d, 4>& corners, const cv::Size& size) {
  std::vector<cv::Point2f> pts(corners.begin(), corners.end());
  cv::Rect r = cv::boundingRect(pts);
  const int grow = std::max(16, r.width / 3);
  return cv::Rect(r.x - grow, r.y - grow, r.width + 2 * grow, r.height + 2 * grow) & cv::Rect(cv::Point(), size);
}

int eval_markers(const Argv& argv) {
  const Args args(argv, {"--json", "--jitter", "--no-ellipse"},
                  {"--frames", "--seed", "--resolution", "--noise", "--marker-mm", "--refinement", "--dict", "--frames-per-view",
                   "--false-positives", "--images", "--profile"});
  const long frames = args.integer("--frames", 500, 1, 100000);
  const bool jitter = args.flag("--jitter");
  const long per_view = args.integer("--frames-per-view", jitter ? 100 : 5, jitter ? 2 : 1, jitter ? 10000 : 100);
  const std::uint64_t seed = args.seed("--seed", 1);
  const double size = args.number("--marker-mm", 40.0, 5.0, 500.0) * 1e-3;
  drivers::sim_camera::SimCameraParams params;
  // --profile study (the default): the study's webcam (its blur, sensor noise, lighting
  // and MJPEG) and a marker printed at its printer's scale; ideal: the clean renderer.
  const drivers::sim::SimProfile profile = profile_option(args, drivers::sim::SimProfile::kStudy);
  drivers::sim::SimWorldParams world;
  drivers::sim::apply_profile(profile, world);
  params.webcam = profile == drivers::sim::SimProfile::kStudy;
  params.effects = world.camera_effects;
  if (args.has("--noise")) {
    if (params.webcam) throw UsageError("--noise sets the ideal renderer's noise; the study profile's comes from its sensor");
    params.noise_sigma = args.number("--noise", params.noise_sigma, 0.0, 50.0);
  }
  if (args.has("--resolution")) {
    int w = 0, h = 0;
    const std::string r = args.text("--resolution", "");
    if (std::sscanf(r.c_str(), "%dx%d", &w, &h) != 2 || w < 64 || h < 48 || w > 8192 || h > 8192)
      throw UsageError("--resolution expects WxH like 640x480, got '" + r + "'");
    const double scale = w / 640.0;
    params.camera.K = cv::Matx33d(600 * scale, 0, (w - 1) / 2.0, 0, 600 * scale, (h - 1) / 2.0, 0, 0, 1);
    params.camera.size = cv::Size(w, h);
  }
  marker::DetectorOptions options;
  options.dictionary = marker::canonical_dictionary_name(args.text("--dict", options.dictionary));
  if (!marker::is_known_dictionary(options.dictionary))
    throw UsageError("--dict: unknown marker dictionary '" + options.dictionary + "' (" + marker::dictionary_name_list() + ")");
  try {
    if (args.has("--refinement")) options.refinement = marker::parse_corner_refinement(args.text("--refinement", ""));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--refinement: ") + e.what());
  }
  const bool stag = marker::stag::is_stag(options.dictionary);
  if (args.flag("--no-ellipse")) {
    if (!stag) throw UsageError("--no-ellipse is STag's (the disc step); --dict " + options.dictionary + " has no disc");
    options.stag.ellipse_refinement = false;
  }
  if (jitter && args.has("--false-positives")) throw UsageError("--jitter and --false-positives are two modes: give one");
  if (args.has("--images") && !args.has("--false-positives")) throw UsageError("--images adds photos to --false-positives");
  // The printed marker is this much larger than its nominal size (drawn once per seed).
  std::mt19937_64 print_rng(seed * 0x94D049BB133111EBULL + 3);
  const double print_scale = 1.0 + world.marker.print_scale_sigma * std::normal_distribution<double>(0.0, 1.0)(print_rng);
  // The study's lens: the believed one above is its calibration; frames come from the real one.
  drivers::sim_camera::SimCameraParams render_params = params;
  if (profile == drivers::sim::SimProfile::kStudy) {
    hal::CameraIntrinsics lens = params.camera.to_intrinsics();
    drivers::sim::draw_lens_residual(seed).apply_to(lens);
    render_params.camera = marker::CameraModel::from_intrinsics(lens);
  }
  EvalMarkersSetup setup{params, options, size, seed, per_view, args.flag("--json")};
  setup.print_scale = print_scale;
  setup.profile = drivers::sim::to_string(profile);
  if (jitter) return eval_markers_jitter(setup);
  if (args.has("--false-positives"))
    return eval_markers_false_positives(setup, args.integer("--false-positives", 10000, 1, 10000000), args.text("--images", ""));
  marker::DetectorOptions plain = options;
  plain.refinement = marker::CornerRefinement::kSubpix;
  const marker::MarkerDetector detector(options), plain_detector(plain);
  drivers::sim_camera::SimCameraRenderer renderer(render_params, seed);
  // Another family is judged on the views where AprilTag 36h11 (our default) detects: the
  // same view rendered with that marker, through its own renderer (its own noise).
  const bool against_apriltag = options.dictionary != "apriltag_36h11";
  const marker::MarkerDetector apriltag_detector{marker::DetectorOptions{}};
  drivers::sim_camera::SimCameraRenderer apriltag_renderer(render_params, seed + 1000003);
  const std::vector<drivers::sim_camera::TexturedPlane> apriltag_planes = {
      drivers::sim_camera::make_marker_plane("apriltag_36h11", 0, size * print_scale, Pose::Identity())};
  long apriltag_detected = 0, detected_where_apriltag = 0;
  cv::Mat apriltag_image;
  std::mt19937_64 rng(seed * 31 + 7);
  std::uniform_real_distribution<double> u01(0, 1), u(-1, 1);

  const Pose T_world_marker = Pose::Identity();
  const std::vector<drivers::sim_camera::TexturedPlane> planes = {
      drivers::sim_camera::make_marker_plane(options.dictionary, 0, size * print_scale, T_world_marker)};
  const std::map<int, double> sizes = {{0, size}};
  std::vector<double> pos_err, rot_err, corner_err, corner_err_plain;
  long detected = 0, flips_raw = 0, flips_filtered = 0, views = 0, ambiguous = 0;
  double full_s = 0, roi_s = 0;
  long full_n = 0, roi_n = 0;
  cv::Mat image;
  for (long f = 0; f < frames;) {
    // A viewpoint: 0.2-0.5 m away, up to 50 deg off the marker normal, marker anywhere in view.
    const double dist = 0.2 + 0.3 * u01(rng);
    const double off = geometry::deg_to_rad(50.0) * u01(rng), az = geometry::kPi * u(rng);
    const Eigen::Vector3d eye = dist * Eigen::Vector3d(std::sin(off) * std::cos(az), std::sin(off) * std::sin(az), std::cos(off));
    const Eigen::Vector3d aim = Eigen::Vector3d(u(rng), u(rng), 0) * 0.25 * dist * 0.5;
    const Pose T_world_cam = look_at(eye, aim, geometry::kPi * u(rng));
    const Pose T_cam_marker = T_world_cam.inverse() * T_world_marker;
    const auto truth = true_corners(T_cam_marker, size * print_scale, render_params.camera);  // as printed, through the real lens
    bool in_view = true;
    for (const auto& c : truth)
      if (c.x < 4 || c.y < 4 || c.x > params.camera.size.width - 5 || c.y > params.camera.size.height - 5) in_view = false;
    if (!in_view) continue;  // the eval is about markers the camera can see
    ++views;
    geometry::PoseFilter filter;
    bool have_track = false;
    std::array<cv::Point2d, 4> last{};
    for (long k = 0; k < per_view && f < frames; ++k, ++f) {
      renderer.render(T_world_cam, planes, {}, image);
      auto t0 = std::chrono::steady_clock::now();
      const auto obs = detector.detect(image, params.camera, sizes);
      full_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++full_n;
      if (have_track) {
        // ROI tracking: refine the last corners in place and check the bits; else detect
        // in a window around them; else the full frame.
        t0 = std::chrono::steady_clock::now();
        marker::MarkerObservation previous;
        previous.id = 0;
        previous.corners = last;
        auto tracked = detector.track(image, params.camera, sizes, {previous});
        if (tracked.empty()) tracked = detector.detect(image, params.camera, sizes, roi_around(last, image.size()));
        if (tracked.empty()) tracked = detector.detect(image, params.camera, sizes);
        roi_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++roi_n;
      }
      const marker::MarkerObservation* o = nullptr;
      for (const auto& ob : obs)
        if (ob.id == 0 && ob.has_pose) o = &ob;
      if (against_apriltag) {
        apriltag_renderer.render(T_world_cam, apriltag_planes, {}, apriltag_image);
        bool seen = false;
        for (const auto& ob : apriltag_detector.detect(apriltag_image, params.camera, sizes)) seen = seen || (ob.id == 0 && ob.has_pose);
        apriltag_detected += seen;
        detected_where_apriltag += seen && o;
      }
      if (!o) continue;
      ++detected;
      have_track = true;
      last = o->corners;
      if (o->ambiguous) ++ambiguous;
      for (int c = 0; c < 4; ++c) corner_err.push_back(cv::norm(o->corners[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]));
      for (const auto& ob : plain_detector.detect(image, params.camera, sizes))
        if (ob.id == 0)
          for (int c = 0; c < 4; ++c)
            corner_err_plain.push_back(cv::norm(ob.corners[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]));
      pos_err.push_back(geometry::translation_error(o->T_cam_marker, T_cam_marker) * 1e3);
      const double re = geometry::rad_to_deg(geometry::rotation_error_rad(o->T_cam_marker, T_cam_marker));
      rot_err.push_back(re);
      if (re > 10.0) ++flips_raw;
      filter.add(o->T_cam_marker);
    }
    const geometry::PoseFilterResult fr = filter.estimate();
    if (fr.status == geometry::PoseFilterStatus::kOk &&
        geometry::rad_to_deg(geometry::rotation_error_rad(fr.mean, T_cam_marker)) > 10.0)
      ++flips_filtered;
  }
  nlohmann::json report = {
      {"profile", setup.profile},
      {"print_scale", print_scale},
      {"frames", frames},
      {"views", views},
      {"seed", seed},
      {"resolution", std::to_string(params.camera.size.width) + "x" + std::to_string(params.camera.size.height)},
      {"noise", params.noise_sigma},
      {"refinement", marker::to_string(options.refinement)},
      {"dictionary", options.dictionary},
      {"detection_rate", static_cast<double>(detected) / static_cast<double>(frames)},
      // No detection means no error figures (null), never an error of zero.
      {"pos_err_mm", pos_err.empty() ? nlohmann::json(nullptr)
                                     : nlohmann::json{{"mean", mean_of(pos_err)}, {"p95", percentile_of(pos_err, 95)},
                                                      {"max", max_of(pos_err)}}},
      {"rot_err_deg", rot_err.empty() ? nlohmann::json(nullptr)
                                      : nlohmann::json{{"mean", mean_of(rot_err)}, {"p95", percentile_of(rot_err, 95)},
                                                       {"max", max_of(rot_err)}}},
      {"flips_raw", flips_raw},
      {"flips_after_filter", flips_filtered},
      {"ambiguous_frames", ambiguous},
      {"corner_err_px", corner_err.empty() ? nlohmann::json(nullptr)
                                           : nlohmann::json{{"mean", mean_of(corner_err)}, {"p95", percentile_of(corner_err, 95)}}},
      {"corner_err_px_aruco_subpix",
       corner_err_plain.empty() ? nlohmann::json(nullptr)
                                : nlohmann::json{{"mean", mean_of(corner_err_plain)}, {"p95", percentile_of(corner_err_plain, 95)}}},
      {"fps_full", full_n ? full_n / full_s : 0.0},
      {"fps_roi", roi_n ? roi_n / roi_s : 0.0},
  };
  if (stag) report["ellipse_refinement"] = options.stag.ellipse_refinement;
  if (against_apriltag) {
    report["apriltag_36h11_detected_frames"] = apriltag_detected;
    report["detection_where_apriltag_detects"] =
        apriltag_detected ? nlohmann::json(static_cast<double>(detected_where_apriltag) / static_cast<double>(apriltag_detected))
                          : nlohmann::json(nullptr);
  }
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("eval markers (profile %s, marker printed at %.4f of its size): %s, %ld frames (%ld views), detection rate %.3f\n",
                setup.profile.c_str(), print_scale, options.dictionary.c_str(), frames, views,
                report["detection_rate"].get<double>());
    if (against_apriltag && apriltag_detected)
      std::printf("  detected in %.3f of the %ld frames where apriltag_36h11 detects at the same view\n",
                  report["detection_where_apriltag_detects"].get<double>(), apriltag_detected);
    if (pos_err.empty()) {
      std::printf("  no marker was detected: no error figures\n");
    } else {
      std::printf("  position error mean %.3f p95 %.3f max %.3f mm; rotation mean %.3f p95 %.3f max %.3f deg\n",
                  mean_of(pos_err), percentile_of(pos_err, 95), max_of(pos_err), mean_of(rot_err),
                  percentile_of(rot_err, 95), max_of(rot_err));
      std::printf("  corner error mean %.3f px (%s %.3f px); flips raw %ld, after filter %ld\n", mean_of(corner_err),
                  stag ? "contour corners" : "plain aruco subpix", mean_of(corner_err_plain), flips_raw, flips_filtered);
    }
    std::printf("  %.0f fps full frame, %.0f fps with ROI tracking\n", report["fps_full"].get<double>(),
                report["fps_roi"].get<double>());
  }
  return kExitOk;
}

constexpr const char* kEvalMarkersHelp =
    "usage: platehand eval markers [--frames N] [--frames-per-view K] [--seed S] [--resolution WxH] [--noise SIGMA]\n"
    "                              [--marker-mm S] [--refinement none|subpixel|contour|apriltag|edge_fit] [--dict NAME]\n"
    "                              [--no-ellipse] [--profile ideal|study] [--json]\n"
    "       platehand eval markers --jitter [--frames-per-view K] [--dict NAME] [--seed S] [--noise SIGMA] [--json]\n"
    "       platehand eval markers --false-positives N [--images DIR] [--dict NAME] [--seed S] [--json]\n"
    "  Renders frames of one marker from random viewpoints with the simulated camera and reports detection\n"
    "  rate, corner error, pose error (position, rotation), IPPE flips and frame rates. Defaults: --frames 500,\n"
    "  --frames-per-view 5, --seed 1, --resolution 640x480, --noise 2 (grey levels), --marker-mm 40,\n  --refinement edge_fit,"
    "\n"
    "  --dict apriltag_36h11 (OpenCV's DICT_ names work too; stag_hd11 ... stag_hd23 are STag's libraries).\n"
    "  Another --dict than apriltag_36h11 is also judged on the frames where AprilTag 36h11 detects at the same view.\n"
    "  --no-ellipse: STag's pose from its square alone, without the disc's edge.\n"
    "  --jitter: the pose's spread over --frames-per-view (100) frames of each of 9 static views (0.25, 0.35, 0.45 m\n"
    "  by 0, 20, 40 deg), for --dict (and, for STag, without the disc step) and AprilTag 36h11 with its edge fit (also\n"
    "  with the sides sampled to 0.05 of the side from the corners, and without the inner corners), and the median\n"
    "  ratio over the views.\n"
    "  --false-positives N: N marker-free frames (white noise, blobs, clutter of boxes, discs and dark squares;\n"
    "  --images DIR adds crops of those photos); exit 1 when any frame gives an id.\n"
    "  --profile study (the default; every mode): the study profile's webcam (fixed-focus blur by depth, sensor\n"
    "  noise under auto exposure, MJPEG; --noise does not apply) and, for the random views, its real lens against\n"
    "  the believed one and the marker printed at its printer's scale error (both drawn per --seed; docs/sim.md).\n"
    "  --profile ideal: the clean renderer, the algorithms' own figures.\n";
}  // namespace

int cmd_eval_markers(const Argv& argv) {
  if (wants_help(argv, kEvalMarkersHelp)) return kExitOk;
  return eval_markers(argv);
}

}  // namespace platehand::tools
