// platehand calibrate camera: intrinsics from ChArUco images.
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

#include "tools/cli/charuco_board.hpp"

namespace platehand::tools {

namespace {
namespace marker = geometry::marker;
using geometry::Pose;

constexpr const char* kCalibrateCameraHelp =
    "usage: platehand calibrate camera --images DIR --board charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT [--out FILE] [--json]\n"
    "  Writes intrinsics and distortion as OpenCV FileStorage YAML (default DIR/camera.yaml).\n";}  // namespace

int cmd_calibrate_camera(const Argv& argv) {
  if (wants_help(argv, kCalibrateCameraHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--images", "--board", "--out"});
  const std::string dir = args.required_text("--images");
  const BoardSpec spec = parse_board(args.required_text("--board"));
  const std::string out = args.text("--out", (std::filesystem::path(dir) / "camera.yaml").string());
  drivers::opencv_camera::ImageFolderCamera source(dir);
  if (source.configure() != hal::CallbackReturn::kSuccess || source.activate() != hal::CallbackReturn::kSuccess)
    throw InputError("--images " + dir + ": " + source.error());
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
