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

EdgeRefineResult refine_corners_by_edges(const cv::Mat& gray, const CameraModel& camera,
                                         std::array<cv::Point2d, 4>& corners, const EdgeRefineOptions& o) {
  EdgeRefineResult result;
  // Work on a smoothed float patch around the marker only.
  cv::Rect box = cv::boundingRect(std::vector<cv::Point2f>(corners.begin(), corners.end()));
  const int pad = static_cast<int>(std::ceil(o.search_px + 3 * o.smoothing_sigma_px + 3));
  box = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) & cv::Rect(0, 0, gray.cols, gray.rows);
  if (box.width < 8 || box.height < 8) return result;
  cv::Mat patch;
  gray(box).convertTo(patch, CV_32F);
  if (o.smoothing_sigma_px > 0) cv::GaussianBlur(patch, patch, cv::Size(0, 0), o.smoothing_sigma_px);

  // Which way is the marker's inside? The side normal below turns left of each side; for
  // corners in clockwise image order (positive shoelace area, y down) that is inward.
  double twice_area = 0.0;
  for (int k = 0; k < 4; ++k) {
    const cv::Point2d& a = corners[static_cast<std::size_t>(k)];
    const cv::Point2d& b = corners[static_cast<std::size_t>((k + 1) % 4)];
    twice_area += a.x * b.y - b.x * a.y;
  }
  const double inward = twice_area >= 0.0 ? 1.0 : -1.0;
  std::array<cv::Vec3d, 4> lines;  // a x + b y + c = 0 in normalised coordinates
  std::array<bool, 4> line_ok{};
  const double px_per_unit = 0.5 * (camera.K(0, 0) + camera.K(1, 1));
  for (int k = 0; k < 4; ++k) {
    const cv::Point2d a = corners[static_cast<std::size_t>(k)], b = corners[static_cast<std::size_t>((k + 1) % 4)];
    const cv::Point2d d = b - a;
    const double length = std::hypot(d.x, d.y);
    if (length < 6) continue;
    const cv::Point2d t = d / length, n = inward * cv::Point2d(-t.y, t.x);  // n points into the marker
    const double search_px =
        o.cells_per_side > 0 ? std::max(o.min_search_px, std::min(o.search_px, o.max_search_cells * length / o.cells_per_side))
                             : o.search_px;
    std::vector<cv::Point2d> pts;
    const int samples = static_cast<int>(length);
    for (int i = 0; i <= samples; ++i) {
      const double s = o.corner_margin + (1 - 2 * o.corner_margin) * i / std::max(samples, 1);
      const cv::Point2d p = a + d * s - cv::Point2d(box.x, box.y);
      // Intensity profile across the edge at quarter-pixel steps; the edge is where it
      // crosses half-way between the dark and the bright level (unbiased for a symmetric
      // blur, unlike a gradient peak on an interpolated image).
      const int steps = static_cast<int>(search_px * 4);
      std::array<double, 64> profile{};
      if (2 * steps + 1 > static_cast<int>(profile.size())) return result;
      bool valid = true;
      for (int j = -steps; j <= steps; ++j) {
        const cv::Point2d q = p + n * (j * 0.25);
        profile[static_cast<std::size_t>(j + steps)] = sample(patch, q.x, q.y);
        if (std::isnan(profile[static_cast<std::size_t>(j + steps)])) valid = false;
      }
      if (!valid) continue;
      const int quarter = std::max(2, steps / 2);
      double outside = 0, inside = 0;
      for (int j = 0; j < quarter; ++j) {
        outside += profile[static_cast<std::size_t>(j)];
        inside += profile[static_cast<std::size_t>(2 * steps - j)];
      }
      outside /= quarter;
      inside /= quarter;
      // The marker's border is dark inside a bright margin. The opposite step in the window
      // is another edge (on a ChArUco board, the margin's edge against the chessboard square
      // a few pixels out), and snapping to it moves the whole side.
      if (outside - inside < 20.0) continue;
      const double mid = 0.5 * (outside + inside);
      // The bright-to-dark crossing closest to the predicted edge.
      double best_offset = 1e9;
      for (int j = 0; j < 2 * steps; ++j) {
        const double a0 = profile[static_cast<std::size_t>(j)] - mid, a1 = profile[static_cast<std::size_t>(j + 1)] - mid;
        if (a0 >= 0 && a1 < 0) {
          const double offset = (j - steps + a0 / (a0 - a1)) * 0.25;
          if (std::abs(offset) < std::abs(best_offset)) best_offset = offset;
        }
      }
      if (best_offset > 1e8) continue;
      pts.push_back(p + n * best_offset + cv::Point2d(box.x, box.y));
    }
    if (static_cast<int>(pts.size()) < o.min_points_per_edge) continue;
    std::vector<cv::Point2d> und;
    cv::undistortPoints(pts, und, camera.K, camera.distortion, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));
    cv::Vec4d line;
    cv::fitLine(und, line, cv::DIST_L2, 0, 1e-9, 1e-9);
    // (vx, vy, x0, y0) -> normal form
    const cv::Vec3d l(-line[1], line[0], line[1] * line[2] - line[0] * line[3]);
    double sum_sq = 0.0;
    for (const cv::Point2d& q : und) {
      const double dist_px = (l[0] * q.x + l[1] * q.y + l[2]) * px_per_unit;
      sum_sq += dist_px * dist_px;
    }
    lines[static_cast<std::size_t>(k)] = l;
    line_ok[static_cast<std::size_t>(k)] = std::sqrt(sum_sq / static_cast<double>(und.size())) <= o.max_line_rms_px;
    if (line_ok[static_cast<std::size_t>(k)]) result.side_points[static_cast<std::size_t>(k)] = std::move(und);
  }
  // Corner k lies on sides k-1 and k. Only a corner whose two sides both fitted moves.
  std::array<cv::Point2d, 4> refined = corners;
  for (int k = 0; k < 4; ++k) {
    const auto before = static_cast<std::size_t>((k + 3) % 4), after = static_cast<std::size_t>(k);
    if (!line_ok[before] || !line_ok[after]) continue;
    const cv::Vec3d x = lines[before].cross(lines[after]);
    if (std::abs(x[2]) < 1e-12) continue;
    std::vector<cv::Point2d> projected;
    cv::projectPoints(std::vector<cv::Point3d>{cv::Point3d(x[0] / x[2], x[1] / x[2], 1.0)}, cv::Vec3d(0, 0, 0),
                      cv::Vec3d(0, 0, 0), camera.K, camera.distortion, projected);
    // A refined corner far from the detector's is a failed fit, not a better corner. The
    // polygon fit can cut an acute corner by several pixels, so "far" scales with the side.
    const double side = std::min(cv::norm(corners[static_cast<std::size_t>(k)] - corners[static_cast<std::size_t>((k + 1) % 4)]),
                                 cv::norm(corners[static_cast<std::size_t>(k)] - corners[static_cast<std::size_t>((k + 3) % 4)]));
    if (cv::norm(projected[0] - corners[static_cast<std::size_t>(k)]) > std::max(2.0, 0.12 * side)) continue;
    refined[static_cast<std::size_t>(k)] = projected[0];
    result.refined[static_cast<std::size_t>(k)] = true;
  }
  corners = refined;
  return result;
}

}  // namespace platehand::geometry::marker
