// platehand detect / calibrate camera / sim render-board.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/opencv_camera/frame_source.hpp"
#include "drivers/sim_camera/sim_camera.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

namespace platehand::tools {

namespace {
namespace marker = geometry::marker;
using geometry::Pose;


nlohmann::json matrix_mm(const Pose& T) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(T.matrix()(r, c) * (c == 3 && r < 3 ? 1e3 : 1.0));
    rows.push_back(row);
  }
  return rows;
}

struct BoardSpec {
  int cols = 7, rows = 5;
  double square_m = 0.030, marker_m = 0.022;
  std::string dictionary = "apriltag_36h11";
};

BoardSpec parse_board(const std::string& text) {
  // charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT
  BoardSpec b;
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ':');) parts.push_back(part);
  const std::string usage = "--board expects charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT (e.g. charuco:7x5:30:22:apriltag_36h11), got '" + text + "'";
  if (parts.size() != 5 || parts[0] != "charuco") throw UsageError(usage);
  if (std::sscanf(parts[1].c_str(), "%dx%d", &b.cols, &b.rows) != 2 || b.cols < 3 || b.rows < 3 || b.cols > 50 || b.rows > 50)
    throw UsageError(usage + " (COLSxROWS: each 3..50)");
  char* end = nullptr;
  b.square_m = std::strtod(parts[2].c_str(), &end) * 1e-3;
  if (*end || !(b.square_m > 0)) throw UsageError(usage + " (SQUARE_MM must be positive)");
  b.marker_m = std::strtod(parts[3].c_str(), &end) * 1e-3;
  if (*end || !(b.marker_m > 0) || b.marker_m >= b.square_m) throw UsageError(usage + " (MARKER_MM must be positive and below SQUARE_MM)");
  b.dictionary = parts[4];
  try {
    marker::dictionary_by_name(b.dictionary);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return b;
}

cv::Ptr<cv::aruco::CharucoBoard> make_board(const BoardSpec& b) {
  return cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.square_m), static_cast<float>(b.marker_m),
                                         marker::dictionary_by_name(b.dictionary));
}

constexpr const char* kDetectHelp =
    "usage: platehand detect --source images:DIR|video:FILE|v4l2:/dev/videoN --camera CALIB.yaml [--dict NAME]\n"
    "                        [--marker-mm S] [--refinement R] [--json]\n"
    "  One JSON object per frame: frame (name or index), markers [{id, corners, T_cam_marker (4x4, mm),\n"
    "  reprojection_error_px, ambiguous}].\n";
constexpr const char* kRenderBoardHelp =
    "usage: platehand sim render-board --out DIR [--board charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT] [--views N] [--seed S]\n"
    "  Renders N views of a ChArUco board with the simulated camera (PNG) and writes the true\n"
    "  intrinsics to DIR/truth.yaml, so camera calibration can be tested end to end.\n";
constexpr const char* kCalibrateCameraHelp =
    "usage: platehand calibrate camera --images DIR --board charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT [--out FILE] [--json]\n"
    "  Writes intrinsics and distortion as OpenCV FileStorage YAML (default DIR/camera.yaml).\n";
}  // namespace

