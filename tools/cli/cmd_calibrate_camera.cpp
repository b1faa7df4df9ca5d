// platehand calibrate camera: intrinsics from ChArUco images.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/opencv_camera/frame_source.hpp"
#include "drivers/sim/render/sim_camera.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "tools/cli/args.hpp"
#include "tools/cli/commands.hpp"

#include "tools/cli/charuco_board.hpp"

namespace platehand::tools {

namespace {
namespace marker = geometry::marker;
using geometry::Pose;

constexpr const char* kCalibrateCameraHelp =
    "usage: platehand calibrate camera --images DIR --board charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT [--out FILE]\n"
    "                                  [--max-rms PX] [--force] [--json]\n"
    "  Writes intrinsics and distortion as OpenCV FileStorage YAML (default DIR/camera.yaml); robot.yaml\n"
    "  uses it as vision.calibration_file. Each view's RMS reprojection error is reported; views above\n"
    "  3x the median (and 0.5 px) are dropped and the rest calibrated again. A final RMS above --max-rms\n"
    "  (default 1.0 px: a wrong --board gives tens of px) exits 1 and writes nothing, unless --force.\n"
    "  A truth.yaml beside the images (from `platehand sim render-board`) is compared against.\n";

struct View {
  std::string name;
  cv::Mat corners, ids;
  double rms_px = 0.0;
  std::vector<double> corner_errors_px;  // from the last calibration that used this view
  bool dropped = false;
};

double calibrate(std::vector<View*>& views, const cv::Ptr<cv::aruco::CharucoBoard>& board, cv::Size size, cv::Mat& K,
                 cv::Mat& dist) {
  std::vector<cv::Mat> corners, ids, rvecs, tvecs;
  for (View* v : views) {
    corners.push_back(v->corners);
    ids.push_back(v->ids);
  }
  const double rms = cv::aruco::calibrateCameraCharuco(
      corners, ids, board, size, K, dist, rvecs, tvecs, cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12));
  for (std::size_t k = 0; k < views.size(); ++k) {
    View& v = *views[k];
    std::vector<cv::Point3f> object;
    for (int i = 0; i < v.ids.rows; ++i) object.push_back(board->chessboardCorners[static_cast<std::size_t>(v.ids.at<int>(i))]);
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object, rvecs[k], tvecs[k], K, dist, projected);
    double sum = 0.0;
    v.corner_errors_px.clear();
    for (int i = 0; i < v.ids.rows; ++i) {
      const double e = cv::norm(projected[static_cast<std::size_t>(i)] - v.corners.at<cv::Point2f>(i));
      v.corner_errors_px.push_back(e);
      sum += e * e;
    }
    v.rms_px = std::sqrt(sum / std::max(1, v.ids.rows));
  }
  return rms;
}
}  // namespace

