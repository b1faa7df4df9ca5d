#include "geometry/marker/camera_model.hpp"

#include <stdexcept>

namespace platehand::geometry::marker {

CameraModel CameraModel::from_intrinsics(const hal::CameraIntrinsics& in) {
  CameraModel m;
  m.K = cv::Matx33d(in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
  m.distortion = cv::Mat(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) m.distortion.at<double>(0, i) = in.distortion[static_cast<std::size_t>(i)];
  m.size = cv::Size(in.width_px, in.height_px);
  return m;
}

hal::CameraIntrinsics CameraModel::to_intrinsics() const {
  hal::CameraIntrinsics in;
  in.fx = K(0, 0);
  in.fy = K(1, 1);
  in.cx = K(0, 2);
  in.cy = K(1, 2);
  in.width_px = size.width;
  in.height_px = size.height;
  const cv::Mat d = distortion.reshape(1, 1);
  for (int i = 0; i < 5 && i < d.cols; ++i) in.distortion[static_cast<std::size_t>(i)] = d.at<double>(0, i);
  return in;
}

CameraModel load_camera_model(const std::string& path) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) throw std::runtime_error(path + ": cannot open camera calibration file");
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": not a readable OpenCV FileStorage file (" + e.err + ")");
  }
  CameraModel m;
  cv::Mat K, d;
  fs["camera_matrix"] >> K;
  fs["distortion_coefficients"] >> d;
  if (K.empty() || K.rows != 3 || K.cols != 3) throw std::runtime_error(path + ": camera_matrix: missing or not 3x3");
  if (d.empty() || d.total() < 4) throw std::runtime_error(path + ": distortion_coefficients: missing or too short");
  K.convertTo(K, CV_64F);
  d.convertTo(d, CV_64F);
  m.K = cv::Matx33d(K);
  m.distortion = cv::Mat::zeros(1, 5, CV_64F);
  for (int i = 0; i < static_cast<int>(std::min<std::size_t>(5, d.total())); ++i)
    m.distortion.at<double>(0, i) = d.reshape(1, 1).at<double>(0, i);
  int w = 0, h = 0;
  fs["image_width"] >> w;
  fs["image_height"] >> h;
  if (w <= 0 || h <= 0) throw std::runtime_error(path + ": image_width/image_height: missing or not positive");
  m.size = cv::Size(w, h);
  if (!fs["avg_reprojection_error"].empty()) fs["avg_reprojection_error"] >> m.rms_reprojection_px;
  if (!(m.K(0, 0) > 0) || !(m.K(1, 1) > 0)) throw std::runtime_error(path + ": camera_matrix: focal lengths must be positive");
  return m;
}

void save_camera_model(const std::string& path, const CameraModel& m) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw std::runtime_error(path + ": cannot write");
  fs << "image_width" << m.size.width << "image_height" << m.size.height;
  fs << "camera_matrix" << cv::Mat(m.K) << "distortion_coefficients" << m.distortion;
  if (m.rms_reprojection_px >= 0) fs << "avg_reprojection_error" << m.rms_reprojection_px;
}

}  // namespace platehand::geometry::marker
