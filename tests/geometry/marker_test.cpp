// Vision end to end on rendered pixels: render -> detect -> pose -> filter.
#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/opencv_camera/capture_thread.hpp"
#include "drivers/opencv_camera/frame_source.hpp"
#include "drivers/sim/render/sim_camera.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "geometry/pose_filter.hpp"

namespace platehand::geometry::marker {
namespace {

Pose look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll) {
  Eigen::Matrix3d R;
  R.col(2) = (target - eye).normalized();
  R.col(0) = R.col(2).unitOrthogonal();
  R.col(1) = R.col(2).cross(R.col(0));
  return make_pose(R * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix(), eye);
}

class MarkerPipeline : public ::testing::Test {
 protected:
  drivers::sim_camera::SimCameraParams params;
  MarkerDetector detector;
  const Pose T_world_marker = make_pose_rpy(0.01, -0.02, 0.0, 0, 0, 0.3);
  std::vector<drivers::sim_camera::TexturedPlane> planes{
      drivers::sim_camera::make_marker_plane("apriltag_36h11", 5, 0.04, T_world_marker)};
  const std::map<int, double> sizes{{5, 0.04}};
};

TEST_F(MarkerPipeline, PoseAtSeveralDistancesAndAnglesAfterFiltering) {
  drivers::sim_camera::SimCameraRenderer renderer(params, 3);
  for (double dist : {0.2, 0.35, 0.5})
    for (double angle_deg : {0.0, 25.0, 45.0}) {
      const double a = deg_to_rad(angle_deg);
      const Pose T_world_cam = look_at(Eigen::Vector3d(dist * std::sin(a), 0.0, dist * std::cos(a)) + T_world_marker.translation(),
                                       T_world_marker.translation(), 0.4);
      const Pose truth = T_world_cam.inverse() * T_world_marker;
      PoseFilter filter;
      cv::Mat img;
      for (int k = 0; k < 5; ++k) {
        renderer.render(T_world_cam, planes, {}, img);
        const auto obs = detector.detect(img, params.camera, sizes);
        ASSERT_EQ(obs.size(), 1u) << dist << " m, " << angle_deg << " deg";
        ASSERT_TRUE(obs[0].has_pose);
        EXPECT_LT(translation_error(obs[0].T_cam_marker, truth), 0.003) << dist << " m, " << angle_deg << " deg";
        filter.add(obs[0].T_cam_marker);
      }
      const PoseFilterResult r = filter.estimate();
      ASSERT_EQ(r.status, PoseFilterStatus::kOk);
      EXPECT_LT(translation_error(r.mean, truth), 0.0015) << dist << " m, " << angle_deg << " deg";
      EXPECT_LT(rad_to_deg(rotation_error_rad(r.mean, truth)), 1.0) << dist << " m, " << angle_deg << " deg";
    }
}

// The strongest edge in the frame over the marker's black-to-white contrast: 1 for a
// perfectly sharp edge, less the more the frame is blurred.
double edge_sharpness(const cv::Mat& gray) {
  cv::Mat f, gx, gy, mag;
  gray.convertTo(f, CV_32F);
  cv::Sobel(f, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(f, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  cv::magnitude(gx, gy, mag);
  double lo, hi, max_gradient;
  cv::minMaxLoc(f, &lo, &hi);
  cv::minMaxLoc(mag, nullptr, &max_gradient);
  return max_gradient / (hi - lo);
}

// The frame's gradient energy over the contrast squared: blur in any direction lowers it.
double gradient_energy(const cv::Mat& gray) {
  cv::Mat f, gx, gy;
  gray.convertTo(f, CV_32F);
  cv::Sobel(f, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(f, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  double lo, hi;
  cv::minMaxLoc(f, &lo, &hi);
  return (gx.dot(gx) + gy.dot(gy)) / ((hi - lo) * (hi - lo));
}

// The study profile's webcam: fixed focus (sharpest at its focus distance, softer nearer),
// motion blur from the camera's speed, and MJPEG frames the detector still reads.
TEST_F(MarkerPipeline, TheStudyWebcamBlursNearerThanItsFocusAndWhileMovingAndStaysReadable) {
  drivers::sim::SimWorldParams world;
  drivers::sim::apply_profile(drivers::sim::SimProfile::kStudy, world);
  drivers::sim_camera::SimCameraParams webcam = params;
  webcam.webcam = true;
  webcam.effects = world.camera_effects;
  drivers::sim_camera::SimCameraParams clean = webcam;  // no noise, light changes or JPEG: the blur alone
  clean.effects.read_noise = clean.effects.shot_noise_per_level = clean.effects.lighting_level_sigma = 0.0;
  clean.effects.jpeg_quality = 0;
  clean.lighting_gradient = 0.0;
  drivers::sim_camera::SimCameraRenderer renderer(clean, 1);
  const auto view = [&](double dist) {
    return look_at(T_world_marker.translation() + Eigen::Vector3d(0, 0, dist), T_world_marker.translation(), 0.4);
  };
  cv::Mat near_img, focus_img, moving_img;
  renderer.render(view(0.25), planes, {}, near_img);
  renderer.render(view(world.camera_effects.focus_distance_m), planes, {}, focus_img);
  renderer.render(view(0.25), planes, {}, moving_img, Eigen::Vector3d(0.05, 0.0, 0.0));  // 50 mm/s sideways
  EXPECT_GT(edge_sharpness(focus_img), 1.1 * edge_sharpness(near_img));
  EXPECT_LT(gradient_energy(moving_img), 0.9 * gradient_energy(near_img));
  // The whole webcam (noise, lighting, MJPEG) at a working distance: still a good pose.
  drivers::sim_camera::SimCameraRenderer full(webcam, 2);
  const Pose T_world_cam = view(0.30);
  const Pose truth = T_world_cam.inverse() * T_world_marker;
  cv::Mat img;
  full.render(T_world_cam, planes, {}, img);
  const auto obs = detector.detect(img, params.camera, sizes);
  ASSERT_EQ(obs.size(), 1u);
  ASSERT_TRUE(obs[0].has_pose);
  EXPECT_LT(translation_error(obs[0].T_cam_marker, truth), 0.003);
  cv::Mat again;
  full.render(T_world_cam, planes, {}, again);
  EXPECT_GT(cv::norm(img, again, cv::NORM_L1), 0.0);  // each frame its own noise and light
}

TEST_F(MarkerPipeline, NoMarkerWrongIdAndOcclusionNeverGiveAPose) {
  drivers::sim_camera::SimCameraRenderer renderer(params, 4);
  const Pose T_world_cam = look_at(T_world_marker.translation() + Eigen::Vector3d(0.05, 0.0, 0.3), T_world_marker.translation(), 0.1);
  cv::Mat img;
  renderer.render(T_world_cam, {}, {}, img);  // an empty scene
  EXPECT_TRUE(detector.detect(img, params.camera, sizes).empty());
  // Another instrument's marker: found as that id, never as ours.
  renderer.render(T_world_cam, {drivers::sim_camera::make_marker_plane("apriltag_36h11", 9, 0.04, T_world_marker)}, {}, img);
  for (const auto& o : detector.detect(img, params.camera, sizes)) {
    EXPECT_EQ(o.id, 9);
    EXPECT_FALSE(o.has_pose);  // no configured size for id 9
  }
  // A hand over half the marker: not found, or found with a sane pose; never garbage.
  renderer.render(T_world_cam, planes, {}, img);
  std::vector<cv::Point2d> px;
  const auto obs = detector.detect(img, params.camera, sizes);
  ASSERT_EQ(obs.size(), 1u);
  cv::Rect cover(static_cast<int>(obs[0].corners[0].x) - 5, static_cast<int>(obs[0].corners[0].y) - 5,
                 static_cast<int>(std::abs(obs[0].corners[2].x - obs[0].corners[0].x) / 2 + 10),
                 static_cast<int>(std::abs(obs[0].corners[2].y - obs[0].corners[0].y) + 10));
  cover &= cv::Rect(0, 0, img.cols, img.rows);
  img(cover).setTo(40);
  for (const auto& o : detector.detect(img, params.camera, sizes))
    if (o.has_pose) {
      EXPECT_LT(translation_error(o.T_cam_marker, T_world_cam.inverse() * T_world_marker), 0.01);
    }
}

TEST_F(MarkerPipeline, TrackingReFindsTheMarkerNearItsLastPlace) {
  drivers::sim_camera::SimCameraRenderer renderer(params, 5);
  const Pose T_world_cam = look_at(T_world_marker.translation() + Eigen::Vector3d(0.1, 0.05, 0.35), T_world_marker.translation(), 1.0);
  cv::Mat img;
  renderer.render(T_world_cam, planes, {}, img);
  const auto first = detector.detect(img, params.camera, sizes);
  ASSERT_EQ(first.size(), 1u);
  renderer.render(T_world_cam, planes, {}, img);
  const auto tracked = detector.track(img, params.camera, sizes, first);
  ASSERT_EQ(tracked.size(), 1u);
  EXPECT_LT(translation_error(tracked[0].T_cam_marker, first[0].T_cam_marker), 0.003);
  // Without the marker, tracking confirms nothing (the bits do not match).
  renderer.render(T_world_cam, {}, {}, img);
  EXPECT_TRUE(detector.track(img, params.camera, sizes, first).empty());
}

TEST_F(MarkerPipeline, EdgeFitBeatsPlainSubpixelCorners) {
  drivers::sim_camera::SimCameraRenderer renderer(params, 6);
  DetectorOptions plain_options;
  plain_options.refinement = CornerRefinement::kSubpix;
  const MarkerDetector plain(plain_options);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  double ours = 0, theirs = 0;
  int n = 0;
  for (int k = 0; k < 20; ++k) {
    const Pose T_world_cam = look_at(T_world_marker.translation() + Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.3),
                                     T_world_marker.translation(), u(rng));
    cv::Mat img;
    renderer.render(T_world_cam, planes, {}, img);
    const Pose T = T_world_cam.inverse() * T_world_marker;
    std::vector<cv::Point3d> pts;
    for (const auto& p : marker_object_points(0.04)) {
      const Eigen::Vector3d q = T * Eigen::Vector3d(p.x, p.y, p.z);
      pts.emplace_back(q.x(), q.y(), q.z());
    }
    std::vector<cv::Point2d> truth;
    cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), params.camera.K, params.camera.distortion, truth);
    const auto a = detector.detect(img, params.camera, sizes), b = plain.detect(img, params.camera, sizes);
    if (a.size() != 1 || b.size() != 1) continue;
    for (int c = 0; c < 4; ++c) {
      ours += cv::norm(a[0].corners[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]);
      theirs += cv::norm(b[0].corners[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]);
    }
    ++n;
  }
  ASSERT_GT(n, 15);
  EXPECT_LT(ours / (4 * n), 0.1);
  EXPECT_LT(ours, theirs);
}

TEST(FrameSources, ImageFolderCaptureThreadCountsDrops) {
  const std::string dir = ::testing::TempDir() + "/platehand_frames";
  std::filesystem::create_directories(dir);
  for (int i = 0; i < 30; ++i) cv::imwrite(dir + "/f" + std::to_string(100 + i) + ".png", cv::Mat(48, 64, CV_8U, cv::Scalar(i)));
  drivers::opencv_camera::ImageFolderCamera source(dir);
  ASSERT_EQ(source.configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(source.activate(), hal::CallbackReturn::kSuccess);
  drivers::opencv_camera::CaptureThread capture(source);
  while (!capture.finished()) std::this_thread::sleep_for(std::chrono::milliseconds(1));  // a worker far behind
  // Every frame was either queued or dropped and counted.
  EXPECT_EQ(capture.captured() + capture.dropped(), 30u);
  EXPECT_GT(capture.dropped(), 0u);
  const std::uint64_t queued = capture.captured(), dropped = capture.dropped();
  drivers::opencv_camera::CapturedFrame f;
  ASSERT_TRUE(capture.pop(f));
  // The worker gets the newest queued frame; the older queued ones count as dropped.
  EXPECT_EQ(f.grey.at<std::uint8_t>(0, 0), static_cast<std::uint8_t>(queued - 1));
  EXPECT_EQ(capture.dropped(), dropped + queued - 1);
  EXPECT_FALSE(capture.pop(f));
}

TEST(FrameSources, ClearErrorsForMissingSources) {
  drivers::opencv_camera::ImageFolderCamera none("/nonexistent/frames");
  EXPECT_EQ(none.configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(none.error().find("does not exist"), std::string::npos);
  drivers::opencv_camera::VideoCaptureCamera cam({"/dev/video99", 640, 480, 30, true});
  EXPECT_EQ(cam.configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(cam.error().find("/dev/video99"), std::string::npos);
  EXPECT_THROW(drivers::opencv_camera::make_frame_source("usb0"), std::invalid_argument);
}

}  // namespace
}  // namespace platehand::geometry::marker
