#include "drivers/sim/render/sim_camera.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "geometry/marker/dictionary_names.hpp"
#include "geometry/marker/marker_detector.hpp"
#include "geometry/marker/stag.hpp"

namespace platehand::drivers::sim_camera {

geometry::marker::CameraModel SimCameraParams::default_camera() {
  geometry::marker::CameraModel m;
  m.K = cv::Matx33d(600, 0, 319.5, 0, 600, 239.5, 0, 0, 1);
  m.distortion = (cv::Mat_<double>(1, 5) << -0.08, 0.05, 0.0005, -0.0004, 0.0);
  m.size = cv::Size(640, 480);
  return m;
}

SimCameraParams camera_params_for(const drivers::sim::SimWorldParams& world) {
  SimCameraParams p;
  p.camera = geometry::marker::CameraModel::from_intrinsics(world.camera);
  p.webcam = world.profile == drivers::sim::SimProfile::kStudy;
  p.effects = world.camera_effects;
  return p;
}

SimCameraRenderer::SimCameraRenderer(const SimCameraParams& params, std::uint64_t seed)
    : params_(params), rng_(seed * 0x2545F4914F6CDD1DULL + 11) {
  const cv::Size size = params_.camera.size;
  std::vector<cv::Point2f> pixels;
  pixels.reserve(static_cast<std::size_t>(size.area()));
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u) pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
  std::vector<cv::Point2f> undistorted;
  cv::undistortPoints(pixels, undistorted, params_.camera.K, params_.camera.distortion, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-12));  // 5 default iterations are not enough at the edges
  ray_map_ = cv::Mat(size, CV_32FC2);
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u) {
      const cv::Point2f& p = undistorted[static_cast<std::size_t>(v * size.width + u)];
      ray_map_.at<cv::Vec2f>(v, u) = cv::Vec2f(p.x, p.y);
    }
}

cv::Vec3d SimCameraRenderer::ray(double u, double v) const {
  // Bilinear in the smooth undistortion map: exact enough for sub-pixel samples.
  const int w = ray_map_.cols, h = ray_map_.rows;
  u = std::clamp(u, 0.0, w - 1.001);
  v = std::clamp(v, 0.0, h - 1.001);
  const int u0 = static_cast<int>(u), v0 = static_cast<int>(v);
  const double a = u - u0, b = v - v0;
  const cv::Vec2f p00 = ray_map_.at<cv::Vec2f>(v0, u0), p01 = ray_map_.at<cv::Vec2f>(v0, u0 + 1);
  const cv::Vec2f p10 = ray_map_.at<cv::Vec2f>(v0 + 1, u0), p11 = ray_map_.at<cv::Vec2f>(v0 + 1, u0 + 1);
  const double x = (1 - b) * ((1 - a) * p00[0] + a * p01[0]) + b * ((1 - a) * p10[0] + a * p11[0]);
  const double y = (1 - b) * ((1 - a) * p00[1] + a * p01[1]) + b * ((1 - a) * p10[1] + a * p11[1]);
  return cv::Vec3d(x, y, 1.0);
}

namespace {
Eigen::Vector3d to_eigen(const cv::Vec3d& v) { return {v[0], v[1], v[2]}; }

// Motion blur by `smear` pixels: a line segment through the kernel's middle texel,
// splatted bilinearly at many points, so the blur smears symmetrically and moves no edge.
void smear_along(cv::Mat& img, const cv::Point2d& smear) {
  const int k = 2 * static_cast<int>(std::ceil(std::hypot(smear.x, smear.y))) + 1;
  cv::Mat kernel = cv::Mat::zeros(k, k, CV_32F);
  const cv::Point2d c((k - 1) / 2.0, (k - 1) / 2.0);
  for (int i = 0; i <= 64; ++i) {
    const cv::Point2d q = c + smear * (i / 64.0 - 0.5);
    const int x0 = static_cast<int>(std::floor(q.x)), y0 = static_cast<int>(std::floor(q.y));
    const double fx = q.x - x0, fy = q.y - y0;
    kernel.at<float>(y0, x0) += static_cast<float>((1 - fx) * (1 - fy));
    kernel.at<float>(y0, x0 + 1) += static_cast<float>(fx * (1 - fy));
    kernel.at<float>(y0 + 1, x0) += static_cast<float>((1 - fx) * fy);
    kernel.at<float>(y0 + 1, x0 + 1) += static_cast<float>(fx * fy);
  }
  kernel /= cv::sum(kernel)[0];
  cv::filter2D(img, img, -1, kernel);
}

// Ray vs oriented box (slab method): distance along the ray and the hit face's normal.
bool hit_box(const drivers::sim::OrientedBox& b, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double& t_hit,
             Eigen::Vector3d& normal_world) {
  const Eigen::Matrix3d R = b.T_world_box.linear();
  const Eigen::Vector3d ol = R.transpose() * (o - b.T_world_box.translation()), dl = R.transpose() * d;
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  int axis = -1;
  double sign = 1.0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dl[k]) < 1e-12) {
      if (std::abs(ol[k]) > b.half_extents_m[k]) return false;
      continue;
    }
    double ta = (-b.half_extents_m[k] - ol[k]) / dl[k], tb = (b.half_extents_m[k] - ol[k]) / dl[k];
    double s = -1.0;
    if (ta > tb) {
      std::swap(ta, tb);
      s = 1.0;
    }
    if (ta > t0) {
      t0 = ta;
      axis = k;
      sign = s;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // origin inside the box
  t_hit = t0;
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  n[axis] = sign;
  normal_world = R * n;
  return true;
}
}  // namespace

