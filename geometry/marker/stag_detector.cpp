#include "geometry/marker/stag_detector.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "geometry/marker/stag_image.hpp"

namespace platehand::geometry::marker::stag {

namespace {

using detail::map;
using detail::sample;
using detail::square_to_image;

// Otsu's threshold over a handful of samples: the split of the sorted values with the
// largest between-class variance, half-way between its two neighbours.
double otsu(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const double n = static_cast<double>(values.size());
  const double total = std::accumulate(values.begin(), values.end(), 0.0);
  double best = -1, threshold = 0.5 * (values.front() + values.back()), below = 0;
  for (std::size_t k = 1; k < values.size(); ++k) {
    below += values[k - 1];
    const double w0 = static_cast<double>(k) / n, w1 = 1 - w0;
    const double m0 = below / static_cast<double>(k), m1 = (total - below) / (n - static_cast<double>(k));
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      threshold = 0.5 * (values[k - 1] + values[k]);
    }
  }
  return threshold;
}

double twice_signed_area(const std::array<cv::Point2d, 4>& q) {
  double a = 0;
  for (std::size_t k = 0; k < 4; ++k) a += q[k].x * q[(k + 1) % 4].y - q[(k + 1) % 4].x * q[k].y;
  return a;
}

struct Read {
  bool ok = false;
  Codeword code = 0;
};

// Samples the 48 bits and the 24 known points through the square's homography.
Read read_code(const cv::Mat& gray, const std::array<cv::Point2d, 4>& corners, const StagOptions& o) {
  const cv::Matx33d H = square_to_image(corners);
  std::vector<double> bits, black, white;
  for (const auto& p : bit_centres()) bits.push_back(sample(gray, map(H, p.u, p.v).x, map(H, p.u, p.v).y));
  for (const auto& p : known_black()) black.push_back(sample(gray, map(H, p.u, p.v).x, map(H, p.u, p.v).y));
  for (const auto& p : known_white()) white.push_back(sample(gray, map(H, p.u, p.v).x, map(H, p.u, p.v).y));
  std::vector<double> all = bits;
  all.insert(all.end(), black.begin(), black.end());
  all.insert(all.end(), white.begin(), white.end());
  for (const double v : all)
    if (std::isnan(v)) return {};
  const double mean_black = std::accumulate(black.begin(), black.end(), 0.0) / 12.0;
  const double mean_white = std::accumulate(white.begin(), white.end(), 0.0) / 12.0;
  if (mean_white - mean_black < o.min_contrast) return {};
  const double t = otsu(all);
  int errors_black = 0, errors_white = 0;
  for (const double v : black) errors_black += v >= t;
  for (const double v : white) errors_white += v < t;
  if (errors_black > o.max_known_point_errors || errors_white > o.max_known_point_errors) return {};
  Read r;
  r.ok = true;
  for (int i = 0; i < kBits; ++i)
    if (bits[static_cast<std::size_t>(i)] < t) r.code |= Codeword{1} << i;  // dark reads as 1
  return r;
}

std::vector<std::array<cv::Point2d, 4>> find_quads(const cv::Mat& gray, const StagOptions& o) {
  std::vector<std::array<cv::Point2d, 4>> quads;
  cv::Mat binary;
  for (const int window : {7, 15, 31}) {
    if (window >= std::min(gray.cols, gray.rows)) break;
    cv::adaptiveThreshold(gray, binary, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV, window, 7);
    std::vector<std::vector<cv::Point>> contours;
    std::vector<cv::Vec4i> hierarchy;
    // Outer boundaries only: the band inside a dark square's edge has an inner boundary
    // that is a smaller square too.
    cv::findContours(binary, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
    for (std::size_t i = 0; i < contours.size(); ++i) {
      if (hierarchy[i][3] >= 0) continue;
      const auto& c = contours[i];
      if (static_cast<int>(c.size()) < 4 * o.min_side_px) continue;
      std::vector<cv::Point> poly;
      cv::approxPolyDP(c, poly, 0.04 * static_cast<double>(c.size()), true);
      if (poly.size() != 4 || !cv::isContourConvex(poly)) continue;
      std::array<cv::Point2d, 4> q;
      bool at_border = false;
      double min_side = 1e9;
      for (std::size_t k = 0; k < 4; ++k) {
        q[k] = cv::Point2d(poly[k].x, poly[k].y);
        if (poly[k].x < 2 || poly[k].y < 2 || poly[k].x > gray.cols - 3 || poly[k].y > gray.rows - 3) at_border = true;
      }
      for (std::size_t k = 0; k < 4; ++k) min_side = std::min(min_side, cv::norm(q[k] - q[(k + 1) % 4]));
      if (at_border || min_side < o.min_side_px) continue;
      if (twice_signed_area(q) < 0) std::swap(q[1], q[3]);  // clockwise as seen (y down)
      quads.push_back(q);
    }
  }
  return quads;
}
}  // namespace

std::vector<StagCandidate> find_stag(const cv::Mat& gray_full, const CameraModel& camera, const Codebook& book,
                                     const StagOptions& o, const cv::Rect& roi_in) {
  const cv::Rect full(0, 0, gray_full.cols, gray_full.rows);
  const cv::Rect roi = roi_in.area() > 0 ? (roi_in & full) : full;
  std::vector<StagCandidate> found;
  std::vector<double> areas;
  if (roi.width < 2 * o.min_side_px || roi.height < 2 * o.min_side_px) return found;
  for (std::array<cv::Point2d, 4> q : find_quads(gray_full(roi), o)) {
    for (auto& c : q) c += cv::Point2d(roi.x, roi.y);
    if (o.edge_fit_corners) {
      EdgeRefineOptions edge = o.edge;
      edge.cells_per_side = 10;  // the border is 0.1 of the side wide at its narrowest
      // Twice: the second pass samples each side from corners already near the true ones
      // (the contour's are up to two pixels off, and the windows next to the corners with them).
      for (int pass = 0; pass < 2; ++pass) (void)refine_corners_by_edges(gray_full, camera, q, edge);
    }
    const Read r = read_code(gray_full, q, o);
    if (!r.ok) continue;
    const auto m = book.match(r.code);
    if (!m) continue;
    // The code read from corner 0 is the codeword turned m->quarters: corner 0 is the
    // marker's corner number `quarters` (top-left 0, clockwise).
    StagCandidate cand;
    cand.id = m->id;
    cand.bits_corrected = m->distance;
    for (int k = 0; k < 4; ++k) cand.corners[static_cast<std::size_t>(k)] = q[static_cast<std::size_t>((k - m->quarters + 4) % 4)];
    // A disc must be there: the white disc's edge is what makes this an STag.
    cand.edges = stag_edge_points(gray_full, cand.corners, book.code(cand.id), o, o.fit_dots);
    if (cand.edges.disc.empty()) continue;
    const double area = 0.5 * std::abs(twice_signed_area(cand.corners));
    // One per id: the largest (a quad found at two window sizes is the same marker).
    bool replaced = false;
    for (std::size_t k = 0; k < found.size(); ++k)
      if (found[k].id == cand.id) {
        if (area > areas[k]) {
          found[k] = cand;
          areas[k] = area;
        }
        replaced = true;
      }
    if (!replaced) {
      found.push_back(cand);
      areas.push_back(area);
    }
  }
  return found;
}

}  // namespace platehand::geometry::marker::stag
