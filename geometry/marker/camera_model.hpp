#pragma once
// Pinhole + distortion camera model in OpenCV form, and its FileStorage YAML (the format
// OpenCV's own calibration tools write). Non-RT.
#include <string>

#include <opencv2/core.hpp>

#include "hal/camera.hpp"

namespace platehand::geometry::marker {

struct CameraModel {
  cv::Matx33d K = cv::Matx33d::eye();
  cv::Mat distortion = cv::Mat::zeros(1, 5, CV_64F);  // k1 k2 p1 p2 k3
  cv::Size size{640, 480};
  double rms_reprojection_px = -1.0;                   // from calibration, if known

  static CameraModel from_intrinsics(const hal::CameraIntrinsics& in);
  hal::CameraIntrinsics to_intrinsics() const;
};

// Throws std::runtime_error naming the file and the missing/bad node.
CameraModel load_camera_model(const std::string& path);
void save_camera_model(const std::string& path, const CameraModel& model);

}  // namespace platehand::geometry::marker