double SimCameraRenderer::shade(const cv::Vec3d& origin_cv, const cv::Vec3d& direction_cv,
                                const std::vector<TexturedPlane>& planes,
                                const std::vector<drivers::sim::OrientedBox>& boxes) const {
  const Eigen::Vector3d o = to_eigen(origin_cv), d = to_eigen(direction_cv);
  double best_t = std::numeric_limits<double>::infinity();
  double value = params_.background;
  for (const auto& b : boxes) {
    double t;
    Eigen::Vector3d n;
    if (hit_box(b, o, d, t, n) && t < best_t) {
      best_t = t;
      // Matte faces, lit from above and slightly from the front.
      value = params_.box_grey * (0.6 + 0.4 * std::max(0.0, n.dot(Eigen::Vector3d(0.3, 0.0, 0.95).normalized())));
    }
  }
  for (const auto& p : planes) {
    const Eigen::Vector3d n = p.T_world_plane.linear().col(2);
    const double denom = n.dot(d);
    if (std::abs(denom) < 1e-12) continue;
    const double t = n.dot(p.T_world_plane.translation() - o) / denom;
    if (t <= 0 || t >= best_t + 1e-6) continue;
    const Eigen::Vector3d local = p.T_world_plane.inverse() * (o + t * d);
    const double fx = local.x() / p.size_m.width + 0.5, fy = 0.5 - local.y() / p.size_m.height;
    if (fx < 0 || fx >= 1 || fy < 0 || fy >= 1) continue;
    const int col = std::min(static_cast<int>(fx * p.texture.cols), p.texture.cols - 1);
    const int row = std::min(static_cast<int>(fy * p.texture.rows), p.texture.rows - 1);
    best_t = t;
    value = p.texture.at<std::uint8_t>(row, col);
  }
  return value;
}

