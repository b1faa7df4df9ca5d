#include "geometry/marker/stag_detector.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Dense>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "geometry/marker/marker_detector.hpp"

namespace platehand::geometry::marker::stag {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Bilinear sample of an 8-bit or float image; NaN outside.
double sample(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= img.cols || y0 + 1 >= img.rows) return std::nan("");
  const double ax = x - x0, ay = y - y0;
  auto at = [&](int r, int c) -> double {
    return img.type() == CV_32F ? img.at<float>(r, c) : static_cast<double>(img.at<std::uint8_t>(r, c));
  };
  return (1 - ay) * ((1 - ax) * at(y0, x0) + ax * at(y0, x0 + 1)) + ay * ((1 - ax) * at(y0 + 1, x0) + ax * at(y0 + 1, x0 + 1));
}

cv::Matx33d square_to_image(const std::array<cv::Point2d, 4>& corners) {
  const std::vector<cv::Point2f> src = {{0.f, 0.f}, {1.f, 0.f}, {1.f, 1.f}, {0.f, 1.f}};
  std::vector<cv::Point2f> dst;
  for (const auto& c : corners) dst.emplace_back(static_cast<float>(c.x), static_cast<float>(c.y));
  return cv::Matx33d(cv::getPerspectiveTransform(src, dst));
}

cv::Point2d map(const cv::Matx33d& H, double u, double v) {
  const cv::Vec3d p = H * cv::Vec3d(u, v, 1.0);
  return {p[0] / p[2], p[1] / p[2]};
}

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
    if (disc_edge_points(gray_full, cand.corners, book.code(cand.id), o).empty()) continue;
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