int cmd_calibrate_camera(const Argv& argv) {
  if (wants_help(argv, kCalibrateCameraHelp)) return kExitOk;
  const Args args(argv, {"--json", "--force"}, {"--images", "--board", "--out", "--max-rms"});
  const std::string dir = args.required_text("--images");
  const BoardSpec spec = parse_board(args.required_text("--board"));
  const std::string out = args.text("--out", (std::filesystem::path(dir) / "camera.yaml").string());
  (void)args.number("--max-rms", 1.0, 0.01, 100.0);  // checked before any work
  {
    const std::filesystem::path parent = std::filesystem::absolute(out).parent_path();
    std::error_code ec;
    if (std::filesystem::is_directory(out, ec)) throw UsageError("--out " + out + ": is a directory");
    if (std::filesystem::exists(parent, ec) && ::access(parent.c_str(), W_OK) != 0)
      throw UsageError("--out " + out + ": cannot write in " + parent.string());
  }
  drivers::opencv_camera::ImageFolderCamera source(dir);
  if (source.configure() != hal::CallbackReturn::kSuccess || source.activate() != hal::CallbackReturn::kSuccess)
    throw InputError("--images " + dir + ": " + source.error());
  const auto board = make_board(spec);
  const auto dictionary = marker::dictionary_by_name(spec.dictionary);
  auto parameters = cv::aruco::DetectorParameters::create();
  parameters->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<View> views;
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
    View view;
    view.name = source.last_name();
    view.corners = ch_corners;
    view.ids = ch_ids;
    views.push_back(std::move(view));
  }
  if (images == 0) throw InputError("--images " + dir + ": no readable images in the folder");
  const long usable = static_cast<long>(views.size());
  if (usable < 5) {
    std::string why;
    for (const auto& u : unusable) why += "\n  " + u;
    throw std::runtime_error("only " + std::to_string(usable) + " of " + std::to_string(images) +
                             " images are usable views of the board (need at least 5):" + why);
  }
  marker::CameraModel model;
  cv::Mat K, dist;
  // k3 fixed at 0: webcam lenses need k1, k2, p1, p2, and a free k3 lets a planar target
  // trade it against the focal length. Start from the centre and a ~60 deg field of view.
  K = (cv::Mat_<double>(3, 3) << 0.87 * size.width, 0, (size.width - 1) / 2.0, 0, 0.87 * size.width,
       (size.height - 1) / 2.0, 0, 0, 1);
  dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<View*> used;
  for (View& v : views) used.push_back(&v);
  model.rms_reprojection_px = calibrate(used, board, size, K, dist);
  // Corners the fit cannot explain within a view (a sub-pixel search that slid onto a
  // neighbouring feature) are dropped too, then a last calibration.
  long rejected_corners = 0;
  bool changed = false;
  {
    for (View* v : used) {
      cv::Mat c, id;
      for (int i = 0; i < v->ids.rows; ++i) {
        if (v->corner_errors_px[static_cast<std::size_t>(i)] > 1.0) {
          ++rejected_corners;
          continue;
        }
        c.push_back(v->corners.at<cv::Point2f>(i));
        id.push_back(v->ids.at<int>(i));
      }
      if (c.rows >= 6 && c.rows < v->ids.rows) {
        v->corners = c;
        v->ids = id;
        changed = true;
      }
    }
    if (changed) model.rms_reprojection_px = calibrate(used, board, size, K, dist);
  }
  // Views the fit cannot explain (a blurred or mis-detected board) are dropped, then the
  // rest calibrated again; a whole wrong board spec leaves every view bad, so none is.
  std::vector<double> per_view;
  for (const View* v : used) per_view.push_back(v->rms_px);
  std::nth_element(per_view.begin(), per_view.begin() + static_cast<long>(per_view.size() / 2), per_view.end());
  const double median = per_view[per_view.size() / 2];
  const double view_limit = std::max(0.5, 3.0 * median);
  std::vector<View*> kept;
  for (View* v : used)
    if (v->rms_px <= view_limit) kept.push_back(v);
  long dropped_views = 0;
  if (kept.size() < used.size() && kept.size() >= 5) {
    for (View* v : used) v->dropped = v->rms_px > view_limit;
    dropped_views = static_cast<long>(used.size() - kept.size());
    used = kept;
    model.rms_reprojection_px = calibrate(used, board, size, K, dist);
  }
  model.K = cv::Matx33d(K);
  model.distortion = dist.reshape(1, 1).colRange(0, 5).clone();
  model.size = size;
  const double max_rms = args.number("--max-rms", 1.0, 0.01, 100.0);
  const bool accepted = model.rms_reprojection_px <= max_rms;
  const bool write = accepted || args.flag("--force");
  if (write) marker::save_camera_model(out, model);

  nlohmann::json view_list = nlohmann::json::array();
  for (const View& v : views) view_list.push_back({{"image", v.name}, {"rms_px", v.rms_px}, {"dropped", v.dropped}});
  nlohmann::json report = {{"images", images}, {"usable", usable}, {"dropped_views", dropped_views},
                           {"rejected_corners", rejected_corners}, {"rms_px", model.rms_reprojection_px},
                           {"max_rms_px", max_rms}, {"accepted", accepted},
                           {"fx", model.K(0, 0)}, {"fy", model.K(1, 1)}, {"cx", model.K(0, 2)}, {"cy", model.K(1, 2)},
                           {"distortion", std::vector<double>(model.distortion.begin<double>(), model.distortion.end<double>())},
                           {"views", view_list}, {"out", write ? nlohmann::json(out) : nlohmann::json(nullptr)}};
  // A rendered set carries its true lens beside the images.
  const std::filesystem::path truth_file = std::filesystem::path(dir) / "truth.yaml";
  if (std::filesystem::exists(truth_file)) {
    try {
      const marker::CameraModel truth = marker::load_camera_model(truth_file.string());
      report["vs_truth"] = {{"file", truth_file.string()},
                            {"fx_px", model.K(0, 0) - truth.K(0, 0)}, {"fy_px", model.K(1, 1) - truth.K(1, 1)},
                            {"cx_px", model.K(0, 2) - truth.K(0, 2)}, {"cy_px", model.K(1, 2) - truth.K(1, 2)},
                            {"fx_percent", 100.0 * (model.K(0, 0) - truth.K(0, 0)) / truth.K(0, 0)}};
      // The distortion too: each coefficient's difference, and (since k1, k2 and k3 trade
      // off against each other) what matters, where the two lenses put the same rays: over a
      // grid across the image, the calibrated model's pixel against the true one.
      std::vector<double> d_est(5, 0.0), d_true(5, 0.0);
      cv::Mat de, dt;
      model.distortion.reshape(1, 1).convertTo(de, CV_64F);
      truth.distortion.reshape(1, 1).convertTo(dt, CV_64F);
      for (int i = 0; i < 5; ++i) {
        if (i < de.cols) d_est[static_cast<std::size_t>(i)] = de.at<double>(0, i);
        if (i < dt.cols) d_true[static_cast<std::size_t>(i)] = dt.at<double>(0, i);
      }
      nlohmann::json dd = nlohmann::json::object();
      const char* names[5] = {"k1", "k2", "p1", "p2", "k3"};
      for (int i = 0; i < 5; ++i) dd[names[i]] = d_est[static_cast<std::size_t>(i)] - d_true[static_cast<std::size_t>(i)];
      std::vector<cv::Point2f> grid, rays;
      for (int y = 0; y <= 10; ++y)
        for (int x = 0; x <= 10; ++x)
          grid.emplace_back(static_cast<float>(x * (truth.size.width - 1) / 10.0), static_cast<float>(y * (truth.size.height - 1) / 10.0));
      cv::Mat Kt(3, 3, CV_64F), Ke(3, 3, CV_64F);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
          Kt.at<double>(r, c) = truth.K(r, c);
          Ke.at<double>(r, c) = model.K(r, c);
        }
      cv::undistortPoints(grid, rays, Kt, truth.distortion);
      std::vector<cv::Point3f> object;
      for (const auto& r : rays) object.emplace_back(r.x, r.y, 1.0f);
      std::vector<cv::Point2f> by_estimate;
      cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), Ke, model.distortion, by_estimate);
      double worst = 0.0, sum2 = 0.0;
      for (std::size_t i = 0; i < grid.size(); ++i) {
        const double e = std::hypot(by_estimate[i].x - grid[i].x, by_estimate[i].y - grid[i].y);
        worst = std::max(worst, e);
        sum2 += e * e;
      }
      report["vs_truth"]["distortion"] = dd;
      report["vs_truth"]["projection_rms_px"] = std::sqrt(sum2 / static_cast<double>(grid.size()));
      report["vs_truth"]["projection_max_px"] = worst;
    } catch (const std::exception& e) {
      report["vs_truth"] = {{"file", truth_file.string()}, {"error", e.what()}};
    }
  }
  if (args.flag("--json")) {
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("calibrated from %ld of %ld images (%ld views dropped): RMS reprojection %.3f px\n",
                usable - dropped_views, images, dropped_views, model.rms_reprojection_px);
    std::printf("  fx %.2f fy %.2f cx %.2f cy %.2f\n", model.K(0, 0), model.K(1, 1), model.K(0, 2), model.K(1, 2));
    std::vector<const View*> worst;
    for (const View& v : views) worst.push_back(&v);
    std::sort(worst.begin(), worst.end(), [](const View* a, const View* b) { return a->rms_px > b->rms_px; });
    std::printf("  per view RMS px (worst first):");
    for (std::size_t i = 0; i < std::min<std::size_t>(5, worst.size()); ++i)
      std::printf(" %s %.3f%s", worst[i]->name.c_str(), worst[i]->rms_px, worst[i]->dropped ? " (dropped)" : "");
    std::printf("\n");
    if (report.contains("vs_truth") && report["vs_truth"].contains("fx_px")) {
      const auto& v = report["vs_truth"];
      std::printf("  against %s: fx %+.2f fy %+.2f cx %+.2f cy %+.2f px; k1 %+.4f k2 %+.4f p1 %+.5f p2 %+.5f k3 %+.4f;\n"
                  "  the same rays land %.3f px RMS, %.3f px at worst from where the true lens puts them\n",
                  truth_file.string().c_str(), v["fx_px"].get<double>(), v["fy_px"].get<double>(), v["cx_px"].get<double>(),
                  v["cy_px"].get<double>(), v["distortion"]["k1"].get<double>(), v["distortion"]["k2"].get<double>(),
                  v["distortion"]["p1"].get<double>(), v["distortion"]["p2"].get<double>(), v["distortion"]["k3"].get<double>(),
                  v["projection_rms_px"].get<double>(), v["projection_max_px"].get<double>());
    }
    if (write) std::printf("  written to %s%s\n", out.c_str(), accepted ? "" : " (--force: above --max-rms)");
  }
  if (!accepted) {
    std::fprintf(stderr,
                 "platehand calibrate camera: RMS reprojection %.3f px is above --max-rms %.3g px: %s (is --board the "
                 "printed board: columns x rows, square and marker mm, dictionary?)\n",
                 model.rms_reprojection_px, max_rms, write ? "written anyway (--force)" : "nothing written");
    return args.flag("--force") ? kExitOk : kExitFailure;
  }
  return kExitOk;
}

}  // namespace platehand::tools