void SimCameraRenderer::render(const geometry::Pose& T_world_cam, const std::vector<TexturedPlane>& planes,
                               const std::vector<drivers::sim::OrientedBox>& boxes, cv::Mat& out,
                               const Eigen::Vector3d& camera_velocity_world) {
  const cv::Size size = params_.camera.size;
  cv::Mat img(size, CV_32F);
  const Eigen::Matrix3d R = T_world_cam.linear();
  const Eigen::Vector3d t = T_world_cam.translation();
  auto world_dir = [&](const cv::Vec3d& r) {
    const Eigen::Vector3d w = R * Eigen::Vector3d(r[0], r[1], r[2]);
    return cv::Vec3d(w.x(), w.y(), w.z());
  };
  // Supersample only where textured planes project (their edges are what gets measured).
  cv::Mat dense = cv::Mat::zeros(size, CV_8U);
  for (const auto& p : planes) {
    std::vector<cv::Point3d> corners;
    for (double sx : {-0.5, 0.5})
      for (double sy : {-0.5, 0.5}) {
        const Eigen::Vector3d w = p.T_world_plane * Eigen::Vector3d(sx * p.size_m.width, sy * p.size_m.height, 0);
        const Eigen::Vector3d c = T_world_cam.inverse() * w;
        if (c.z() <= 1e-3) continue;
        corners.emplace_back(c.x(), c.y(), c.z());
      }
    if (corners.size() < 4) {
      dense.setTo(1);
      continue;
    }
    std::vector<cv::Point2d> px;
    cv::projectPoints(corners, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), params_.camera.K, params_.camera.distortion, px);
    std::vector<cv::Point> ipx;
    for (const auto& q : px) ipx.emplace_back(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
    cv::Rect r = cv::boundingRect(ipx);
    r = cv::Rect(r.x - 3, r.y - 3, r.width + 6, r.height + 6) & cv::Rect(0, 0, size.width, size.height);
    if (r.area() > 0) dense(r).setTo(1);
  }
  const int ss = std::max(1, params_.supersample);
  const double row_s = params_.webcam ? params_.effects.row_readout_s : 0.0;
  for (int v = 0; v < size.height; ++v) {
    float* row = img.ptr<float>(v);
    // Rolling shutter: each row is read this much later than the middle one, from where the
    // camera has moved to by then.
    const Eigen::Vector3d shift = camera_velocity_world * (row_s * (v - 0.5 * size.height));
    const cv::Vec3d origin(t.x() + shift.x(), t.y() + shift.y(), t.z() + shift.z());
    const std::uint8_t* dense_row = dense.ptr<std::uint8_t>(v);
    for (int u = 0; u < size.width; ++u) {
      if (!dense_row[u]) {
        row[u] = static_cast<float>(shade(origin, world_dir(ray(u, v)), planes, boxes));
        continue;
      }
      double sum = 0;
      for (int j = 0; j < ss; ++j)
        for (int i = 0; i < ss; ++i)
          sum += shade(origin, world_dir(ray(u - 0.5 + (i + 0.5) / ss, v - 0.5 + (j + 0.5) / ss)), planes, boxes);
      row[u] = static_cast<float>(sum / (ss * ss));
    }
  }
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  if (params_.webcam) {
    degrade_like_a_webcam(T_world_cam, planes, camera_velocity_world, img);
    img.copyTo(out);
    return;
  }
  // Lighting gradient in a random direction.
  const double angle = 2 * geometry::kPi * u01(rng_);
  const double gx = std::cos(angle) * params_.lighting_gradient, gy = std::sin(angle) * params_.lighting_gradient;
  for (int v = 0; v < size.height; ++v) {
    float* row = img.ptr<float>(v);
    for (int x = 0; x < size.width; ++x)
      row[x] *= static_cast<float>(1.0 + gx * (2.0 * x / size.width - 1.0) + gy * (2.0 * v / size.height - 1.0));
  }
  if (params_.glare) {
    const cv::Point centre(static_cast<int>(u01(rng_) * size.width), static_cast<int>(u01(rng_) * size.height));
    cv::Mat blob = cv::Mat::zeros(size, CV_32F);
    cv::circle(blob, centre, 12 + static_cast<int>(u01(rng_) * 30), cv::Scalar(120), cv::FILLED);
    cv::GaussianBlur(blob, blob, cv::Size(0, 0), 15);
    img += blob;
  }
  if (params_.occlusion) {
    const int w = size.width / 5, h = size.height / 3;
    const cv::Rect r(static_cast<int>(u01(rng_) * (size.width - w)), static_cast<int>(u01(rng_) * (size.height - h)), w, h);
    img(r).setTo(40.0);
  }
  if (params_.defocus_sigma_px > 0) cv::GaussianBlur(img, img, cv::Size(0, 0), params_.defocus_sigma_px);
  const double length = params_.motion_blur_max_px * u01(rng_);
  if (length >= 0.5) {
    const double a = geometry::kPi * u01(rng_);
    smear_along(img, cv::Point2d(std::cos(a) * length, std::sin(a) * length));
  }
  if (params_.noise_sigma > 0) {
    cv::Mat noise(size, CV_32F);
    std::normal_distribution<float> n(0.0f, static_cast<float>(params_.noise_sigma));
    for (int v = 0; v < size.height; ++v) {
      float* row = noise.ptr<float>(v);
      for (int x = 0; x < size.width; ++x) row[x] = n(rng_);
    }
    img += noise;
  }
  img.convertTo(out, CV_8U);  // saturating
}