std::vector<cv::Point2d> disc_edge_points(const cv::Mat& gray, const std::array<cv::Point2d, 4>& corners, Codeword code,
                                          const StagOptions& o) {
  std::vector<cv::Point2d> points;
  struct Edge {
    double phi, cu, cv, rho, px_per_rho, curvature_radius_px, sigma2_px;
  };
  std::vector<Edge> edges;
  const cv::Matx33d H = square_to_image(corners);
  const double side_px = 0.25 * (cv::norm(corners[0] - corners[1]) + cv::norm(corners[1] - corners[2]) +
                                 cv::norm(corners[2] - corners[3]) + cv::norm(corners[3] - corners[0]));
  // A smoothed float patch around the disc (its edge and a margin).
  cv::Rect box = cv::boundingRect(std::vector<cv::Point2f>(corners.begin(), corners.end()));
  const int margin = std::max(4, static_cast<int>(std::ceil(0.15 * side_px)));  // the quiet zone is 0.125 of the side
  box = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) & cv::Rect(0, 0, gray.cols, gray.rows);
  if (box.width < 8 || box.height < 8) return points;
  cv::Mat patch;
  gray(box).convertTo(patch, CV_32F);
  constexpr double kSmoothingPx = 0.5;
  cv::GaussianBlur(patch, patch, cv::Size(0, 0), kSmoothingPx);
  auto at = [&](double u, double v) {
    const cv::Point2d q = map(H, u, v);
    return sample(patch, q.x - box.x, q.y - box.y);
  };
  // The edge is where the profile crosses half-way between the print's black and white.
  // Not the profile's ends: the white ring inside the edge is only 0.05 of the side wide
  // and a dot's blur darkens it (that moved the edge outward by up to 0.14 px on a 48 px
  // marker). Not one level for the whole marker either: the light falls off across it,
  // and a level that is off on one side moves the disc's image as a whole. Each level is
  // a plane over the square's frame, fitted to wide flat regions: white to the quiet zone
  // all round, black to the square's corners and the black between the disc and the
  // square's sides.
  auto fit_plane = [&](const std::vector<SquarePoint>& where, Eigen::Vector3d& plane) {
    Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
    int n = 0;
    for (const SquarePoint& p : where) {
      const double v = at(p.u, p.v);
      if (std::isnan(v)) continue;
      const Eigen::Vector3d row(1.0, p.u - 0.5, p.v - 0.5);
      AtA += row * row.transpose();
      Atb += row * v;
      ++n;
    }
    if (n < static_cast<int>(where.size()) * 3 / 4) return false;
    plane = AtA.ldlt().solve(Atb);
    return plane.allFinite();
  };
  // Many samples, about a pixel apart: the levels' noise moves every edge point at once
  // (a level 0.2 grey off read as 0.04 mm of distance at 0.45 m). Each at least three
  // pixels from any edge, where the blur of the next region reaches no more (a white read
  // 1 % dark moved the disc's edge out by 0.01 px).
  std::vector<SquarePoint> white_points, black_points;
  const double keep_off = 3.0 / side_px;  // three pixels, in sides
  const int per_side = std::clamp(static_cast<int>(side_px), 8, 160);
  const int depths = kQuietZone > 4 * keep_off ? 2 : 1;
  for (int k = 0; k < per_side; ++k) {
    const double t = (k + 0.5) / per_side;
    if (t < keep_off || t > 1 - keep_off) continue;
    for (int d = 0; d < depths; ++d) {
      const double depth = depths == 1 ? 0.5 : (d == 0 ? 0.35 : 0.65);
      const double out = -depth * kQuietZone, far = 1 + depth * kQuietZone;
      white_points.insert(white_points.end(), {{t, out}, {t, far}, {out, t}, {far, t}});
    }
  }
  const int grid = std::clamp(static_cast<int>(side_px / 2), 10, 80);
  for (int r = 0; r < grid; ++r)
    for (int c = 0; c < grid; ++c) {
      const SquarePoint p{(c + 0.5) / grid, (r + 0.5) / grid};
      const double from_centre = std::hypot(p.u - 0.5, p.v - 0.5);
      const double from_side = std::min(std::min(p.u, 1 - p.u), std::min(p.v, 1 - p.v));
      if (from_centre > kDiscRadius + keep_off && from_side > keep_off) black_points.push_back(p);
    }
  Eigen::Vector3d white_plane, black_plane;
  if (!fit_plane(white_points, white_plane) || !fit_plane(black_points, black_plane)) return points;
  auto level = [](const Eigen::Vector3d& plane, double u, double v) { return plane[0] + plane[1] * (u - 0.5) + plane[2] * (v - 0.5); };
  // The search runs across the edge from the plain white ring (0.35 to 0.4) into the black
  // square (at least 0.1 of the side wide there).
  constexpr double kIn = kDiscRadius - 0.04, kOut = kDiscRadius + 0.06;
  const int angles = std::clamp(static_cast<int>(2 * kPi * kDiscRadius * side_px), 24, o.disc_edge_points);
  int tried = 0;
  for (int a = 0; a < angles; ++a) {
    const double phi = 2 * kPi * (a + 0.5) / angles;
    const double cu = std::cos(phi), cv_ = -std::sin(phi);
    // A black dot near this edge point? (Three blur widths, with about 1.2 px of blur.)
    const double clear = 3.0 * 1.2 / side_px;
    bool dot_near = false;
    for (int i = 0; i < kBits && !dot_near; ++i) {
      if (!((code >> i) & 1U)) continue;
      const SquarePoint& c = bit_centres()[static_cast<std::size_t>(i)];
      dot_near = std::hypot(0.5 + kDiscRadius * cu - c.u, 0.5 + kDiscRadius * cv_ - c.v) - kDotRadius < clear;
    }
    if (dot_near) continue;
    const cv::Point2d p_in = map(H, 0.5 + kIn * cu, 0.5 + kIn * cv_), p_out = map(H, 0.5 + kOut * cu, 0.5 + kOut * cv_);
    ++tried;
    const double length = cv::norm(p_out - p_in);
    const int steps = std::clamp(static_cast<int>(length * 4), 8, 400);
    std::vector<double> profile(static_cast<std::size_t>(steps + 1));
    std::vector<double> rho(profile.size());
    bool valid = true;
    for (int j = 0; j <= steps; ++j) {
      const double r = kIn + (kOut - kIn) * j / steps;
      const cv::Point2d q = map(H, 0.5 + r * cu, 0.5 + r * cv_);
      rho[static_cast<std::size_t>(j)] = r;
      profile[static_cast<std::size_t>(j)] = sample(patch, q.x - box.x, q.y - box.y);
      if (std::isnan(profile[static_cast<std::size_t>(j)])) valid = false;
    }
    if (!valid) continue;
    const double eu = 0.5 + kDiscRadius * cu, ev = 0.5 + kDiscRadius * cv_;
    const double white = level(white_plane, eu, ev), black = level(black_plane, eu, ev);
    if (white - black < o.min_contrast) continue;
    const double mid = 0.5 * (white + black);
    // The white-to-black crossing closest to the disc's predicted edge.
    double best_rho = -1, best_gap = 1e9;
    int best_j = -1;
    for (int j = 0; j < steps; ++j) {
      const double v0 = profile[static_cast<std::size_t>(j)], v1 = profile[static_cast<std::size_t>(j + 1)];
      if (!(v0 >= mid && v1 < mid)) continue;
      const double f = (v0 - mid) / (v0 - v1);
      const double r = rho[static_cast<std::size_t>(j)] + f * (rho[static_cast<std::size_t>(j + 1)] - rho[static_cast<std::size_t>(j)]);
      if (std::abs(r - kDiscRadius) < best_gap) {
        best_gap = std::abs(r - kDiscRadius);
        best_rho = r;
        best_j = j;
      }
    }
    if (best_rho < 0) continue;
    // A blurred disc's half-level contour lies sigma^2 / (2 rho_c) inside its edge, rho_c
    // the edge's radius of curvature: 0.03 px on a 48 px marker, which reads as the marker
    // 0.8 mm further away. Each edge's sigma comes from its steepest slope (a blurred step
    // of contrast C has C / (sigma sqrt(2 pi))); the correction is applied below from a fit
    // over all the edges, since motion blur makes sigma depend on the direction.
    const double px_per_rho = length / (kOut - kIn);
    const int j0 = std::max(0, best_j - 2), j1 = std::min(steps, best_j + 3);
    const double slope_px = (profile[static_cast<std::size_t>(j0)] - profile[static_cast<std::size_t>(j1)]) /
                            ((rho[static_cast<std::size_t>(j1)] - rho[static_cast<std::size_t>(j0)]) * px_per_rho);
    // Curvature: the circle through three nearby points of the disc's image.
    constexpr double kDelta = 0.05;
    const cv::Point2d p0 = map(H, 0.5 + kDiscRadius * std::cos(phi - kDelta), 0.5 - kDiscRadius * std::sin(phi - kDelta));
    const cv::Point2d p1 = map(H, 0.5 + kDiscRadius * cu, 0.5 + kDiscRadius * cv_);
    const cv::Point2d p2 = map(H, 0.5 + kDiscRadius * std::cos(phi + kDelta), 0.5 - kDiscRadius * std::sin(phi + kDelta));
    const double cross = std::abs((p1 - p0).cross(p2 - p0));
    const double curvature_radius_px = cross > 1e-12 ? cv::norm(p1 - p0) * cv::norm(p2 - p1) * cv::norm(p2 - p0) / (2 * cross) : 0.0;
    Edge e;
    e.phi = phi;
    e.cu = cu;
    e.cv = cv_;
    e.rho = best_rho;
    e.px_per_rho = px_per_rho;
    e.curvature_radius_px = curvature_radius_px;
    e.sigma2_px = slope_px > 0 ? std::pow((white - black) / (slope_px * std::sqrt(2 * kPi)), 2) : -1.0;
    edges.push_back(e);
  }
  if (tried == 0 || static_cast<double>(edges.size()) < o.min_disc_edge_fraction * tried) return points;
  // sigma^2(phi) = a + b cos 2 phi + c sin 2 phi, along the normal at phi: defocus in
  // every direction, motion blur along one; fitted by least squares over the edges, so one
  // noisy slope moves nothing.
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  int fitted = 0;
  for (const Edge& e : edges) {
    if (e.sigma2_px <= 0 || e.sigma2_px > 16) continue;
    const Eigen::Vector3d row(1.0, std::cos(2 * e.phi), std::sin(2 * e.phi));
    AtA += row * row.transpose();
    Atb += row * e.sigma2_px;
    ++fitted;
  }
  const Eigen::Vector3d model = fitted >= 6 ? Eigen::Vector3d(AtA.ldlt().solve(Atb)) : Eigen::Vector3d::Zero();
  for (const Edge& e : edges) {
    double rho_edge = e.rho;
    // The contour moves with the blur along the edge's tangent (across the normal: phi
    // plus a quarter turn); under motion blur that differs from the blur along the normal
    // that the slope measured.
    const double sigma2 = std::clamp(model[0] - model[1] * std::cos(2 * e.phi) - model[2] * std::sin(2 * e.phi), 0.0, 16.0);
    if (e.curvature_radius_px > 1) rho_edge += sigma2 / (2 * e.curvature_radius_px) / e.px_per_rho;
    points.push_back(map(H, 0.5 + rho_edge * e.cu, 0.5 + rho_edge * e.cv));
  }
  return points;
}

