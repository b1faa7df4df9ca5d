#pragma once
// Fiducial detection (OpenCV 4.6 contrib aruco, AprilTag 36h11 by default; STag through
// stag_detector.hpp) and marker
// pose (solvePnP IPPE_SQUARE, both solutions kept, disambiguated by reprojection-error
// ratio and by a prior pose). Non-RT: runs in the vision worker.
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>

#include "geometry/marker/camera_model.hpp"
#include "geometry/marker/edge_refine.hpp"
#include "geometry/marker/stag_detector.hpp"
#include "geometry/se3.hpp"

namespace platehand::geometry::marker {

enum class CornerRefinement { kNone, kSubpix, kContour, kAprilTag, kEdgeFit };
CornerRefinement parse_corner_refinement(const std::string& name);  // throws std::invalid_argument
const char* to_string(CornerRefinement refinement) noexcept;

// "apriltag_36h11" (default), "apriltag_25h9", "apriltag_16h5", "apriltag_36h10",
// "aruco_4x4_50", "aruco_5x5_100", "aruco_6x6_250", "aruco_original". Throws on others
// (the STag libraries too: they are no OpenCV dictionary).
cv::Ptr<cv::aruco::Dictionary> dictionary_by_name(const std::string& name);
int dictionary_marker_bits(const std::string& name);

struct DetectorOptions {
  std::string dictionary = "apriltag_36h11";
  CornerRefinement refinement = CornerRefinement::kEdgeFit;  // aruco subpix, then edge fit
  double ambiguity_ratio = 4.0;   // second/first reprojection error below this: ambiguous
  double prior_max_rotation_rad = deg_to_rad(25.0);
  bool use_internal_corners = true;  // refine the pose with the marker's own cell corners (not STag)
  EdgeRefineOptions edge;
  // STag ("stag_hd11" ... "stag_hd23"): the corners are the border's edge fit when
  // `refinement` is edge_fit, else the contour's; the disc's edge then refines the pose.
  stag::StagOptions stag;
};

struct MarkerObservation {
  int id = -1;
  std::array<cv::Point2d, 4> corners{};   // pixel, aruco order (TL, TR, BR, BL of the marker)
  bool has_pose = false;
  Pose T_cam_marker = Pose::Identity();   // metres; marker z out of its face
  double reprojection_error_px = 0.0;
  Pose T_cam_marker_alternative = Pose::Identity();
  double alternative_error_px = 0.0;
  bool ambiguous = false;                  // the two IPPE solutions are hard to tell apart
  bool chose_by_prior = false;
  int corners_refined = 0;                 // edge_fit: corners moved by the edge fit (others kept the detector's)
  int disc_edge_points = 0;                // STag: edge points of the disc in its pose refinement (0: not refined)
  int dot_edge_points = 0;                 // STag: edge points of the code's dots in it
  double disc_rms_px = 0.0;                // STag: their RMS distance from the refined disc's image
};

class MarkerDetector {
 public:
  explicit MarkerDetector(const DetectorOptions& options = {});

  // Detect in `gray` (8-bit), optionally only inside `roi`. Markers whose id is in
  // `marker_sizes_m` get a pose; a prior T_cam_marker (by id) resolves ambiguous flips.
  std::vector<MarkerObservation> detect(const cv::Mat& gray, const CameraModel& camera,
                                        const std::map<int, double>& marker_sizes_m,
                                        const cv::Rect& roi = cv::Rect(),
                                        const std::map<int, Pose>& priors = {}) const;

  // ROI tracking: re-find markers near where they were (`previous`), by refining the old
  // corners on the new image and checking the marker's bit pattern there; much cheaper
  // than detection. Markers not confirmed are left out (the caller falls back to detect()).
  std::vector<MarkerObservation> track(const cv::Mat& gray, const CameraModel& camera,
                                       const std::map<int, double>& marker_sizes_m,
                                       const std::vector<MarkerObservation>& previous,
                                       const std::map<int, Pose>& priors = {}) const;

  const DetectorOptions& options() const noexcept { return options_; }

 private:
  // `stag_edges`: an STag's edge points as find_stag found them at these corners (null:
  // found here).
  void estimate_pose(const cv::Mat& gray, const CameraModel& camera, double size_m, const std::map<int, Pose>& priors,
                     MarkerObservation& o, const stag::StagEdgePoints* stag_edges = nullptr) const;
  bool bits_match(const cv::Mat& gray, const MarkerObservation& o) const;
  void refine_by_edges_per_corner(const cv::Mat& gray, const CameraModel& camera, MarkerObservation& o) const;
  DetectorOptions options_;
  cv::Ptr<cv::aruco::Dictionary> dictionary_;
  cv::Ptr<cv::aruco::DetectorParameters> parameters_;
  int bits_ = 6;
  const stag::Codebook* stag_ = nullptr;  // set for an STag library (then dictionary_ is empty)
};

// Marker corners in the marker frame, IPPE_SQUARE order.
std::vector<cv::Point3d> marker_object_points(double size_m);

}  // namespace platehand::geometry::marker
