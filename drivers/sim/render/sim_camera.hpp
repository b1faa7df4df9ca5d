#pragma once
// Simulated wrist camera: renders real 8-bit images of the simulated cell (instrument
// boxes, fiducials from the OpenCV dictionary, calibration boards) through a pinhole +
// distortion model, with a lighting gradient, blur, noise, optional glare and occlusion,
// all seeded. The detector then runs on pixels exactly as on hardware. Non-RT.
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/sim/world/box_contact.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "geometry/marker/camera_model.hpp"
#include "geometry/se3.hpp"

namespace platehand::drivers::sim_camera {

// A flat textured rectangle; texture row 0 is the +y edge, column 0 the -x edge
// (so an aruco marker bitmap lands in OpenCV's marker frame).
struct TexturedPlane {
  geometry::Pose T_world_plane = geometry::Pose::Identity();  // centre, z = face normal
  cv::Size2d size_m{0.04, 0.04};
  cv::Mat texture;  // 8-bit grey, sampled nearest (cells stay crisp; pixels are supersampled)
};

struct SimCameraParams {
  geometry::marker::CameraModel camera = default_camera();
  double noise_sigma = 2.0;            // grey levels
  double defocus_sigma_px = 0.6;
  double motion_blur_max_px = 1.5;     // random length per frame, random direction
  double lighting_gradient = 0.25;     // +-fraction across the image
  bool glare = false;
  bool occlusion = false;
  int supersample = 4;                 // per axis, near textured planes
  double background = 95.0;
  double box_grey = 150.0;
  static geometry::marker::CameraModel default_camera();  // 640x480, 600 px focal, mild barrel
  // webcam: the frame's blur, noise and motion come from `effects` and the scene (its depth,
  // the camera's speed, the lighting), not from defocus_sigma_px, noise_sigma and
  // motion_blur_max_px above.
  bool webcam = false;
  drivers::sim::SimCameraEffects effects;
};

// The renderer's parameters for a world's camera: its real lens, and its profile's webcam.
SimCameraParams camera_params_for(const drivers::sim::SimWorldParams& world);

class SimCameraRenderer {
 public:
  SimCameraRenderer(const SimCameraParams& params, std::uint64_t seed);

  // camera_velocity_world: the camera's speed during the exposure (the webcam's motion
  // blur and rolling shutter).
  void render(const geometry::Pose& T_world_cam, const std::vector<TexturedPlane>& planes,
              const std::vector<drivers::sim::OrientedBox>& boxes, cv::Mat& out_gray,
              const Eigen::Vector3d& camera_velocity_world = Eigen::Vector3d::Zero());

  const SimCameraParams& params() const noexcept { return params_; }
  SimCameraParams& params() noexcept { return params_; }

 private:
  cv::Vec3d ray(double u, double v) const;  // normalised camera ray at pixel coordinates
  void degrade_like_a_webcam(const geometry::Pose& T_world_cam, const std::vector<TexturedPlane>& planes,
                             const Eigen::Vector3d& camera_velocity_world, cv::Mat& img);
  double shade(const cv::Vec3d& origin, const cv::Vec3d& direction, const std::vector<TexturedPlane>& planes,
               const std::vector<drivers::sim::OrientedBox>& boxes) const;
  SimCameraParams params_;
  std::mt19937_64 rng_;
  cv::Mat ray_map_;  // CV_32FC2: undistorted normalised coordinates of each pixel centre
};

// Marker bitmap with a two-cell white quiet zone, one texel per cell; its plane is
// (bits + 6) / (bits + 2) times the marker's black-square size. An STag library
// ("stag_hd21") draws that marker from its geometry, with its 0.125-side quiet zone.
// Throws std::invalid_argument for an unknown dictionary or id.
TexturedPlane make_marker_plane(const std::string& dictionary, int id, double marker_size_m,
                                const geometry::Pose& T_world_marker);

}  // namespace platehand::drivers::sim_camera
