#pragma once
// Image arithmetic the STag reader's parts share: bilinear samples and the square's
// homography. Internal to geometry/marker (the detector, its edge points). Non-RT.
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace platehand::geometry::marker::stag::detail {

// Bilinear sample of an 8-bit or float image; NaN outside.
inline double sample(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= img.cols || y0 + 1 >= img.rows) return std::nan("");
  const double ax = x - x0, ay = y - y0;
  auto at = [&](int r, int c) -> double {
    return img.type() == CV_32F ? img.at<float>(r, c) : static_cast<double>(img.at<std::uint8_t>(r, c));
  };
  return (1 - ay) * ((1 - ax) * at(y0, x0) + ax * at(y0, x0 + 1)) + ay * ((1 - ax) * at(y0 + 1, x0) + ax * at(y0 + 1, x0 + 1));
}

// The square's frame ((0, 0) top-left, (1, 1) bottom-right) to the image.
inline cv::Matx33d square_to_image(const std::array<cv::Point2d, 4>& corners) {
  const std::vector<cv::Point2f> src = {{0.f, 0.f}, {1.f, 0.f}, {1.f, 1.f}, {0.f, 1.f}};
  std::vector<cv::Point2f> dst;
  for (const auto& c : corners) dst.emplace_back(static_cast<float>(c.x), static_cast<float>(c.y));
  return cv::Matx33d(cv::getPerspectiveTransform(src, dst));
}

inline cv::Point2d map(const cv::Matx33d& H, double u, double v) {
  const cv::Vec3d p = H * cv::Vec3d(u, v, 1.0);
  return {p[0] / p[2], p[1] / p[2]};
}

}  // namespace platehand::geometry::marker::stag::detail