namespace {
// Residuals of a marker pose x = (rvec, tvec): the four corners' reprojection (pixels) and,
// for each disc edge point, its distance in pixels from the disc's image along the line it
// was found on: the edge point's ray meets the marker's plane at q, and the circle's point
// on the same radius through q is projected back. Pixels, because the image's noise is
// the same in every direction while the plane's foreshortens. Eigen's Levenberg-Marquardt
// minimises their squares.
struct DiscFit {
  using Scalar = double;
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };

  const CameraModel* camera = nullptr;
  std::vector<cv::Point3d> corner_object;
  std::array<cv::Point2d, 4> corners{};
  std::vector<cv::Point2d> rays;  // undistorted normalised coordinates of the edge points used
  std::vector<cv::Point2d> pixels;  // the same edge points, as found
  double radius_m = 0.0;
  // A corner is two fitted sides' intersection, each side tens of edge points: it counts
  // as a quarter of the disc's points together, not as one point each.
  double corner_weight = 1.0;

  int inputs() const { return 6; }
  std::array<std::vector<cv::Point2d>, 4> sides;  // the square's edge points per side (normalised)
  double focal_px = 0.0;
  int side_count() const { return static_cast<int>(sides[0].size() + sides[1].size() + sides[2].size() + sides[3].size()); }
  int values() const { return 8 + static_cast<int>(rays.size()) + side_count(); }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    const cv::Vec3d rvec(x[0], x[1], x[2]), tvec(x[3], x[4], x[5]);
    std::vector<cv::Point2d> projected;
    cv::projectPoints(corner_object, rvec, tvec, camera->K, camera->distortion, projected);
    for (std::size_t k = 0; k < 4; ++k) {
      f[static_cast<Eigen::Index>(2 * k)] = corner_weight * (projected[k].x - corners[k].x);
      f[static_cast<Eigen::Index>(2 * k + 1)] = corner_weight * (projected[k].y - corners[k].y);
    }
    cv::Matx33d R;
    cv::Rodrigues(rvec, R);
    const cv::Matx33d Rt = R.t();
    const cv::Vec3d origin = -(Rt * tvec);  // the camera in the marker's frame
    std::vector<cv::Point3d> on_circle(rays.size());
    std::vector<double> sign(rays.size(), 0.0);
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const cv::Vec3d d = Rt * cv::Vec3d(rays[i].x, rays[i].y, 1.0);
      const double s = std::abs(d[2]) > 1e-9 ? -origin[2] / d[2] : 0.0;
      const cv::Vec3d q = origin + s * d;
      const double r = std::hypot(q[0], q[1]);
      if (s <= 0 || r < 1e-9) continue;
      on_circle[i] = cv::Point3d(radius_m * q[0] / r, radius_m * q[1] / r, 0.0);
      sign[i] = r >= radius_m ? 1.0 : -1.0;
    }
    std::vector<cv::Point2d> circle_px;
    cv::projectPoints(on_circle, rvec, tvec, camera->K, camera->distortion, circle_px);
    for (std::size_t i = 0; i < rays.size(); ++i)
      f[static_cast<Eigen::Index>(8 + i)] = sign[i] != 0.0 ? sign[i] * cv::norm(pixels[i] - circle_px[i]) : 1e3;
    // Each side point's distance from its side's line (a line stays one in the undistorted
    // image), in pixels.
    Eigen::Index at = 8 + static_cast<Eigen::Index>(rays.size());
    std::array<cv::Vec3d, 4> corner_cam;
    for (std::size_t k = 0; k < 4; ++k) {
      const cv::Vec3d X(corner_object[k].x, corner_object[k].y, corner_object[k].z);
      corner_cam[k] = R * X + tvec;
    }
    for (std::size_t k = 0; k < 4; ++k) {
      if (sides[k].empty()) continue;
      const cv::Vec3d a = corner_cam[k] / corner_cam[k][2], b = corner_cam[(k + 1) % 4] / corner_cam[(k + 1) % 4][2];
      cv::Vec3d line = a.cross(b);
      line /= std::hypot(line[0], line[1]);
      for (const cv::Point2d& p : sides[k]) f[at++] = (line[0] * p.x + line[1] * p.y + line[2]) * focal_px;
    }
    return 0;
  }
};