int cmd_detect(const Argv& argv) {
  if (wants_help(argv, kDetectHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--source", "--camera", "--dict", "--marker-mm", "--refinement"});
  const std::string source_spec = args.required_text("--source");
  const marker::CameraModel camera = marker::load_camera_model(args.required_text("--camera"));
  marker::DetectorOptions options;
  options.dictionary = args.text("--dict", options.dictionary);
  try {
    marker::dictionary_by_name(options.dictionary);
    if (args.has("--refinement")) options.refinement = marker::parse_corner_refinement(args.text("--refinement", ""));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const double size = args.number("--marker-mm", 40.0, 1.0, 2000.0) * 1e-3;
  std::unique_ptr<drivers::opencv_camera::FrameSource> source;
  try {
    source = drivers::opencv_camera::make_frame_source(source_spec, camera.size.width, camera.size.height);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (source->configure() != hal::CallbackReturn::kSuccess) {
    const auto* folder = dynamic_cast<drivers::opencv_camera::ImageFolderCamera*>(source.get());
    const auto* video = dynamic_cast<drivers::opencv_camera::VideoCaptureCamera*>(source.get());
    throw std::runtime_error(folder ? folder->error() : video ? video->error() : "cannot open the source");
  }
  source->set_intrinsics(camera.to_intrinsics());
  if (source->activate() != hal::CallbackReturn::kSuccess) throw std::runtime_error("the frame source did not start");
  const marker::MarkerDetector detector(options);
  std::map<int, double> sizes;
  for (int id = 0; id < 1000; ++id) sizes[id] = size;  // every id at the given size
  long frames = 0, with_markers = 0;
  const bool is_live = source_spec.rfind("v4l2:", 0) == 0;
  for (;;) {
    hal::CameraFrame frame;
    const hal::ReturnType r = source->capture(frame, 1'000'000'000);
    if (r == hal::ReturnType::kDeactivate) break;
    if (r != hal::ReturnType::kOk) {
      if (is_live) continue;
      break;
    }
    if (source->last_image().size() != camera.size)
      std::fprintf(stderr, "platehand detect: warning: frame %s is %dx%d but the calibration is %dx%d\n",
                   source->last_name().c_str(), source->last_image().cols, source->last_image().rows, camera.size.width,
                   camera.size.height);
    const auto obs = detector.detect(source->last_image(), camera, sizes);
    nlohmann::json markers = nlohmann::json::array();
    for (const auto& o : obs) {
      nlohmann::json corners = nlohmann::json::array();
      for (const auto& c : o.corners) corners.push_back({c.x, c.y});
      nlohmann::json m = {{"id", o.id}, {"corners", corners}, {"ambiguous", o.ambiguous}};
      if (o.has_pose) {
        m["T_cam_marker"] = matrix_mm(o.T_cam_marker);
        m["reprojection_error_px"] = o.reprojection_error_px;
      }
      markers.push_back(m);
    }
    if (!obs.empty()) ++with_markers;
    const nlohmann::json line = {{"frame", source->last_name()}, {"index", frames}, {"markers", markers}};
    if (args.flag("--json")) {
      std::cout << line.dump() << std::endl;
    } else {
      std::printf("%s: %zu marker(s)", source->last_name().c_str(), obs.size());
      for (const auto& o : obs)
        if (o.has_pose)
          std::printf("  id %d at %.1f %.1f %.1f mm (reproj %.3f px%s)", o.id, o.T_cam_marker.translation().x() * 1e3,
                      o.T_cam_marker.translation().y() * 1e3, o.T_cam_marker.translation().z() * 1e3,
                      o.reprojection_error_px, o.ambiguous ? ", ambiguous" : "");
      std::printf("\n");
    }
    ++frames;
  }
  if (!args.flag("--json")) std::printf("%ld frames, %ld with markers\n", frames, with_markers);
  return frames > 0 ? kExitOk : kExitFailure;
}

int cmd_sim_render_board(const Argv& argv) {
  if (wants_help(argv, kRenderBoardHelp)) return kExitOk;
  const Args args(argv, {}, {"--out", "--board", "--views", "--seed"});
  const std::string out = args.required_text("--out");
  const BoardSpec spec = parse_board(args.text("--board", "charuco:7x5:30:22:apriltag_36h11"));
  const long views = args.integer("--views", 20, 1, 500);
  const std::uint64_t seed = args.seed("--seed", 1);
  std::filesystem::create_directories(out);
  drivers::sim_camera::SimCameraParams params;
  drivers::sim_camera::SimCameraRenderer renderer(params, seed);
  // Board texture at 64 texels per square, with half a square of white margin.
  const int ppsq = 64;
  cv::Mat board_img;
  make_board(spec)->draw(cv::Size(spec.cols * ppsq, spec.rows * ppsq), board_img, 0, 1);
  cv::Mat texture(board_img.rows + ppsq, board_img.cols + ppsq, CV_8U, cv::Scalar(255));
  board_img.copyTo(texture(cv::Rect(ppsq / 2, ppsq / 2, board_img.cols, board_img.rows)));
  texture.setTo(30, texture < 128);
  texture.setTo(235, texture >= 128);
  drivers::sim_camera::TexturedPlane plane;
  plane.texture = texture;
  plane.size_m = cv::Size2d((spec.cols + 1) * spec.square_m, (spec.rows + 1) * spec.square_m);
  std::mt19937_64 rng(seed * 13 + 5);
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  const double extent = std::max(spec.cols, spec.rows) * spec.square_m;
  for (long v = 0; v < views; ++v) {
    const double dist = extent * (1.6 + 0.8 * u01(rng));
    const double tilt = geometry::deg_to_rad(10 + 35 * u01(rng)), az = geometry::kPi * u(rng);
    const Eigen::Vector3d eye = dist * Eigen::Vector3d(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), std::cos(tilt));
    Eigen::Matrix3d R;
    R.col(2) = (Eigen::Vector3d(u(rng), u(rng), 0) * 0.1 * extent - eye).normalized();
    R.col(0) = R.col(2).unitOrthogonal();
    R.col(1) = R.col(2).cross(R.col(0));
    R = R * Eigen::AngleAxisd(geometry::kPi * u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    cv::Mat img;
    renderer.render(geometry::make_pose(R, eye), {plane}, {}, img);
    char name[64];
    std::snprintf(name, sizeof name, "board_%03ld.png", v);
    cv::imwrite((std::filesystem::path(out) / name).string(), img);
  }
  marker::save_camera_model((std::filesystem::path(out) / "truth.yaml").string(), params.camera);
  std::printf("rendered %ld board views into %s (true intrinsics in truth.yaml)\n", views, out.c_str());
  return kExitOk;
}

int cmd_calibrate_camera(const Argv& argv) {
  if (wants_help(argv, kCalibrateCameraHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--images", "--board", "--out"});
  const std::string dir = args.required_text("--images");
  const BoardSpec spec = parse_board(args.required_text("--board"));
  const std::string out = args.text("--out", (std::filesystem::path(dir) / "camera.yaml").string());
  drivers::opencv_camera::ImageFolderCamera source(dir);
  if (source.configure() != hal::CallbackReturn::kSuccess || source.activate() != hal::CallbackReturn::kSuccess)
    throw std::runtime_error(source.error());
  const auto board = make_board(spec);
  const auto dictionary = marker::dictionary_by_name(spec.dictionary);
  auto parameters = cv::aruco::DetectorParameters::create();
  parameters->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<cv::Mat> all_corners, all_ids;
  cv::Size size;
  long images = 0;
  std::vector<std::string> unusable;
  for (;;) {
    hal::CameraFrame frame;
    if (source.capture(frame, 0) != hal::ReturnType::kOk) break;
    ++images;
    const cv::Mat& img = source.last_image();
    if (size.area() == 0) size = img.size();
    if (img.size() != size) {
      unusable.push_back(source.last_name() + " (size differs)");
      continue;
    }
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(img, dictionary, corners, ids, parameters);
    if (ids.size() < 4) {
      unusable.push_back(source.last_name() + " (" + std::to_string(ids.size()) + " markers)");
      continue;
    }
    cv::Mat ch_corners, ch_ids;
    const int n = cv::aruco::interpolateCornersCharuco(corners, ids, img, board, ch_corners, ch_ids);
    if (n < 6) {
      unusable.push_back(source.last_name() + " (" + std::to_string(n) + " board corners)");
      continue;
    }
    all_corners.push_back(ch_corners);
    all_ids.push_back(ch_ids);
  }
  const long usable = static_cast<long>(all_corners.size());
  if (usable < 5) {
    std::string why;
    for (const auto& u : unusable) why += "\n  " + u;
    throw std::runtime_error("only " + std::to_string(usable) + " of " + std::to_string(images) +
                             " images are usable views of the board (need at least 5):" + why);
  }
  marker::CameraModel model;
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  // k3 fixed at 0: webcam lenses need k1, k2, p1, p2, and a free k3 lets a planar target
  // trade it against the focal length. Start from the centre and a ~60 deg field of view.
  K = (cv::Mat_<double>(3, 3) << 0.87 * size.width, 0, (size.width - 1) / 2.0, 0, 0.87 * size.width,
       (size.height - 1) / 2.0, 0, 0, 1);
  dist = cv::Mat::zeros(1, 5, CV_64F);
  model.rms_reprojection_px = cv::aruco::calibrateCameraCharuco(
      all_corners, all_ids, board, size, K, dist, rvecs, tvecs, cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12));
  // Second pass without the corners the first fit cannot explain (a sub-pixel search that
  // slid onto a neighbouring feature), then calibrate again.
  long rejected_corners = 0;
  {
    std::vector<cv::Mat> kept_corners, kept_ids;
    for (std::size_t v = 0; v < all_corners.size(); ++v) {
      std::vector<cv::Point3f> object;
      for (int i = 0; i < all_ids[v].rows; ++i) object.push_back(board->chessboardCorners[static_cast<std::size_t>(all_ids[v].at<int>(i))]);
      std::vector<cv::Point2f> projected;
      cv::projectPoints(object, rvecs[v], tvecs[v], K, dist, projected);
      cv::Mat c, id;
      for (int i = 0; i < all_ids[v].rows; ++i) {
        if (cv::norm(projected[static_cast<std::size_t>(i)] - all_corners[v].at<cv::Point2f>(i)) > 1.0) {
          ++rejected_corners;
          continue;
        }
        c.push_back(all_corners[v].at<cv::Point2f>(i));
        id.push_back(all_ids[v].at<int>(i));
      }
      if (c.rows >= 6) {
        kept_corners.push_back(c);
        kept_ids.push_back(id);
      }
    }
    if (rejected_corners > 0 && kept_corners.size() >= 5) {
      all_corners = kept_corners;
      all_ids = kept_ids;
      model.rms_reprojection_px = cv::aruco::calibrateCameraCharuco(
          all_corners, all_ids, board, size, K, dist, rvecs, tvecs, cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
          cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12));
    }
  }
  model.K = cv::Matx33d(K);
  model.distortion = dist.reshape(1, 1).colRange(0, 5).clone();
  model.size = size;
  marker::save_camera_model(out, model);
  const nlohmann::json report = {{"images", images}, {"usable", usable}, {"rejected_corners", rejected_corners}, {"rms_px", model.rms_reprojection_px},
                                 {"fx", model.K(0, 0)}, {"fy", model.K(1, 1)}, {"cx", model.K(0, 2)}, {"cy", model.K(1, 2)},
                                 {"distortion", std::vector<double>(model.distortion.begin<double>(), model.distortion.end<double>())},
                                 {"out", out}};
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("calibrated from %ld of %ld images: RMS reprojection %.3f px\n", usable, images, model.rms_reprojection_px);
    std::printf("  fx %.2f fy %.2f cx %.2f cy %.2f; written to %s\n", model.K(0, 0), model.K(1, 1), model.K(0, 2),
                model.K(1, 2), out.c_str());
  }
  return kExitOk;
}

}  // namespace platehand::tools