void SimCameraRenderer::degrade_like_a_webcam(const geometry::Pose& T_world_cam, const std::vector<TexturedPlane>& planes,
                                              const Eigen::Vector3d& v_world, cv::Mat& img) {
  const drivers::sim::SimCameraEffects& e = params_.effects;
  const cv::Size size = params_.camera.size;
  const double f = params_.camera.K(0, 0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  // The scene's depth: the first textured plane's centre (what the frame is of), else 0.5 m.
  double depth_m = 0.5;
  if (!planes.empty()) depth_m = std::max(0.05, (T_world_cam.inverse() * planes.front().T_world_plane.translation()).z());
  // Lab lighting: a gradient across the view and a level that changes frame to frame.
  const double angle = 2 * geometry::kPi * u01(rng_);
  const double gx = std::cos(angle) * params_.lighting_gradient, gy = std::sin(angle) * params_.lighting_gradient;
  const double level = std::clamp(1.0 + e.lighting_level_sigma * n01(rng_), 0.3, 2.0);
  for (int v = 0; v < size.height; ++v) {
    float* row = img.ptr<float>(v);
    for (int x = 0; x < size.width; ++x)
      row[x] *= static_cast<float>(level * (1.0 + gx * (2.0 * x / size.width - 1.0) + gy * (2.0 * v / size.height - 1.0)));
  }
  // Fixed focus: the blur circle of a point at depth_m, c = A f |1/z - 1/z_focus| pixels
  // across; a uniform disc of diameter c has sigma c / 4. Added to the lens's own softness.
  double sigma = e.lens_blur_sigma_px;
  if (e.focus_distance_m > 0.0) {
    const double c = e.aperture_m * f * std::abs(1.0 / depth_m - 1.0 / e.focus_distance_m);
    sigma = std::hypot(sigma, c / 4.0);
  }
  if (sigma > 0.05) cv::GaussianBlur(img, img, cv::Size(0, 0), sigma);
  // Motion blur: the scene's image moves by the camera's speed across the view for the
  // exposure (auto exposure lengthens it in dim light).
  const double exposure = e.exposure_s / level;
  const Eigen::Vector3d v_cam = T_world_cam.linear().transpose() * v_world;
  const cv::Point2d smear(f * v_cam.x() / depth_m * exposure, f * v_cam.y() / depth_m * exposure);
  const double length = std::hypot(smear.x, smear.y);
  if (length >= 0.3) smear_along(img, smear);
  // The sensor: photon (shot) noise on the light it got and read noise, then the auto
  // exposure's gain that brings the level back (and amplifies both).
  const double gain = 1.0 / level;
  for (int v = 0; v < size.height; ++v) {
    float* row = img.ptr<float>(v);
    for (int x = 0; x < size.width; ++x) {
      const double signal = std::max(0.0, static_cast<double>(row[x]));
      const double sd = std::sqrt(e.read_noise * e.read_noise + e.shot_noise_per_level * signal);
      row[x] = static_cast<float>(gain * (signal + sd * n01(rng_)));
    }
  }
  cv::Mat frame;
  img.convertTo(frame, CV_8U);  // saturating
  if (e.jpeg_quality > 0) {  // the camera's MJPEG stream
    std::vector<std::uint8_t> jpeg;
    cv::imencode(".jpg", frame, jpeg, {cv::IMWRITE_JPEG_QUALITY, e.jpeg_quality});
    frame = cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
  }
  img = frame;
}

namespace {
// An STag marker drawn from its geometry (geometry/marker/stag.hpp): the black square, the
// white disc, the code's dots, and the 0.125 S quiet zone, at kTexels texels across.
TexturedPlane make_stag_plane(const std::string& library, int id, double marker_size_m, const geometry::Pose& T_world_marker) {
  namespace stag = geometry::marker::stag;
  const stag::Codebook& book = stag::codebook(library);
  if (id < 0 || id >= book.size())
    throw std::invalid_argument(library + " has ids 0 to " + std::to_string(book.size() - 1) + ", not " + std::to_string(id));
  const stag::Codeword code = book.code(id);
  constexpr int kTexels = 800;
  constexpr double kSpan = 1.0 + 2 * stag::kQuietZone;  // printed width, in sides
  TexturedPlane p;
  p.texture = cv::Mat(kTexels, kTexels, CV_8U);
  for (int r = 0; r < kTexels; ++r) {
    std::uint8_t* row = p.texture.ptr<std::uint8_t>(r);
    for (int c = 0; c < kTexels; ++c) {
      const double u = (c + 0.5) / kTexels * kSpan - stag::kQuietZone, v = (r + 0.5) / kTexels * kSpan - stag::kQuietZone;
      row[c] = stag::is_black(code, u, v) ? 30 : 235;  // printed black is not 0
    }
  }
  p.size_m = cv::Size2d(marker_size_m * kSpan, marker_size_m * kSpan);
  p.T_world_plane = T_world_marker;
  return p;
}
}  // namespace

TexturedPlane make_marker_plane(const std::string& dictionary, int id, double marker_size_m,
                                const geometry::Pose& T_world_marker) {
  const std::string name = geometry::marker::canonical_dictionary_name(dictionary);
  if (geometry::marker::stag::is_stag(name)) return make_stag_plane(name, id, marker_size_m, T_world_marker);
  const int bits = geometry::marker::dictionary_marker_bits(dictionary);
  cv::Mat bitmap;
  cv::aruco::drawMarker(geometry::marker::dictionary_by_name(dictionary), id, bits + 2, bitmap, 1);
  TexturedPlane p;
  constexpr int kQuiet = 2;  // white margin in cells, as markers are usually printed
  p.texture = cv::Mat(bits + 2 + 2 * kQuiet, bits + 2 + 2 * kQuiet, CV_8U, cv::Scalar(235));
  cv::Mat inner = bitmap.clone();
  inner.setTo(30, bitmap < 128);   // printed black is not 0
  inner.setTo(235, bitmap >= 128);
  inner.copyTo(p.texture(cv::Rect(kQuiet, kQuiet, bits + 2, bits + 2)));
  const double cell = marker_size_m / (bits + 2);
  p.size_m = cv::Size2d(cell * p.texture.cols, cell * p.texture.rows);
  p.T_world_plane = T_world_marker;
  return p;
}

}  // namespace platehand::drivers::sim_camera