Eigen::VectorXd minimise(const DiscFit& fit, Eigen::VectorXd x) {
  Eigen::NumericalDiff<DiscFit> numeric(fit);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<DiscFit>> lm(numeric);
  lm.parameters.maxfev = 400;
  lm.parameters.xtol = 1e-10;
  lm.parameters.ftol = 1e-10;
  (void)lm.minimize(x);
  return x;
}
}  // namespace

DiscRefineResult refine_pose_with_disc(const CameraModel& camera, double size_m, const std::array<cv::Point2d, 4>& corners,
                                       const std::vector<cv::Point2d>& edge_points, cv::Mat& rvec, cv::Mat& tvec,
                                       const std::array<std::vector<cv::Point2d>, 4>& side_points) {
  DiscRefineResult result;
  if (edge_points.size() < 8) return result;
  std::vector<cv::Point2d> normalised;
  cv::undistortPoints(edge_points, normalised, camera.K, camera.distortion);
  DiscFit fit;
  fit.camera = &camera;
  fit.corner_object = marker_object_points(size_m);
  fit.corners = corners;
  fit.rays = normalised;
  fit.pixels = edge_points;
  fit.sides = side_points;
  fit.focal_px = 0.5 * (camera.K(0, 0) + camera.K(1, 1));
  // With the sides' own points in the fit the corners add little; without, they stand for them.
  fit.corner_weight = fit.side_count() > 0 ? 1.0 : std::sqrt(std::max(1.0, static_cast<double>(edge_points.size()) / 16.0));
  fit.radius_m = kDiscRadius * size_m;
  Eigen::VectorXd x(6);
  for (int k = 0; k < 3; ++k) {
    x[k] = rvec.at<double>(k);
    x[3 + k] = tvec.at<double>(k);
  }
  x = minimise(fit, x);
  // Robust: refit without the edge points far off the first fit (a glint, a dot's edge).
  Eigen::VectorXd f(fit.values());
  fit(x, f);
  std::vector<double> abs_res;
  for (std::size_t i = 0; i < normalised.size(); ++i) abs_res.push_back(std::abs(f[static_cast<Eigen::Index>(8 + i)]));
  std::vector<double> sorted = abs_res;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double limit = std::max(0.3, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
  fit.rays.clear();
  fit.pixels.clear();
  for (std::size_t i = 0; i < normalised.size(); ++i)
    if (abs_res[i] <= limit) {
      fit.rays.push_back(normalised[i]);
      fit.pixels.push_back(edge_points[i]);
    }
  if (fit.rays.size() < 8) return result;
  if (fit.rays.size() < normalised.size()) x = minimise(fit, x);
  f.resize(fit.values());
  fit(x, f);
  if (!f.allFinite()) return result;
  double disc2 = 0;
  for (Eigen::Index i = 8; i < f.size(); ++i) disc2 += f[i] * f[i];
  result.refined = true;
  result.edge_points = static_cast<int>(fit.rays.size());
  result.disc_rms_px = std::sqrt(disc2 / static_cast<double>(fit.rays.size()));
  result.total_rms_px = std::sqrt(f.squaredNorm() / static_cast<double>(f.size() / 1));
  for (int k = 0; k < 3; ++k) {
    rvec.at<double>(k) = x[k];
    tvec.at<double>(k) = x[3 + k];
  }
  return result;
}

}  // namespace platehand::geometry::marker::stag
