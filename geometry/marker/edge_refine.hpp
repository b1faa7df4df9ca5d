#pragma once
// Sub-pixel marker corners from the outer border edges: gradient-peak edge points along
// each side (in undistorted coordinates), a total-least-squares line per side, corners
// at the intersections (as the STag and AprilTag detectors do). Removes the few-tenths
// pixel bias of plain corner refinement. Pure algorithm; non-RT.
#include <array>

#include <opencv2/core.hpp>

#include "geometry/marker/camera_model.hpp"

namespace platehand::geometry::marker {

struct EdgeRefineOptions {
  double search_px = 4.0;        // half-width of the search across each edge
  double corner_margin = 0.12;   // skip this fraction of each side next to the corners
  double smoothing_sigma_px = 0.8;
  int min_points_per_edge = 6;
};

// Returns false (corners untouched) if any side yields too few edge points.
bool refine_corners_by_edges(const cv::Mat& gray, const CameraModel& camera, std::array<cv::Point2d, 4>& corners,
                             const EdgeRefineOptions& options = {});

}  // namespace platehand::geometry::marker
