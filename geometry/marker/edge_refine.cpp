#include "geometry/marker/edge_refine.hpp"

#include <cmath>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace platehand::geometry::marker {

namespace {
double sample(const cv::Mat& f, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= f.cols || y0 + 1 >= f.rows) return std::nan("");
  const double ax = x - x0, ay = y - y0;
  const float* r0 = f.ptr<float>(y0);
  const float* r1 = f.ptr<float>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) + ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}
}  // namespace

bool refine_corners_by_edges(const cv::Mat& gray, const CameraModel& camera, std::array<cv::Point2d, 4>& corners,
                             const EdgeRefineOptions& o) {
  // Work on a smoothed float patch around the marker only.
  cv::Rect box = cv::boundingRect(std::vector<cv::Point2f>(corners.begin(), corners.end()));
  const int pad = static_cast<int>(std::ceil(o.search_px + 3 * o.smoothing_sigma_px + 3));
  box = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) & cv::Rect(0, 0, gray.cols, gray.rows);
  if (box.width < 8 || box.height < 8) return false;
  cv::Mat patch;
  gray(box).convertTo(patch, CV_32F);
  if (o.smoothing_sigma_px > 0) cv::GaussianBlur(patch, patch, cv::Size(0, 0), o.smoothing_sigma_px);

  std::array<cv::Vec3d, 4> lines;  // a x + b y + c = 0 in normalised coordinates
  for (int k = 0; k < 4; ++k) {
    const cv::Point2d a = corners[static_cast<std::size_t>(k)], b = corners[static_cast<std::size_t>((k + 1) % 4)];
    const cv::Point2d d = b - a;
    const double length = std::hypot(d.x, d.y);
    if (length < 6) return false;
    const cv::Point2d t = d / length, n(-t.y, t.x);
    std::vector<cv::Point2d> pts;
    const int samples = static_cast<int>(length);
    for (int i = 0; i <= samples; ++i) {
      const double s = o.corner_margin + (1 - 2 * o.corner_margin) * i / std::max(samples, 1);
      const cv::Point2d p = a + d * s - cv::Point2d(box.x, box.y);
      // Intensity profile across the edge at quarter-pixel steps; the edge is where it
      // crosses half-way between the dark and the bright level (unbiased for a symmetric
      // blur, unlike a gradient peak on an interpolated image).
      const int steps = static_cast<int>(o.search_px * 4);
      std::array<double, 64> profile{};
      if (2 * steps + 1 > static_cast<int>(profile.size())) return false;
      bool valid = true;
      for (int j = -steps; j <= steps; ++j) {
        const cv::Point2d q = p + n * (j * 0.25);
        profile[static_cast<std::size_t>(j + steps)] = sample(patch, q.x, q.y);
        if (std::isnan(profile[static_cast<std::size_t>(j + steps)])) valid = false;
      }
      if (!valid) continue;
      const int quarter = std::max(2, steps / 2);
      double lo = 0, hi = 0;
      for (int j = 0; j < quarter; ++j) {
        lo += profile[static_cast<std::size_t>(j)];
        hi += profile[static_cast<std::size_t>(2 * steps - j)];
      }
      lo /= quarter;
      hi /= quarter;
      if (std::abs(hi - lo) < 20.0) continue;
      const double mid = 0.5 * (lo + hi);
      // The crossing closest to the predicted edge.
      double best_offset = 1e9;
      for (int j = 0; j < 2 * steps; ++j) {
        const double a0 = profile[static_cast<std::size_t>(j)] - mid, a1 = profile[static_cast<std::size_t>(j + 1)] - mid;
        if ((a0 <= 0 && a1 > 0) || (a0 >= 0 && a1 < 0)) {
          const double offset = (j - steps + a0 / (a0 - a1)) * 0.25;
          if (std::abs(offset) < std::abs(best_offset)) best_offset = offset;
        }
      }
      if (best_offset > 1e8) continue;
      pts.push_back(p + n * best_offset + cv::Point2d(box.x, box.y));
    }
    if (static_cast<int>(pts.size()) < o.min_points_per_edge) return false;
    std::vector<cv::Point2d> und;
    cv::undistortPoints(pts, und, camera.K, camera.distortion, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));
    cv::Vec4d line;
    cv::fitLine(und, line, cv::DIST_L2, 0, 1e-9, 1e-9);
    // (vx, vy, x0, y0) -> normal form
    lines[static_cast<std::size_t>(k)] = cv::Vec3d(-line[1], line[0], line[1] * line[2] - line[0] * line[3]);
  }
  std::array<cv::Point3d, 4> normalised;
  for (int k = 0; k < 4; ++k) {
    const cv::Vec3d x = lines[static_cast<std::size_t>((k + 3) % 4)].cross(lines[static_cast<std::size_t>(k)]);
    if (std::abs(x[2]) < 1e-12) return false;
    normalised[static_cast<std::size_t>(k)] = cv::Point3d(x[0] / x[2], x[1] / x[2], 1.0);
  }
  std::vector<cv::Point2d> projected;
  cv::projectPoints(std::vector<cv::Point3d>(normalised.begin(), normalised.end()), cv::Vec3d(0, 0, 0),
                    cv::Vec3d(0, 0, 0), camera.K, camera.distortion, projected);
  for (int k = 0; k < 4; ++k) {
    // A refined corner far from the detector's is a failed fit, not a better corner. The
    // polygon fit can cut an acute corner by several pixels, so "far" scales with the side.
    const double side = std::min(cv::norm(corners[static_cast<std::size_t>(k)] - corners[static_cast<std::size_t>((k + 1) % 4)]),
                                 cv::norm(corners[static_cast<std::size_t>(k)] - corners[static_cast<std::size_t>((k + 3) % 4)]));
    if (cv::norm(projected[static_cast<std::size_t>(k)] - corners[static_cast<std::size_t>(k)]) > std::max(2.0, 0.12 * side))
      return false;
  }
  for (int k = 0; k < 4; ++k) corners[static_cast<std::size_t>(k)] = projected[static_cast<std::size_t>(k)];
  return true;
}

}  // namespace platehand::geometry::marker
