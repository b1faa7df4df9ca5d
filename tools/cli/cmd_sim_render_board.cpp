// platehand sim render-board: rendered ChArUco views with their true intrinsics.
#include <cstdio>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <iostream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/aruco/charuco.hpp>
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

constexpr const char* kRenderBoardHelp =
    "usage: platehand sim render-board --out DIR [--board charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT] [--views N] [--seed S]\n"
    "                                  [--json]\n"
    "  Renders N views of a ChArUco board with the simulated camera (DIR/board_NNN.png) and writes the true\n"
    "  intrinsics to DIR/truth.yaml, so camera calibration can be tested end to end, and every marker's true\n"
    "  corners in every view to DIR/corners_truth.json ({frame: {id: [[x, y] x 4]}}, pixels, aruco order),\n"
    "  so a corner refinement can be judged against the truth, not only by its reprojection.\n"
    "  Defaults: --board charuco:7x5:30:22:apriltag_36h11, --views 20, --seed 1.\n";
}  // namespace

int cmd_sim_render_board(const Argv& argv) {
  if (wants_help(argv, kRenderBoardHelp)) return kExitOk;
  const Args args(argv, {"--json"}, {"--out", "--board", "--views", "--seed"});
  const std::string out = args.required_text("--out");
  const BoardSpec spec = parse_board(args.text("--board", "charuco:7x5:30:22:apriltag_36h11"));
  const long views = args.integer("--views", 20, 1, 500);
  const std::uint64_t seed = args.seed("--seed", 1);
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec || !std::filesystem::is_directory(out)) throw UsageError("--out " + out + ": cannot create the folder (" + ec.message() + ")");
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
  // The markers' true corners on the plane. The board is drawn on whole texels, so every
  // marker edge lies on a texel boundary: the corners the detector finds on the crisp
  // texture, rounded to the nearest boundary, are exact (texel (i, j) covers [i, i+1)).
  std::map<int, std::array<Eigen::Vector3d, 4>> plane_corners;
  {
    std::vector<std::vector<cv::Point2f>> found;
    std::vector<int> ids;
    auto p = cv::aruco::DetectorParameters::create();
    p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
    cv::aruco::detectMarkers(board_img, marker::dictionary_by_name(spec.dictionary), found, ids, p);
    for (std::size_t m = 0; m < ids.size(); ++m)
      for (std::size_t k = 0; k < 4; ++k) {
        const double u = std::round(found[m][k].x + 0.5) + ppsq / 2, v = std::round(found[m][k].y + 0.5) + ppsq / 2;
        plane_corners[ids[m]][k] = Eigen::Vector3d((u / texture.cols - 0.5) * plane.size_m.width,
                                                   (0.5 - v / texture.rows) * plane.size_m.height, 0.0);
      }
  }
  nlohmann::json corners_truth = nlohmann::json::object();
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
    const Pose T_world_cam = geometry::make_pose(R, eye);
    renderer.render(T_world_cam, {plane}, {}, img);
    char name[64];
    std::snprintf(name, sizeof name, "board_%03ld.png", v);
    cv::imwrite((std::filesystem::path(out) / name).string(), img);
    nlohmann::json view = nlohmann::json::object();
    for (const auto& [id, pts] : plane_corners) {
      std::vector<cv::Point3d> in_cam;
      bool in_front = true;
      for (const Eigen::Vector3d& q : pts) {
        const Eigen::Vector3d c = T_world_cam.inverse() * (plane.T_world_plane * q);
        in_front = in_front && c.z() > 0.0;
        in_cam.emplace_back(c.x(), c.y(), c.z());
      }
      if (!in_front) continue;
      std::vector<cv::Point2d> px;
      cv::projectPoints(in_cam, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), params.camera.K, params.camera.distortion, px);
      nlohmann::json c = nlohmann::json::array();
      for (const auto& q : px) c.push_back({q.x, q.y});
      view[std::to_string(id)] = c;
    }
    corners_truth[name] = view;
  }
  {
    std::ofstream f(std::filesystem::path(out) / "corners_truth.json");
    if (!f) throw UsageError("--out " + out + ": cannot write corners_truth.json");
    f << corners_truth.dump() << "\n";
  }
  marker::save_camera_model((std::filesystem::path(out) / "truth.yaml").string(), params.camera);
  if (args.flag("--json")) {
    const nlohmann::json report = {{"views", views}, {"out", out}, {"truth", (std::filesystem::path(out) / "truth.yaml").string()},
                                   {"board", args.text("--board", "charuco:7x5:30:22:apriltag_36h11")}, {"seed", seed}};
    std::cout << report.dump(2) << std::endl;
  } else {
    std::printf("rendered %ld board views into %s (true intrinsics in truth.yaml)\n", views, out.c_str());
  }
  return kExitOk;
}

}  // namespace platehand::tools
